//! Reading a run file back: the `tenon.run` metadata and every message, grouped by topic and
//! in file order. Complete files only, or — for `.part` files of killed runs — everything up
//! to the last closed chunk, with where the file stops.

use super::scan::{End, Item, scan};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// One logged message: its topic, the byte offset of its record, and its decoded JSON.
#[derive(Debug, Clone)]
pub struct Logged {
    pub topic: String,
    pub offset: u64,
    pub value: serde_json::Value,
}

/// A run file in memory: metadata fields and decoded JSON messages per topic, in file order.
#[derive(Debug, Default)]
pub struct RunLog {
    pub metadata: BTreeMap<String, String>,
    pub topics: BTreeMap<String, Vec<serde_json::Value>>,
    /// Every message in file order (the writer's order, which is the pipeline's push order).
    pub sequence: Vec<Logged>,
    /// `None` for a complete file; else (byte offset, what was cut) of a partial one.
    pub truncated: Option<(u64, String)>,
    /// The file's length in bytes.
    pub bytes: u64,
}

impl RunLog {
    pub fn messages(&self, topic: &str) -> &[serde_json::Value] {
        self.topics.get(topic).map_or(&[], Vec::as_slice)
    }

    /// Stage name → blake3 from the `/digest` records (`run` only in a finished run).
    pub fn digests(&self) -> BTreeMap<String, String> {
        self.messages("/digest")
            .iter()
            .filter_map(|d| Some((d["stage"].as_str()?.to_string(), d["blake3"].as_str()?.to_string())))
            .collect()
    }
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
    let mut log = RunLog { bytes: bytes.len() as u64, ..RunLog::default() };
    if let End::Truncated { offset, reason } = scanned.end {
        log.truncated = Some((offset, reason));
    }
    let mut channels: BTreeMap<u16, String> = BTreeMap::new();
    let mut metadata_at = None;
    for item in scanned.items {
        match item {
            Item::Metadata { offset, name, fields } if name == "tenon.run" => {
                metadata_at = Some(offset);
                log.metadata = fields;
            }
            Item::Channel { id, topic, message_encoding, offset, .. } => {
                if message_encoding != "json" {
                    return Err(bad(path, offset, "a json channel (tenon writes no others)", format!("`{message_encoding}` on `{topic}`")));
                }
                channels.insert(id, topic);
            }
            Item::Message { offset, channel_id, data, .. } => {
                let topic = channels[&channel_id].clone();
                let value: serde_json::Value =
                    serde_json::from_slice(data).map_err(|e| bad(path, offset, &format!("a JSON message on channel {topic}"), e))?;
                log.topics.entry(topic.clone()).or_default().push(value.clone());
                log.sequence.push(Logged { topic, offset, value });
            }
            _ => {}
        }
    }
    let Some(metadata_at) = metadata_at else {
        let found = if scanned.library.starts_with("tenon") {
            "a tenon file without it".to_string()
        } else {
            format!("an MCAP file written by `{}` (not a tenon run)", scanned.library)
        };
        return Err(bad(path, 8, "a `tenon.run` metadata record", found));
    };
    let version = log.metadata.get("format_version").and_then(|v| v.parse::<u32>().ok());
    match version {
        Some(v) if v <= crate::codec::FORMAT_VERSION => {}
        Some(v) => {
            return Err(bad(
                path,
                metadata_at,
                &format!("format_version {} or older (this tenon is {})", crate::codec::FORMAT_VERSION, env!("CARGO_PKG_VERSION")),
                format!("format_version {v}: written by a newer tenon; read it with that version"),
            ));
        }
        None => return Err(bad(path, metadata_at, "a numeric `format_version` in `tenon.run`", "none")),
    }
    Ok(log)
}

fn field<T: serde::de::DeserializeOwned>(v: &serde_json::Value, key: &str, topic: &str) -> Result<T> {
    serde_json::from_value(v.get(key).cloned().unwrap_or_default())
        .map_err(|e| Error::Usage(format!("record on {topic} has a bad `{key}`: {e}")))
}

impl RunLog {
    /// The resolved scenario the run was made from.
    pub fn scenario(&self) -> Result<crate::Scenario> {
        let text = self.metadata.get("scenario_toml").ok_or_else(|| Error::Usage("the run has no scenario_toml metadata".into()))?;
        crate::load_scenario_str(text, "run metadata scenario_toml", None)
    }

