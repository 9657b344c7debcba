//! Reading a run file back: the `tenon.run` metadata and every message, typed by its topic and
//! in file order. Complete files only, or — for `.part` files of killed runs — everything up
//! to the last closed chunk, with where the file stops.

use super::scan::{End, Item, scan};
use crate::error::{Error, Result};
use crate::record::{DigestRecord, Kind, Level, Record, Topic};
use std::collections::BTreeMap;
use std::path::Path;

/// One logged message: its topic, the byte offset of its record, and its decoded JSON.
#[derive(Debug, Clone)]
pub struct Logged {
    pub topic: Topic,
    pub offset: u64,
    pub value: serde_json::Value,
}

/// A run file in memory: metadata fields and decoded JSON messages, in file order and by topic.
#[derive(Debug, Default)]
pub struct RunLog {
    /// The file's name, for errors.
    pub file: String,
    pub metadata: BTreeMap<String, String>,
    /// Every message in file order (the writer's order, which is the pipeline's push order).
    pub sequence: Vec<Logged>,
    /// Positions in `sequence` of each topic's messages.
    by_topic: BTreeMap<Topic, Vec<usize>>,
    /// `None` for a complete file; else (byte offset, what was cut) of a partial one.
    pub truncated: Option<(u64, String)>,
    /// The file's length in bytes.
    pub bytes: u64,
}

impl RunLog {
    /// The messages of `topic`, in file order.
    pub fn logged(&self, topic: &Topic) -> impl Iterator<Item = &Logged> {
        self.by_topic.get(topic).into_iter().flatten().map(|i| &self.sequence[*i])
    }

    /// Every topic the file holds, in topic order.
    pub fn topics(&self) -> impl Iterator<Item = &Topic> {
        self.by_topic.keys()
    }

    /// The names (learners, policies, trees, rows) that have a topic of `kind`.
    pub fn names(&self, kind: Kind) -> Vec<&str> {
        self.by_topic.keys().filter(|t| t.kind == kind).map(|t| t.name.as_str()).collect()
    }

    /// The records of `topic`, decoded into their struct; a message that does not fit it is an
    /// error at its byte offset.
    pub fn records<R: Record>(&self, topic: &Topic) -> Result<Vec<R>> {
        self.logged(topic)
            .map(|m| {
                serde_json::from_value(m.value.clone())
                    .map_err(|e| bad_at(&self.file, m.offset, &format!("a {} record on {}", R::KIND.schema_name(), topic.path()), e))
            })
            .collect()
    }

    /// Stage name → blake3 from the `/digest` records (`run` only in a finished run).
    pub fn digests(&self) -> BTreeMap<String, String> {
        let records: Vec<DigestRecord> = self.records(&Topic::digest()).unwrap_or_default();
        records.into_iter().map(|d| (d.stage, d.blake3)).collect()
    }

    /// Why the file holds only part of a run, if it does: it stops early, or `tenon recover`
    /// made it from one that did. `None` for a complete run.
    pub fn incomplete(&self) -> Option<String> {
        if let Some((offset, reason)) = &self.truncated {
            return Some(format!("it stops at byte {offset} of {} ({reason})", self.bytes));
        }
        let source = self.metadata.get(super::RECOVERED_FROM)?;
        Some(format!("it was recovered from {source}; the records after the cut are missing"))
    }

    /// The log level the run was written at.
    pub fn level(&self) -> Result<Level> {
        let found = self.metadata.get("level").map_or("none", String::as_str);
        Level::from_name(found).ok_or_else(|| {
            Error::Usage(format!("{}: the run's metadata has level `{found}`; expected summary, episodes or full", self.file))
        })
    }
}

fn bad_at(file: &str, offset: u64, expected: &str, found: impl std::fmt::Display) -> Error {
    Error::RunFile { file: file.to_string(), offset, expected: expected.to_string(), found: found.to_string() }
}

fn bad(file: &Path, offset: u64, expected: &str, found: impl std::fmt::Display) -> Error {
    Error::RunFile { file: file.display().to_string(), offset, expected: expected.to_string(), found: found.to_string() }
}

