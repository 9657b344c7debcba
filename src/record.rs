//! What stages tell the log: plain record structs, a [`Recorder`] trait and an in-memory
//! [`Buffer`]. Stages push records; they never read them back, so a recorder cannot steer a
//! result. Parallel work fills one buffer per index and the caller drains them in index order,
//! which keeps the log's order independent of the thread count.

use serde::Serialize;

/// How much a run logs. Never changes a digest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// Stage summaries, policies, J tables, tree nodes, evaluation tallies, digests.
    Summary,
    /// Plus one record per episode and per tree simulation.
    Episodes,
    /// Plus every transition.
    Full,
}

/// A learning or evaluation episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeRecord {
    pub episode: u32,
    pub theta: f64,
    pub steps: u32,
    pub cost: f64,
    pub outcome: String,
    /// For deployed trees and replanners: the policy switched to, and at which step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switched_to: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch_step: Option<u32>,
}

/// One transition, in discrete terms plus the continuous state after it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransitionRecord {
    pub episode: u32,
    pub t: u32,
    pub theta: f64,
    pub s: u32,
    pub action: u32,
    pub next: u32,
    pub cost: f64,
    /// The continuous state after the transition, as JSON.
    pub state: serde_json::Value,
}

/// One tree simulation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimulationRecord {
    pub simulation: u32,
    pub theta: f64,
    pub cell: u32,
    /// (action, outcome) pairs from the root.
    pub path: Vec<[u32; 2]>,
    pub leaf_value: f64,
    pub total: f64,
}

/// Any record, with the channel it belongs on.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Record {
    Episode(EpisodeRecord),
    Transition(TransitionRecord),
    Simulation(SimulationRecord),
    /// Already-shaped JSON for summary channels (policies, J tables, nodes, tallies).
    Json(serde_json::Value),
}

/// Receives records from a stage.
pub trait Recorder {
    /// The most detailed level this recorder keeps.
    fn level(&self) -> Level;
    /// Takes one record for `topic`.
    fn push(&mut self, topic: &str, record: Record);
    /// Whether records of `level` are kept (check before building an expensive record).
    fn wants(&self, level: Level) -> bool {
        level <= self.level()
    }
    /// An episode or iteration boundary: a file-backed recorder flushes here, so a killed
    /// run keeps every finished episode.
    fn boundary(&mut self) {}
}

/// Keeps records in memory, in push order.
#[derive(Debug, Default)]
pub struct Buffer {
    pub level: Option<Level>,
    pub items: Vec<(String, Record)>,
}

impl Buffer {
    /// A buffer that keeps records up to `level` (`None`: keeps nothing).
    pub fn new(level: Option<Level>) -> Buffer {
        Buffer { level, items: Vec::new() }
    }
}

impl Recorder for Buffer {
    fn level(&self) -> Level {
        self.level.unwrap_or(Level::Summary)
    }
    fn push(&mut self, topic: &str, record: Record) {
        if self.level.is_some() {
            self.items.push((topic.to_string(), record));
        }
    }
    fn wants(&self, level: Level) -> bool {
        self.level.is_some_and(|l| level <= l)
    }
}