    /// Tree `name` rebuilt from its `/plan/<name>/node` records (logged at every level).
    pub fn tree(&self, scenario: &crate::Scenario, states: u32, name: &str) -> Result<crate::plan::Tree> {
        let spec = scenario.trees.get(name).ok_or_else(|| {
            Error::Usage(format!(
                "no tree `{name}` in this run (it has: {})",
                scenario.trees.keys().cloned().collect::<Vec<_>>().join(", ")
            ))
        })?;
        let topic = format!("/plan/{name}/node");
        let nodes = self.messages(&topic);
        if nodes.is_empty() {
            return Err(Error::Usage(format!("the run has no {topic} records")));
        }
        let cells = scenario.theta.grid.edges.len() as u32 - 1;
        let root_outcome: u32 = field(&nodes[0], "outcome", &topic)?;
        let edges0: Vec<serde_json::Value> = field(&nodes[0], "edges", &topic)?;
        let actions = edges0.len() as u32;
        let mut tree = crate::plan::Tree::new(actions, cells, states, spec.depth, spec.dirichlet_e, spec.condition, root_outcome);
        for (i, node) in nodes.iter().enumerate() {
            let id = i as u32;
            if id > 0 {
                let parent: u32 = field(node, "parent", &topic)?;
                let action: u32 = field(node, "action", &topic)?;
                let outcome: u32 = field(node, "outcome", &topic)?;
                let (child, _) = tree.child_or_insert(parent, action, outcome);
                if child != id {
                    return Err(Error::Usage(format!("{topic}: node {id} is out of creation order")));
                }
            }
            let arrivals: Vec<u32> = field(node, "arrivals", &topic)?;
            tree.arrivals[i * cells as usize..(i + 1) * cells as usize].copy_from_slice(&arrivals);
            let edges: Vec<serde_json::Value> = field(node, "edges", &topic)?;
            for (u, edge) in edges.iter().enumerate() {
                let e = tree.edge(id, u as u32);
                tree.edge_n[e] = field(edge, "n", &topic)?;
                tree.edge_q[e] = field(edge, "q", &topic)?;
                let total: Vec<u32> = field(edge, "theta_total", &topic)?;
                tree.edge_total[e * cells as usize..(e + 1) * cells as usize].copy_from_slice(&total);
            }
        }
        if spec.condition == crate::scenario::Condition::State {
            for id in 1..tree.len() {
                let parent = tree.parent[id as usize];
                let key = (tree.outcome[parent as usize], tree.action[id as usize]);
                let arrivals = tree.arrivals[id as usize * cells as usize..(id as usize + 1) * cells as usize].to_vec();
                let pooled = tree.pooled.entry(key).or_default();
                pooled.total.resize(cells as usize, 0);
                let row = pooled.by_outcome.entry(tree.outcome[id as usize]).or_insert_with(|| vec![0; cells as usize]);
                for (i, a) in arrivals.iter().enumerate() {
                    pooled.total[i] += a;
                    row[i] += a;
                }
            }
        }
        Ok(tree)
    }

    /// The J table of `policy` from its `/jtable/<policy>` records.
    pub fn jtable(&self, policy: &str) -> Result<crate::learn::JTable> {
        let topic = format!("/jtable/{policy}");
        let rows = self.messages(&topic);
        if rows.is_empty() {
            return Err(Error::Usage(format!("the run has no {topic} records")));
        }
        let mut table = crate::learn::JTable {
            policy: policy.to_string(),
            cells: rows.len() as u32,
            states: 0,
            value: Vec::new(),
            visits: Vec::new(),
            fallback: f64::NAN,
            transitions: 0,
        };
        for row in rows {
            let value: Vec<f64> = field(row, "value", &topic)?;
            let visits: Vec<u32> = field(row, "visits", &topic)?;
            table.states = value.len() as u32;
            table.value.extend(value);
            table.visits.extend(visits);
        }
        Ok(table)
    }

    /// The evaluation tally of `row`.
    pub fn tally(&self, row: &str) -> Result<crate::eval::Tally> {
        let topic = format!("/eval/{row}/summary");
        let v = self.messages(&topic).first().ok_or_else(|| Error::Usage(format!("the run has no {topic} record")))?;
        serde_json::from_value(v.clone()).map_err(|e| Error::Usage(format!("{topic}: {e}")))
    }
}

impl RunLog {
    /// The stationary policy `name` from its `/policy/<name>` record.
    pub fn policy(&self, name: &str) -> Result<crate::learn::Policy> {
        let topic = format!("/policy/{name}");
        let v = self.messages(&topic).first().ok_or_else(|| {
            let known: Vec<&str> = self.topics.keys().filter_map(|t| t.strip_prefix("/policy/")).collect();
            Error::Usage(format!("the run has no policy `{name}` (it has: {})", known.join(", ")))
        })?;
        serde_json::from_value(v.clone()).map_err(|e| Error::Usage(format!("{topic}: {e}")))
    }
}