/// Reads a complete run file; a truncated one is an error that points at `tenon recover`.
pub fn read_run(path: &Path) -> Result<RunLog> {
    let log = read_run_partial(path)?;
    if let Some((offset, reason)) = &log.truncated {
        return Err(bad(
            path,
            *offset,
            "the rest of a complete run file (footer and closing magic)",
            format!("{reason}; {} messages before it are readable (`tenon recover` saves them)", log.sequence.len()),
        ));
    }
    Ok(log)
}

/// Reads a run file that may stop early (a killed run's `.part`): every message up to the last
/// complete record. Damage (bad magic, a CRC mismatch, a record that does not parse, a foreign
/// or newer file) is still an error.
pub fn read_run_partial(path: &Path) -> Result<RunLog> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    read_run_bytes(&bytes, path)
}

/// [`read_run_partial`] on bytes already in memory; `path` names them in errors.
pub fn read_run_bytes(bytes: &[u8], path: &Path) -> Result<RunLog> {
    let scanned = scan(bytes).map_err(|e| bad(path, e.offset, &e.expected, e.found))?;
    let mut log = RunLog { file: path.display().to_string(), bytes: bytes.len() as u64, ..RunLog::default() };
    if let End::Truncated { offset, reason } = scanned.end {
        log.truncated = Some((offset, reason));
    }
    // The metadata first (its format version says how to read the topics), then the channels
    // and messages in file order.
    let mut version = None;
    for item in &scanned.items {
        if let Item::Metadata { offset, name, fields } = item
            && name == "tenon.run"
        {
            version = Some(check_version(path, *offset, fields)?);
            log.metadata = fields.clone();
        }
    }
    let Some(version) = version else { return Err(not_tenon(path, &scanned.library)) };
    let mut channels: BTreeMap<u16, Topic> = BTreeMap::new();
    for item in scanned.items {
        match item {
            Item::Channel { id, topic, message_encoding, offset, .. } => {
                if message_encoding != "json" {
                    return Err(bad(path, offset, "a json channel (tenon writes no others)", format!("`{message_encoding}` on `{topic}`")));
                }
                // Log format 1 named the tree stage `plan`.
                let renamed = match (version, topic.strip_prefix("/plan/")) {
                    (1, Some(rest)) => format!("/tree/{rest}"),
                    _ => topic.clone(),
                };
                let parsed = Topic::parse(&renamed).ok_or_else(|| bad(path, offset, "a tenon channel topic", format!("`{topic}`")))?;
                channels.insert(id, parsed);
            }
            Item::Message { offset, channel_id, data, .. } => {
                let topic = channels[&channel_id].clone();
                let value: serde_json::Value = serde_json::from_slice(data)
                    .map_err(|e| bad(path, offset, &format!("a JSON message on channel {}", topic.path()), e))?;
                log.sequence.push(Logged { topic, offset, value });
            }
            _ => {}
        }
    }
    if version == 1 {
        rename_replanner_changes(&mut log);
    }
    if version <= 2 {
        eval_rows_together(&mut log.sequence);
    }
    // Indexed once the sequence is in its final order.
    for (i, m) in log.sequence.iter().enumerate() {
        log.by_topic.entry(m.topic.clone()).or_default().push(i);
    }
    Ok(log)
}

