//! What stages tell the log: typed records, the [`Topic`] each belongs on (which knows its
//! stage and log level) and the [`Recorder`] trait. Stages push records; they never read them
//! back, so a recorder cannot steer a result. Parallel work writes through one lane per index
//! ([`crate::lanes`]), replayed in index order, which keeps the log's order independent of the
//! thread count.

use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// How much a run logs. Never changes a digest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// Stage summaries, policies, J tables, tree nodes, evaluation tallies, digests.
    Summary,
    /// Plus one record per episode and per tree simulation.
    Episodes,
    /// Plus every transition.
    Full,
}

impl Level {
    pub const ALL: [Level; 3] = [Level::Summary, Level::Episodes, Level::Full];

    /// The name in the run metadata and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Level::Summary => "summary",
            Level::Episodes => "episodes",
            Level::Full => "full",
        }
    }

    /// The level called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Level> {
        Level::ALL.into_iter().find(|l| l.name() == name)
    }
}

/// A stage of the pipeline, in data-flow order. Its name is the first segment of its log topics
/// and of its digests' names (`learn/robust`, `/learn/robust/episode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    Learn,
    Policy,
    Jtable,
    Tree,
    Eval,
}

impl Stage {
    pub const ALL: [Stage; 5] = [Stage::Learn, Stage::Policy, Stage::Jtable, Stage::Tree, Stage::Eval];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Learn => "learn",
            Stage::Policy => "policy",
            Stage::Jtable => "jtable",
            Stage::Tree => "tree",
            Stage::Eval => "eval",
        }
    }

    pub fn from_name(name: &str) -> Option<Stage> {
        Stage::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The stage a digest name belongs to (`tree/p4-M1` → tree); `None` for `scenario` and `run`.
    pub fn of_digest(name: &str) -> Option<Stage> {
        Stage::from_name(name.split('/').next().unwrap_or_default())
    }
}

/// The kinds of channel a run file holds; each has one record struct and one JSON Schema.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    Episode,
    Transition,
    Simulation,
    Node,
    Policy,
    JtableRow,
    Tally,
    Digest,
    RunSummary,
}

impl Kind {
    /// The log level its records are written at: transitions only in `full`, episodes and
    /// simulations from `episodes` up, everything else at every level.
    pub fn level(self) -> Level {
        match self {
            Kind::Transition => Level::Full,
            Kind::Episode | Kind::Simulation => Level::Episodes,
            _ => Level::Summary,
        }
    }

    /// The schema name on its channels.
    pub fn schema_name(self) -> &'static str {
        match self {
            Kind::Episode => "tenon.Episode",
            Kind::Transition => "tenon.Transition",
            Kind::Simulation => "tenon.Simulation",
            Kind::Node => "tenon.Node",
            Kind::Policy => "tenon.Policy",
            Kind::JtableRow => "tenon.JTableRow",
            Kind::Tally => "tenon.Tally",
            Kind::Digest => "tenon.Digest",
            Kind::RunSummary => "tenon.RunSummary",
        }
    }
}

/// A channel: its kind, the stage that writes it, and the learner, policy, tree or row it is
/// about. [`Topic::path`] is the MCAP topic; [`Topic::parse`] reads one back.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Topic {
    pub kind: Kind,
    /// `None` for the run's own channels (`/digest`, `/run/summary`).
    pub stage: Option<Stage>,
    /// Empty for the run's own channels.
    pub name: String,
}

impl Topic {
    fn new(kind: Kind, stage: Option<Stage>, name: &str) -> Topic {
        Topic { kind, stage, name: name.to_string() }
    }
    /// A learning (`Stage::Learn`) or evaluation (`Stage::Eval`) episode of `name`.
    pub fn episode(stage: Stage, name: &str) -> Topic {
        Topic::new(Kind::Episode, Some(stage), name)
    }
    pub fn transition(stage: Stage, name: &str) -> Topic {
        Topic::new(Kind::Transition, Some(stage), name)
    }
    pub fn simulation(tree: &str) -> Topic {
        Topic::new(Kind::Simulation, Some(Stage::Tree), tree)
    }
    pub fn node(tree: &str) -> Topic {
        Topic::new(Kind::Node, Some(Stage::Tree), tree)
    }
    pub fn policy(name: &str) -> Topic {
        Topic::new(Kind::Policy, Some(Stage::Policy), name)
    }
    pub fn jtable(policy: &str) -> Topic {
        Topic::new(Kind::JtableRow, Some(Stage::Jtable), policy)
    }
    pub fn tally(row: &str) -> Topic {
        Topic::new(Kind::Tally, Some(Stage::Eval), row)
    }
    pub fn digest() -> Topic {
        Topic::new(Kind::Digest, None, "")
    }
    pub fn run_summary() -> Topic {
        Topic::new(Kind::RunSummary, None, "")
    }

