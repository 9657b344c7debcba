//! What changed between two run files: the scenario key by key, the digest of every stage, the
//! first divergent transition (or episode, at lower log levels), per tree the nodes whose greedy
//! action or leaf choice moved and the largest visit and Q changes, per evaluated policy the
//! success and steps deltas overall and per θ bin.

use super::first_difference::first_difference;
use crate::error::Result;
use crate::grid::ThetaGrid;
use crate::log::RunLog;
use crate::model::{Describe, outcome_label};
use crate::plan::{Action, NodeId, Obs, ROOT, Tree, best_policy, posterior};
use crate::record::Kind;
use crate::scenario::{Leaf, Names, Scenario};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize)]
pub struct KeyChange {
    pub key: String,
    pub a: Option<String>,
    pub b: Option<String>,
}

impl KeyChange {
    /// One side's value as printed. A side without the key leaves it at its default: the
    /// canonical form omits default-valued keys and absent optional tables, so "not set" would
    /// read as if the run had no value at all.
    pub fn show(side: &Option<String>) -> &str {
        side.as_deref().unwrap_or("(default)")
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct DigestRow {
    pub stage: String,
    pub a: Option<String>,
    pub b: Option<String>,
}

impl DigestRow {
    pub fn same(&self) -> bool {
        self.a == self.b
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct FirstDivergent {
    /// "transition" when both runs logged transitions, else "episode".
    pub kind: String,
    pub topic: String,
    pub index: usize,
    pub episode: Value,
    pub t: Value,
    pub field: String,
    pub a: Value,
    pub b: Value,
}

#[derive(Clone, Debug, Serialize)]
pub struct NodeChange {
    /// Readable path from the root: action,outcome,… ("(root)" for the root).
    pub path: String,
    pub a: Option<String>,
    pub b: Option<String>,
}

#[derive(Clone, Debug, Serialize)]
pub struct EdgeChange {
    pub path: String,
    pub action: String,
    pub a: f64,
    pub b: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct TreeDiff {
    pub tree: String,
    pub nodes_a: u32,
    pub nodes_b: u32,
    /// Nodes present in both (matched by path).
    pub common: usize,
    pub root_visits: [u32; 2],
    pub greedy_changed: Vec<NodeChange>,
    pub leaf_changed: Vec<NodeChange>,
    pub largest_visit_change: Option<EdgeChange>,
    pub largest_q_change: Option<EdgeChange>,
}

impl TreeDiff {
    pub fn unchanged(&self) -> bool {
        self.nodes_a == self.nodes_b
            && self.greedy_changed.is_empty()
            && self.leaf_changed.is_empty()
            && self.largest_visit_change.as_ref().is_none_or(|c| c.a == c.b)
            && self.largest_q_change.as_ref().is_none_or(|c| c.a == c.b)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct BinDelta {
    pub low: f64,
    pub high: f64,
    pub success_pct: [f64; 2],
    pub mean_steps: [f64; 2],
}

#[derive(Clone, Debug, Serialize)]
pub struct EvalDiff {
    pub policy: String,
    pub episodes: [u32; 2],
    pub success_pct: [f64; 2],
    pub mean_steps: [f64; 2],
    /// θ bins whose success rate or mean steps changed, largest success change first.
    pub bins: Vec<BinDelta>,
}

impl EvalDiff {
    pub fn unchanged(&self) -> bool {
        self.success_pct[0] == self.success_pct[1] && self.mean_steps[0] == self.mean_steps[1] && self.bins.is_empty()
    }
}

/// Everything [`diff_runs`] found; empty sections mean "no change there".
#[derive(Clone, Debug, Serialize)]
pub struct RunDiff {
    pub scenario: Vec<KeyChange>,
    pub digests: Vec<DigestRow>,
    pub first_divergent: Option<FirstDivergent>,
    pub trees: Vec<TreeDiff>,
    pub evals: Vec<EvalDiff>,
    /// Why a section could not be compared (e.g. different models).
    pub notes: Vec<String>,
}

impl RunDiff {
    pub fn identical(&self) -> bool {
        self.scenario.is_empty()
            && self.digests.iter().all(DigestRow::same)
            && self.first_divergent.is_none()
            && self.trees.iter().all(TreeDiff::unchanged)
            && self.evals.iter().all(EvalDiff::unchanged)
    }
}

/// How many changed nodes a tree section lists.
const LIST: usize = 10;

pub fn diff_runs(a: &RunLog, b: &RunLog) -> Result<RunDiff> {
    let (sa, sb) = (a.scenario()?, b.scenario()?);
    let mut out = RunDiff {
        scenario: scenario_changes(&sa, &sb),
        digests: digest_rows(a, b),
        first_divergent: first_divergent(a, b),
        trees: Vec::new(),
        evals: eval_diffs(a, b),
        notes: Vec::new(),
    };
    if std::mem::discriminant(&sa.model) == std::mem::discriminant(&sb.model) {
        out.trees = tree_diffs(Trees { a, b, sa: &sa, sb: &sb }, &*crate::model::describe(&sa))?;
    } else {
        out.notes.push("the runs use different models: trees not compared".into());
    }
    Ok(out)
}

fn flatten(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&key, v, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// Every setting of a resolved scenario, by dotted key, as TOML text.
pub fn settings(s: &Scenario) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    if let Ok(v) = s.to_toml().parse::<toml::Table>() {
        flatten("", &toml::Value::Table(v), &mut m);
    }
    m
}

/// The keys whose value (or presence) is not the same in every one of `runs`, in key order.
pub fn differing_keys(runs: &[&BTreeMap<String, String>]) -> Vec<String> {
    let mut keys: Vec<&String> = runs.iter().flat_map(|r| r.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter().filter(|k| runs.iter().any(|r| r.get(*k) != runs[0].get(*k))).cloned().collect()
}

/// The keys (dotted, as `tenon diff` prints them) in which two resolved scenarios differ, in key order.
pub fn scenario_changes(a: &Scenario, b: &Scenario) -> Vec<KeyChange> {
    let (ta, tb) = (settings(a), settings(b));
    differing_keys(&[&ta, &tb]).into_iter().map(|key| KeyChange { a: ta.get(&key).cloned(), b: tb.get(&key).cloned(), key }).collect()
}

fn digest_rows(a: &RunLog, b: &RunLog) -> Vec<DigestRow> {
    stage_digest_rows(&a.digests(), &b.digests())
}

/// Every stage either digest map has, in stage-name order, with each side's digest (`None`
/// where that side lacks the stage): `tenon diff`'s table and `tenon run --expect`'s check.
pub fn stage_digest_rows(da: &BTreeMap<String, String>, db: &BTreeMap<String, String>) -> Vec<DigestRow> {
    let mut stages: Vec<&String> = da.keys().chain(db.keys()).collect();
    stages.sort();
    stages.dedup();
    stages.into_iter().map(|s| DigestRow { stage: s.clone(), a: da.get(s).cloned(), b: db.get(s).cloned() }).collect()
}

/// The first transition record (in file order over all transition channels) that differs;
/// episodes when either run logged no transitions.
fn first_divergent(a: &RunLog, b: &RunLog) -> Option<FirstDivergent> {
    let has = |log: &RunLog, kind: Kind| log.sequence.iter().any(|m| m.topic.kind == kind);
    let kind = if has(a, Kind::Transition) && has(b, Kind::Transition) { Kind::Transition } else { Kind::Episode };
    let (xa, xb) = (pick(a, kind), pick(b, kind));
    let kind_name = if kind == Kind::Transition { "transition" } else { "episode" };
    for (i, (p, q)) in xa.iter().zip(&xb).enumerate() {
        let found = if p.topic != q.topic {
            Some(("(channel)".to_string(), Value::String(p.topic.path()), Value::String(q.topic.path())))
        } else {
            first_difference(&p.value, &q.value)
        };
        if let Some((field, va, vb)) = found {
            return Some(FirstDivergent {
                kind: kind_name.into(),
                topic: p.topic.path(),
                index: i,
                episode: p.value.get("episode").cloned().unwrap_or(Value::Null),
                t: p.value.get("t").cloned().unwrap_or(Value::Null),
                field,
                a: va,
                b: vb,
            });
        }
    }
    (xa.len() != xb.len()).then(|| FirstDivergent {
        kind: kind_name.into(),
        topic: String::new(),
        index: xa.len().min(xb.len()),
        episode: Value::Null,
        t: Value::Null,
        field: "(count)".into(),
        a: Value::from(xa.len()),
        b: Value::from(xb.len()),
    })
}

fn pick(log: &RunLog, kind: Kind) -> Vec<&crate::log::Logged> {
    log.sequence.iter().filter(|m| m.topic.kind == kind).collect()
}

fn eval_diffs(a: &RunLog, b: &RunLog) -> Vec<EvalDiff> {
    let rows = |log: &RunLog| -> BTreeMap<String, crate::eval::Tally> {
        log.names(Kind::Tally).into_iter().filter_map(|row| Some((row.to_string(), log.tally(row).ok()?))).collect()
    };
    let (ra, rb) = (rows(a), rows(b));
    let pct = |n: u32, d: u32| if d == 0 { 0.0 } else { 100.0 * f64::from(n) / f64::from(d) };
    ra.iter()
        .filter_map(|(row, x)| {
            let y = rb.get(row)?;
            let mut bins: Vec<BinDelta> = x
                .bins
                .iter()
                .zip(&y.bins)
                .filter(|(p, q)| p.low == q.low && p.high == q.high)
                .map(|(p, q)| BinDelta {
                    low: p.low,
                    high: p.high,
                    success_pct: [pct(p.success, p.episodes), pct(q.success, q.episodes)],
                    mean_steps: [p.mean_steps_success, q.mean_steps_success],
                })
                .filter(|d| d.success_pct[0] != d.success_pct[1] || d.mean_steps[0] != d.mean_steps[1])
                .collect();
            bins.sort_by(|p, q| {
                let change = |d: &BinDelta| (d.success_pct[1] - d.success_pct[0]).abs();
                change(q).total_cmp(&change(p)).then(p.low.total_cmp(&q.low))
            });
            Some(EvalDiff {
                policy: row.clone(),
                episodes: [x.episodes, y.episodes],
                success_pct: [pct(x.success, x.episodes), pct(y.success, y.episodes)],
                mean_steps: [x.mean_steps_success, y.mean_steps_success],
                bins,
            })
        })
        .collect()
}

struct Trees<'a> {
    a: &'a RunLog,
    b: &'a RunLog,
    sa: &'a Scenario,
    sb: &'a Scenario,
}

/// A tree from one log, with what is needed to name its nodes and evaluate its leaf rule.
struct Side {
    tree: Tree,
    by_path: BTreeMap<Vec<(Action, Obs)>, NodeId>,
    leaf: Option<(Vec<crate::learn::JTable>, Vec<String>)>,
    prior: Vec<f64>,
}

fn side(model: &dyn Describe, log: &RunLog, scenario: &Scenario, name: &str) -> Result<Side> {
    let tree = log.tree(scenario, model.num_states(), name)?;
    let names = Names::of(scenario);
    let id = names.tree(name);
    let leaf = match names.tree_of(id).leaf {
        Leaf::Bayes => {
            let set = names.set_names(id);
            Some((log.jtables(&set)?, set))
        }
        Leaf::Rollout { .. } => None,
    };
    let by_path = tree.nodes().map(|n| (tree.path(n), n)).collect();
    let prior = ThetaGrid::of(&scenario.theta).mass;
    Ok(Side { tree, by_path, leaf, prior })
}

fn leaf_choice(side: &Side, node: NodeId) -> Option<String> {
    let (tables, names) = side.leaf.as_ref()?;
    if side.tree.is_terminal(node) {
        return None;
    }
    let belief = posterior(&side.tree, &side.prior, node);
    let refs: Vec<_> = tables.iter().collect();
    Some(names[best_policy(&belief, &refs, side.tree.outcome[node.index()].0).policy].clone())
}

/// Per tree both runs have: node counts, greedy and leaf changes, the largest visit and Q change.
fn tree_diffs(t: Trees<'_>, model: &dyn Describe) -> Result<Vec<TreeDiff>> {
    let name_of = |u: Action| model.actions()[u.0 as usize].to_string();
    let label = |path: &[(Action, Obs)]| {
        if path.is_empty() {
            return "(root)".to_string();
        }
        path.iter().map(|(u, o)| format!("{},{}", name_of(*u), outcome_label(model, o.0))).collect::<Vec<_>>().join(",")
    };
    let action = |u: Option<Action>| u.map(name_of);
    let mut out = Vec::new();
    for name in t.sa.trees.keys().filter(|n| t.sb.trees.contains_key(*n)) {
        let (Ok(x), Ok(y)) = (side(model, t.a, t.sa, name), side(model, t.b, t.sb, name)) else { continue };
        let mut d = TreeDiff {
            tree: name.clone(),
            nodes_a: x.tree.len(),
            nodes_b: y.tree.len(),
            common: 0,
            root_visits: [x.tree.visits(ROOT), y.tree.visits(ROOT)],
            greedy_changed: Vec::new(),
            leaf_changed: Vec::new(),
            largest_visit_change: None,
            largest_q_change: None,
        };
        let (mut best_n, mut best_q) = (0.0f64, 0.0f64);
        for (path, &na) in &x.by_path {
            let Some(&nb) = y.by_path.get(path) else { continue };
            d.common += 1;
            let (ga, gb) = (x.tree.greedy(na), y.tree.greedy(nb));
            if ga != gb && d.greedy_changed.len() < LIST {
                d.greedy_changed.push(NodeChange { path: label(path), a: action(ga), b: action(gb) });
            }
            let (la, lb) = (leaf_choice(&x, na), leaf_choice(&y, nb));
            if la != lb && d.leaf_changed.len() < LIST {
                d.leaf_changed.push(NodeChange { path: label(path), a: la, b: lb });
            }
            for u in (0..x.tree.actions.min(y.tree.actions)).map(Action) {
                let (ea, eb) = (x.tree.edge(na, u), y.tree.edge(nb, u));
                let (n_a, n_b) = (f64::from(x.tree.edge_n[ea]), f64::from(y.tree.edge_n[eb]));
                let change = |a: f64, b: f64| EdgeChange { path: label(path), action: name_of(u), a, b };
                if (n_a - n_b).abs() > best_n {
                    best_n = (n_a - n_b).abs();
                    d.largest_visit_change = Some(change(n_a, n_b));
                }
                let (q_a, q_b) = (x.tree.edge_q[ea], y.tree.edge_q[eb]);
                if n_a > 0.0 && n_b > 0.0 && (q_a - q_b).abs() > best_q {
                    best_q = (q_a - q_b).abs();
                    d.largest_q_change = Some(change(q_a, q_b));
                }
            }
        }
        out.push(d);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
        pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }

    #[test]
    fn digest_rows_name_changed_and_one_sided_stages_in_order() {
        let published = map(&[("run", "a"), ("scenario", "s"), ("tree/x", "t")]);
        let got = map(&[("eval/y", "e"), ("run", "b"), ("scenario", "s")]);
        let d: Vec<DigestRow> = stage_digest_rows(&published, &got).into_iter().filter(|r| !r.same()).collect();
        let names: Vec<&str> = d.iter().map(|r| r.stage.as_str()).collect();
        assert_eq!(names, ["eval/y", "run", "tree/x"]);
        assert_eq!((d[0].a.as_deref(), d[0].b.as_deref()), (None, Some("e")));
        assert!(stage_digest_rows(&published, &published).iter().all(DigestRow::same));
    }
}