/// Log formats 1 and 2 wrote the evaluation row after row (a row's episodes, then its tally and
/// digest); format 3 runs the rows of one episode index together and writes them so: episode
/// by episode, row by row within one, then every row's tally and digest in row order. This puts
/// an older file's evaluation in format 3's order — its episode and transition records stably
/// by (episode index, row), the rows ranked as the file first names them (the scenario's order),
/// then the tallies and digests as they came — so a replay, a diff and the order check read
/// every format alike. A file whose evaluation records are not one run of records is left as
/// it is (the order check names what is out of place). Whether anything moved.
fn eval_rows_together(sequence: &mut Vec<Logged>) -> bool {
    let of_eval = |m: &Logged| {
        m.topic.stage == Some(crate::record::Stage::Eval)
            || (m.topic.kind == Kind::Digest && m.value.get("stage").and_then(|v| v.as_str()).is_some_and(|s| s.starts_with("eval/")))
    };
    let (Some(first), Some(last)) = (sequence.iter().position(of_eval), sequence.iter().rposition(of_eval)) else { return false };
    if !sequence[first..=last].iter().all(of_eval) {
        return false;
    }
    let segment: Vec<Logged> = sequence.drain(first..=last).collect();
    let mut rows: Vec<&str> = Vec::new();
    for m in &segment {
        if m.topic.stage.is_some() && !rows.contains(&m.topic.name.as_str()) {
            rows.push(&m.topic.name);
        }
    }
    let rank: BTreeMap<String, usize> = rows.iter().enumerate().map(|(i, r)| (r.to_string(), i)).collect();
    let (mut work, closing): (Vec<Logged>, Vec<Logged>) =
        segment.into_iter().partition(|m| matches!(m.topic.kind, Kind::Episode | Kind::Transition));
    work.sort_by_key(|m| (m.value.get("episode").and_then(serde_json::Value::as_u64).unwrap_or(u64::MAX), rank[&m.topic.name]));
    sequence.splice(first..first, work.into_iter().chain(closing));
    true
}

/// Log format 1 wrote a replanner's number of policy changes as `switch_step`; format 2 calls it
/// `policy_changes` (a deployed tree's `switch_step` is a step, as before).
fn rename_replanner_changes(log: &mut RunLog) {
    let replanners: Vec<String> = log
        .metadata
        .get("scenario_toml")
        .and_then(|text| toml::from_str::<toml::Table>(text).ok())
        .and_then(|t| t.get("replanners").and_then(toml::Value::as_table).map(|r| r.keys().cloned().collect()))
        .unwrap_or_default();
    for m in &mut log.sequence {
        if m.topic.kind == Kind::Episode
            && m.topic.stage == Some(crate::record::Stage::Eval)
            && replanners.contains(&m.topic.name)
            && let Some(record) = m.value.as_object_mut()
            && let Some(changes) = record.remove("switch_step")
        {
            record.insert("policy_changes".into(), changes);
        }
    }
}

/// The error for an MCAP file without tenon's `tenon.run` metadata.
fn not_tenon(path: &Path, library: &str) -> Error {
    let found = if library.starts_with("tenon") {
        "a tenon file without it".to_string()
    } else {
        format!("an MCAP file written by `{library}` (not a tenon run)")
    };
    bad(path, 8, "a `tenon.run` metadata record", found)
}

/// The log format version of a `tenon.run` metadata record, refused if newer than this tenon's.
fn check_version(path: &Path, offset: u64, fields: &BTreeMap<String, String>) -> Result<u32> {
    match fields.get("format_version").and_then(|v| v.parse::<u32>().ok()) {
        Some(v) if v <= super::LOG_FORMAT_VERSION => Ok(v),
        Some(v) => Err(bad(
            path,
            offset,
            &format!("format_version {} or older (this tenon is {})", super::LOG_FORMAT_VERSION, env!("CARGO_PKG_VERSION")),
            format!("format_version {v}: written by a newer tenon; read it with that version"),
        )),
        None => Err(bad(path, offset, "a numeric `format_version` in `tenon.run`", "none")),
    }
}

impl RunLog {
    /// The resolved scenario the run was made from, once the file's records are known to be in
    /// the order a run of it writes them ([`super::check_order`]).
    pub fn scenario(&self) -> Result<crate::Scenario> {
        let text = self
            .metadata
            .get("scenario_toml")
            .ok_or_else(|| Error::Usage(format!("{}: the run has no scenario_toml metadata", self.file)))?;
        let scenario = crate::load_scenario_str(text, &format!("{}: metadata scenario_toml", self.file), None)?;
        super::check_order(self, &scenario)?;
        Ok(scenario)
    }

    /// The records of `topic`, at least one of them.
    fn some_records<R: Record>(&self, topic: &Topic) -> Result<Vec<R>> {
        let records = self.records(topic)?;
        if records.is_empty() {
            return Err(Error::Usage(format!("{}: the run has no {} records", self.file, topic.path())));
        }
        Ok(records)
    }