    pub fn level(&self) -> Level {
        self.kind.level()
    }

    /// The MCAP topic.
    pub fn path(&self) -> String {
        let stage = self.stage.map_or("", Stage::name);
        match self.kind {
            Kind::Episode => format!("/{stage}/{}/episode", self.name),
            Kind::Transition => format!("/{stage}/{}/transition", self.name),
            Kind::Simulation => format!("/tree/{}/simulation", self.name),
            Kind::Node => format!("/tree/{}/node", self.name),
            Kind::Policy => format!("/policy/{}", self.name),
            Kind::JtableRow => format!("/jtable/{}", self.name),
            Kind::Tally => format!("/eval/{}/summary", self.name),
            Kind::Digest => "/digest".into(),
            Kind::RunSummary => "/run/summary".into(),
        }
    }

    /// The topic of an MCAP topic string tenon writes; `None` for any other string.
    pub fn parse(path: &str) -> Option<Topic> {
        match path {
            "/digest" => return Some(Topic::digest()),
            "/run/summary" => return Some(Topic::run_summary()),
            _ => {}
        }
        if let Some(name) = path.strip_prefix("/policy/") {
            return Some(Topic::policy(name));
        }
        if let Some(name) = path.strip_prefix("/jtable/") {
            return Some(Topic::jtable(name));
        }
        let (stage, rest) = path.strip_prefix('/')?.split_once('/')?;
        let (name, last) = rest.rsplit_once('/')?;
        let topic = match (Stage::from_name(stage)?, last) {
            (stage @ (Stage::Learn | Stage::Eval), "episode") => Topic::episode(stage, name),
            (stage @ (Stage::Learn | Stage::Eval), "transition") => Topic::transition(stage, name),
            (Stage::Tree, "simulation") => Topic::simulation(name),
            (Stage::Tree, "node") => Topic::node(name),
            (Stage::Eval, "summary") => Topic::tally(name),
            _ => return None,
        };
        (!name.is_empty()).then_some(topic)
    }
}

/// A record type: one struct per channel kind, with its JSON Schema derived from the struct.
/// The kinds are assigned, beside the schemas, in `log/schemas.rs`.
pub trait Record: Serialize + DeserializeOwned + JsonSchema {
    const KIND: Kind;
}

/// A learning or evaluation episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EpisodeRecord {
    pub episode: u32,
    pub theta: f64,
    pub steps: u32,
    pub cost: f64,
    /// `goal`, `outside` or `over`.
    pub outcome: String,
    /// For deployed trees and replanners: the policy switched to (the last one chosen, for a
    /// replanner).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switched_to: Option<String>,
    /// For deployed trees: the step at which the tree handed over.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch_step: Option<u32>,
    /// For deployed trees: the tree node it handed over at (absent when the history had left
    /// the tree the step before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch_node: Option<u32>,
    /// For deployed trees with a Bayesian leaf: the cost the leaf rule expected from the
    /// handover on (the posterior-weighted J of `switched_to` in the state there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch_predicted: Option<f64>,
    /// For deployed trees: the cost of the steps before the handover (the realised rest is
    /// `cost` minus this).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch_spent: Option<f64>,
    /// For replanners: how many times the chosen policy changed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_changes: Option<u32>,
}

/// One transition, in discrete terms plus the continuous state after it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TransitionRecord {
    pub episode: u32,
    pub t: u32,
    pub theta: f64,
    pub s: u32,
    pub action: u32,
    pub next: u32,
    pub cost: f64,
    /// The continuous state after the transition, as the model serialises it.
    pub state: serde_json::Value,
}

/// One tree simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SimulationRecord {
    pub simulation: u32,
    pub theta: f64,
    pub cell: u32,
    /// (action, outcome) pairs from the root.
    pub path: Vec<[u32; 2]>,
    pub leaf_value: f64,
    pub total: f64,
}

/// A stage's digest, logged the moment it is known.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct DigestRecord {
    /// `scenario`, `learn/<learner>`, `policy/<p>`, `jtable/<p>`, `tree/<t>`, `eval/<row>` or `run`.
    pub stage: String,
    /// blake3 of the stage's canonical output, lowercase hex.
    #[schemars(regex(pattern = "^[0-9a-f]{64}$"))]
    pub blake3: String,
}

/// The writer's closing record: tenon's own message count per channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunSummaryRecord {
    pub message_counts: std::collections::BTreeMap<String, u64>,
}

