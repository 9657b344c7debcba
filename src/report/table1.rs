//! Table 1 of the paper, for any set of evaluated rows, with the published row beside each row
//! the scenario gives a reference for, and the learner behind every row.

use crate::eval::{Tally, wilson};
use crate::learn::PolicySource;
use crate::pipeline::StageTiming;
use crate::scenario::{Leaf, Names, ResolvedTree, Row, Scenario};
use std::collections::BTreeMap;
use std::fmt::Write;

/// One evaluated row and where its policy came from.
#[derive(Clone, Debug)]
pub struct TableRow {
    pub name: String,
    pub learner: String,
    pub tally: Tally,
}

fn rate(t: &Tally, k: u32) -> String {
    let (lo, hi) = wilson(k, t.episodes);
    format!("{:.2} [{:.2}, {:.2}]", t.percent(k), 100.0 * lo, 100.0 * hi)
}

/// Each policy's source, by policy name.
pub type Sources<'a> = BTreeMap<&'a str, &'a PolicySource>;

fn source(sources: &Sources<'_>, name: &str) -> String {
    match sources.get(name) {
        Some(PolicySource::RobustQ) => "robust Q-learning".into(),
        Some(PolicySource::RobustCe) => "robust certainty equivalence".into(),
        Some(PolicySource::Fixed) => "fixed".into(),
        Some(PolicySource::Mirror { of }) => format!("mirror of {of} ({})", source(sources, of)),
        None => "?".into(),
    }
}

/// What produced a row: a policy's learner, or the tree / replanner over which policy set.
pub fn learner_of(names: &Names, sources: &Sources<'_>, row: &str) -> String {
    // A mirror shares its original's learner; list each learner once.
    let base = |p: &str| match sources.get(p) {
        Some(PolicySource::Mirror { of }) => source(sources, of),
        _ => source(sources, p),
    };
    let set_sources = |tree: &ResolvedTree| {
        let mut kinds: Vec<String> = tree.set.iter().map(|p| base(names.policy_name(*p))).collect();
        kinds.sort();
        kinds.dedup();
        kinds.join(", ")
    };
    match names.row(row) {
        Some(Row::Tree(id)) => {
            let tree = names.tree_of(id);
            let leaf = match tree.leaf {
                Leaf::Bayes => "Bayesian leaf".to_string(),
                Leaf::Rollout { policy, .. } => format!("rollout leaf with {}", names.policy_name(policy)),
            };
            format!("tree D={} over {} ({leaf}; {})", tree.spec.depth, tree.spec.policy_set, set_sources(tree))
        }
        Some(Row::Replanner(id)) => {
            let tree = names.tree_of(id);
            format!("replanning over {} with {}'s counts ({})", tree.spec.policy_set, tree.name, set_sources(tree))
        }
        Some(Row::Policy(_)) | None => source(sources, row),
    }
}

/// One row per policy: success %, outside %, over % (each with its 95 % Wilson interval), mean
/// steps of the successes, mean cost ± standard error, the learner; under a row with a
/// published reference, the paper's numbers.
pub fn table1(scenario: &Scenario, rows: &[TableRow]) -> String {
    let cap = scenario.evaluation.step_cap;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| policy | episodes | success % [95% CI] | outside % [95% CI] | {cap}-step-over % [95% CI] | mean steps (successes) | mean cost ± se | learner |"
    );
    let _ = writeln!(md, "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |");
    for row in rows {
        let t = &row.tally;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {:.3} ± {:.3} | {} |",
            row.name,
            t.episodes,
            rate(t, t.success),
            rate(t, t.outside),
            rate(t, t.over),
            t.mean_steps_success,
            t.mean_cost,
            t.cost_se,
            row.learner
        );
        if let Some(r) = scenario.evaluation.reference.get(&row.name) {
            let _ = writeln!(
                md,
                "| ↳ paper: {} | 50000 | {:.1} | {:.1} | {:.1} | {:.1} | | Hishinuma & Senda 2018, Table 1 |",
                r.label, r.success_pct, r.outside_pct, r.over_pct, r.mean_steps
            );
        }
    }
    if let Some(targets) = super::shape::shape_targets(rows) {
        md.push_str(&targets);
    }
    md
}

/// Wall and CPU time, CPU use (CPU s / (wall s × threads)), transitions, transitions/s,
/// physics steps per simulated transition, transitions answered from memory and hold-cap hits
/// per stage, and the process's peak memory, per stage and for the run.
pub fn timings_md(timings: &[StageTiming], threads: usize, peak_memory_bytes: u64) -> String {
    let mut md = format!(
        "Threads: {threads}. Peak memory: {:.0} MB.\n\n| stage | wall s | CPU s | CPU use % | transitions | transitions/s (wall) | remembered | physics steps / simulated transition | hold caps | peak memory MB |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n",
        peak_memory_bytes as f64 / 1e6
    );
    for t in timings {
        let rate = if t.wall_s > 0.0 { t.transitions as f64 / t.wall_s } else { 0.0 };
        let simulated = t.transitions.saturating_sub(t.remembered);
        let steps = if simulated > 0 { t.physics_steps as f64 / simulated as f64 } else { 0.0 };
        let busy = if t.wall_s > 0.0 { 100.0 * t.cpu_s / (t.wall_s * threads as f64) } else { 0.0 };
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.2} | {:.0} | {} | {:.0} | {} | {:.1} | {} | {:.0} |",
            t.stage,
            t.wall_s,
            t.cpu_s,
            busy,
            t.transitions,
            rate,
            t.remembered,
            steps,
            t.hold_caps,
            t.peak_memory_bytes as f64 / 1e6
        );
    }
    md
}