    /// Tree `name` rebuilt from its node records (logged at every level).
    pub fn tree(&self, scenario: &crate::Scenario, states: u32, name: &str) -> Result<crate::plan::Tree> {
        let spec = scenario.trees.get(name).ok_or_else(|| {
            Error::Usage(format!(
                "no tree `{name}` in this run (it has: {})",
                scenario.trees.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })?;
        let topic = Topic::node(name);
        let nodes = self.some_records(&topic)?;
        let cells = scenario.theta.grid.edges.len() as u32 - 1;
        crate::plan::Tree::from_nodes(&nodes, cells, states, spec)
            .map_err(|e| Error::Usage(format!("{}: {}: {e}", self.file, topic.path())))
    }

    /// The J table of `policy` from its row records.
    pub fn jtable(&self, policy: &str) -> Result<crate::learn::JTable> {
        let topic = Topic::jtable(policy);
        let rows = self.some_records(&topic)?;
        crate::learn::JTable::from_rows(policy, &rows).map_err(|e| Error::Usage(format!("{}: {}: {e}", self.file, topic.path())))
    }

    /// The J tables of `policies`, in that order.
    pub fn jtables(&self, policies: &[String]) -> Result<Vec<crate::learn::JTable>> {
        policies.iter().map(|p| self.jtable(p)).collect()
    }

    /// The evaluation tally of `row`.
    pub fn tally(&self, row: &str) -> Result<crate::eval::Tally> {
        self.some_records(&Topic::tally(row)).map(|mut t| t.swap_remove(0))
    }

    /// The stationary policy `name` from its record.
    pub fn policy(&self, name: &str) -> Result<crate::learn::Policy> {
        let records = self.records(&Topic::policy(name))?;
        records
            .into_iter()
            .next()
            .ok_or_else(|| Error::Usage(format!("the run has no policy `{name}` (it has: {})", self.names(Kind::Policy).join(", "))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::Stage;
    use serde_json::json;

    fn logged(topic: Topic, value: serde_json::Value) -> Logged {
        Logged { topic, offset: 0, value }
    }

    fn label(m: &Logged) -> String {
        match m.value.get("episode") {
            Some(k) => format!("{}:{}:{}", m.topic.path(), k, m.value.get("t").map_or("e".into(), |t| t.to_string())),
            None => m.value.get("stage").map_or(m.topic.path(), |s| format!("digest {}", s.as_str().unwrap())),
        }
    }

    /// A format 2 evaluation (row b's episodes, its tally and digest, then row a's) comes out in
    /// format 3's order: by episode, then row in the file's order, each episode's transitions
    /// before its record; then the tallies and digests as they were. Records around it stay.
    #[test]
    fn an_older_files_evaluation_is_put_in_the_order_of_rows_run_together() {
        let row = |name: &str| -> Vec<Logged> {
            let mut records = Vec::new();
            for k in 0..2 {
                records.push(logged(Topic::transition(Stage::Eval, name), json!({"episode": k, "t": 0})));
                records.push(logged(Topic::episode(Stage::Eval, name), json!({"episode": k})));
            }
            records.push(logged(Topic::tally(name), json!({"episodes": 2})));
            records.push(logged(Topic::digest(), json!({"stage": format!("eval/{name}")})));
            records
        };
        let before = logged(Topic::digest(), json!({"stage": "tree/t"}));
        let after = logged(Topic::digest(), json!({"stage": "run"}));
        let mut sequence: Vec<Logged> = std::iter::once(before).chain(row("b")).chain(row("a")).chain([after]).collect();
        assert!(eval_rows_together(&mut sequence));
        let labels: Vec<String> = sequence.iter().map(label).collect();
        let expected = [
            "digest tree/t",
            "/eval/b/transition:0:0",
            "/eval/b/episode:0:e",
            "/eval/a/transition:0:0",
            "/eval/a/episode:0:e",
            "/eval/b/transition:1:0",
            "/eval/b/episode:1:e",
            "/eval/a/transition:1:0",
            "/eval/a/episode:1:e",
            "/eval/b/summary",
            "digest eval/b",
            "/eval/a/summary",
            "digest eval/a",
            "digest run",
        ];
        assert_eq!(labels, expected);
    }
}