/// A record as it travels to the log: its topic and its JSON bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub topic: Topic,
    pub json: Vec<u8>,
}

impl Message {
    /// The message of `record` on `topic` (whose kind must be the record's).
    pub fn new<R: Record>(topic: Topic, record: &R) -> Message {
        debug_assert_eq!(topic.kind, R::KIND, "a {:?} record on a {:?} topic", R::KIND, topic.kind);
        Message { topic, json: serde_json::to_vec(record).expect("records serialise") }
    }
}

/// Receives records from a stage.
pub trait Recorder {
    /// Whether records of `level` are kept (checked before a record is built).
    fn wants(&self, level: Level) -> bool;
    /// Takes one message.
    fn push(&mut self, message: Message);
    /// An episode or iteration boundary: a file-backed recorder flushes here, so a killed
    /// run keeps every finished episode.
    fn boundary(&mut self) {}
    /// A file for records that must wait their turn ([`crate::lanes::Ordered`]), or `None` to
    /// keep them in memory. A file-backed recorder gives an unnamed file beside its own.
    fn scratch(&mut self) -> Option<std::io::Result<std::fs::File>> {
        None
    }
    /// Records meant for this recorder were lost on the way: a file-backed recorder reports
    /// `error` at its end instead of completing its file.
    fn lost(&mut self, error: crate::error::Error) {
        let _ = error;
    }
}

/// Typed pushing for every recorder: a record is built and serialised only if its topic's
/// level is kept.
pub trait RecordExt {
    fn record<R: Record>(&mut self, topic: &Topic, record: &R);
    fn record_with<R: Record>(&mut self, topic: &Topic, build: impl FnOnce() -> R);
}

impl<T: Recorder + ?Sized> RecordExt for T {
    fn record<R: Record>(&mut self, topic: &Topic, record: &R) {
        if self.wants(topic.level()) {
            self.push(Message::new(topic.clone(), record));
        }
    }
    fn record_with<R: Record>(&mut self, topic: &Topic, build: impl FnOnce() -> R) {
        if self.wants(topic.level()) {
            let record = build();
            self.push(Message::new(topic.clone(), &record));
        }
    }
}

/// Keeps messages in memory, in push order, up to a level (tests and tools that want the
/// records without a file).
#[derive(Debug)]
pub struct Buffer {
    pub level: Level,
    pub messages: Vec<Message>,
}

impl Buffer {
    pub fn new(level: Level) -> Buffer {
        Buffer { level, messages: Vec::new() }
    }

    /// The messages of `topic`, decoded.
    pub fn records<R: Record>(&self, topic: &Topic) -> Vec<R> {
        let decode = |m: &Message| serde_json::from_slice(&m.json).expect("a buffer holds what was pushed");
        self.messages.iter().filter(|m| m.topic == *topic).map(decode).collect()
    }
}

impl Recorder for Buffer {
    fn wants(&self, level: Level) -> bool {
        level <= self.level
    }
    fn push(&mut self, message: Message) {
        self.messages.push(message);
    }
}

/// Keeps nothing: a run with logging off.
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn wants(&self, _level: Level) -> bool {
        false
    }
    fn push(&mut self, _message: Message) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_reads_back_from_its_path() {
        let topics = [
            Topic::episode(Stage::Learn, "robust"),
            Topic::episode(Stage::Eval, "p4-M2"),
            Topic::transition(Stage::Eval, "a/b"),
            Topic::simulation("tree-d3"),
            Topic::node("tree-d3"),
            Topic::policy("left/mirror"),
            Topic::jtable("robust"),
            Topic::tally("tree-d3"),
            Topic::digest(),
            Topic::run_summary(),
        ];
        for topic in topics {
            assert_eq!(Topic::parse(&topic.path()), Some(topic.clone()), "{}", topic.path());
        }
        assert_eq!(Topic::episode(Stage::Learn, "robust").path(), "/learn/robust/episode");
        assert_eq!(Topic::node("t").path(), "/tree/t/node");
        for foreign in ["/camera/image", "/plan/t/node", "/learn//episode", "/tree/t/episode", "digest", ""] {
            assert_eq!(Topic::parse(foreign), None, "{foreign}");
        }
    }

    #[test]
    fn levels_and_stages_have_one_name_each() {
        for level in Level::ALL {
            assert_eq!(Level::from_name(level.name()), Some(level));
        }
        for stage in Stage::ALL {
            assert_eq!(Stage::from_name(stage.name()), Some(stage));
        }
        assert_eq!(Stage::of_digest("tree/p4-M1"), Some(Stage::Tree));
        assert_eq!(Stage::of_digest("run"), None);
    }
}
