//! Table 1 of the paper, for any set of evaluated rows, with the published row beside each row
//! the scenario gives a reference for, and the learner behind every row.

use crate::eval::{Tally, wilson};
use crate::learn::PolicySource;
use crate::pipeline::{StageTiming, TOTAL_ROW};
use crate::record::Stage;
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
    md.push_str(&success_by_cell(scenario, rows));
    md
}

/// Success % of every row per θ cell of the scenario's grid (the evaluation's bins merged by
/// their midpoints), and, per policy set, its best member in the first and last cell: the
/// Bayesian leaf can only be as good as the best policy of its set at each θ, so a set none of
/// whose members succeeds at an end of Θ caps every tree over it there (issue 10, finding 2).
pub fn success_by_cell(scenario: &Scenario, rows: &[TableRow]) -> String {
    let edges = &scenario.theta.grid.edges;
    let cells = edges.len().saturating_sub(1);
    if cells == 0 || rows.is_empty() {
        return String::new();
    }
    let grid = crate::grid::ThetaGrid::of(&scenario.theta);
    let per_cell = |t: &Tally| {
        let mut counts = vec![(0u32, 0u32); cells];
        for b in &t.bins {
            let c = &mut counts[grid.cell_of(0.5 * (b.low + b.high))];
            c.0 += b.success;
            c.1 += b.episodes;
        }
        counts.into_iter().map(|(k, n)| if n == 0 { None } else { Some(100.0 * f64::from(k) / f64::from(n)) }).collect::<Vec<_>>()
    };
    let mm = |x: f64| format!("{:+.2}", x * 1e3);
    let mut md = String::from("\nSuccess % per θ cell (mm):\n\n| row |");
    for w in edges.windows(2) {
        let _ = write!(md, " [{}, {}) |", mm(w[0]), mm(w[1]));
    }
    md.push_str("\n| --- |");
    md.push_str(&" ---: |".repeat(cells));
    md.push('\n');
    let mut by_name = BTreeMap::new();
    let mut blank = false;
    for row in rows {
        let values = per_cell(&row.tally);
        blank |= values.iter().any(Option::is_none);
        let _ = write!(md, "| {} |", row.name);
        for v in &values {
            match v {
                Some(v) => {
                    let _ = write!(md, " {v:.1} |");
                }
                None => md.push_str(" |"),
            }
        }
        md.push('\n');
        by_name.insert(row.name.as_str(), values);
    }
    md.push('\n');
    if blank {
        // Learner-only beds evaluate on part of Θ, or on bins that straddle the grid's edges.
        md.push_str(
            "A blank cell had no episode: no evaluation bin's midpoint lies in it (`evaluation.theta` and `evaluation.bins` decide).\n",
        );
    }
    for (set, members) in &scenario.policy_sets {
        let best = |cell: usize| {
            members.iter().filter_map(|m| Some((by_name.get(m.as_str())?[cell]?, m.as_str()))).max_by(|a, b| a.0.total_cmp(&b.0))
        };
        let show = |b: Option<(f64, &str)>| b.map_or("not evaluated".to_string(), |(v, m)| format!("{m} {v:.1} %"));
        let missing: Vec<&str> = members.iter().map(String::as_str).filter(|m| !by_name.contains_key(m)).collect();
        let _ = write!(md, "{set}'s best member: first cell {}, last cell {}", show(best(0)), show(best(cells - 1)));
        if !missing.is_empty() {
            let _ = write!(md, " (not evaluated: {})", missing.join(", "));
        }
        md.push('\n');
    }
    let tallies: BTreeMap<&str, &Tally> = rows.iter().map(|r| (r.name.as_str(), &r.tally)).collect();
    for (set, members) in &scenario.policy_sets {
        let Some(tallies) = members.iter().map(|m| tallies.get(m.as_str()).copied()).collect::<Option<Vec<&Tally>>>() else { continue };
        if let Some((success, steps)) = informed_member(&tallies) {
            let _ = writeln!(
                md,
                "{set} with θ known to an evaluation bin (in each, the member with the most successes, then the fewest steps): {success:.2} % at {steps:.2} mean steps"
            );
        }
    }
    md
}

/// (success %, mean steps of the successes) of a controller that knows θ's evaluation bin and
/// follows the member that succeeds most often there (the fewest mean steps on ties). A tree
/// over the set that hands over after reading θ does about this well: its steps say how much
/// faster than π^r_b0 a tree over the set can be (issue 10's "3 steps below"). `None` unless
/// every member's tally has the same bins (rows share each episode's θ).
fn informed_member(members: &[&Tally]) -> Option<(f64, f64)> {
    let first = members.first()?;
    let same_bins =
        members.iter().all(|t| t.bins.len() == first.bins.len() && t.bins.iter().zip(&first.bins).all(|(a, b)| a.episodes == b.episodes));
    if !same_bins {
        return None;
    }
    let (mut episodes, mut success, mut steps) = (0u32, 0u32, 0.0);
    for b in 0..first.bins.len() {
        let best = members.iter().map(|t| &t.bins[b]).reduce(|x, y| {
            if y.success > x.success || (y.success == x.success && y.mean_steps_success < x.mean_steps_success) { y } else { x }
        })?;
        episodes += best.episodes;
        success += best.success;
        steps += best.mean_steps_success * f64::from(best.success);
    }
    (episodes > 0 && success > 0).then(|| (100.0 * f64::from(success) / f64::from(episodes), steps / f64::from(success)))
}

/// CPU use below which timings.md says why a stage left a core idle (issue 11's goal).
const BUSY_PCT: f64 = 90.0;

/// Wall seconds below which a stage's CPU use is not a measure: /proc counts CPU time in
/// clock ticks of 10 ms.
const MEASURABLE_S: f64 = 1.0;

/// Wall and CPU time, CPU use (CPU s / (wall s × threads)), transitions, transitions/s,
/// physics steps per simulated transition, transitions answered from memory and hold-cap hits
/// per stage, and the process's peak memory, per stage and for the run; then a line for each
/// stage that kept fewer than 90 % of the threads busy, saying why it can.
pub fn timings_md(timings: &[StageTiming], threads: usize, peak_memory_bytes: u64) -> String {
    let mut md = format!(
        "Threads: {threads}. Peak memory: {:.0} MB.\n\n| stage | wall s | CPU s | CPU use % | transitions | transitions/s (wall) | remembered | physics steps / simulated transition | of them without rapier % | hold caps | peak memory MB |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n",
        peak_memory_bytes as f64 / 1e6
    );
    for t in timings {
        let rate = if t.wall_s > 0.0 { t.transitions as f64 / t.wall_s } else { 0.0 };
        let simulated = t.transitions.saturating_sub(t.remembered);
        let steps = if simulated > 0 { t.physics_steps as f64 / simulated as f64 } else { 0.0 };
        let busy = cpu_use_pct(t, threads);
        let alone = if t.physics_steps > 0 { 100.0 * t.alone_steps as f64 / t.physics_steps as f64 } else { 0.0 };
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.2} | {:.0} | {} | {:.0} | {} | {:.1} | {:.1} | {} | {:.0} |",
            t.stage,
            t.wall_s,
            t.cpu_s,
            busy,
            t.transitions,
            rate,
            t.remembered,
            steps,
            alone,
            t.hold_caps,
            t.peak_memory_bytes as f64 / 1e6
        );
    }
    let idle: Vec<String> = timings.iter().filter_map(|t| idle_reason(t, threads)).collect();
    if !idle.is_empty() {
        let _ = write!(md, "\nBelow {BUSY_PCT:.0} % CPU use:\n\n{}", idle.join(""));
    }
    md
}

/// CPU s / (wall s × threads), in percent; 0 for a stage that took no time.
fn cpu_use_pct(t: &StageTiming, threads: usize) -> f64 {
    if t.wall_s > 0.0 { 100.0 * t.cpu_s / (t.wall_s * threads as f64) } else { 0.0 }
}

/// Why `t` kept fewer than [`BUSY_PCT`] of `threads` busy, as a list line; `None` when it did
/// not (or there is one thread, which a stage always keeps busy or waits on the log).
fn idle_reason(t: &StageTiming, threads: usize) -> Option<String> {
    let busy = cpu_use_pct(t, threads);
    if threads < 2 || busy >= BUSY_PCT || t.stage == TOTAL_ROW {
        return None;
    }
    Some(if t.stage == Stage::Policy.name() {
        format!("- policy: {:.3} s on one thread by design: fixed rules and mirrored tables are copied, not simulated\n", t.wall_s)
    } else if t.wall_s < MEASURABLE_S {
        format!("- {}: {:.3} s, too short to measure (the kernel counts CPU time in 10 ms ticks)\n", t.stage, t.wall_s)
    } else {
        format!(
            "- {}: {busy:.0} %: part of its {:.1} s had fewer units left than threads; a search or a learner is one sequential unit (its longest unit: the critical path in timings.md)\n",
            t.stage, t.wall_s
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::BinTally;

    fn timing(stage: &str, wall_s: f64, cpu_s: f64) -> StageTiming {
        StageTiming {
            stage: stage.into(),
            wall_s,
            transitions: 0,
            physics_steps: 0,
            hold_caps: 0,
            remembered: 0,
            alone_steps: 0,
            cpu_s,
            peak_memory_bytes: 0,
        }
    }

    /// Stages under 90 % of the threads get a line each (the paper run's 16 ms policy stage at
    /// 31 %, a J stage at 83 % as with one refinement pilot, a stage too short to measure); busy
    /// stages, the total and a one-thread run get none.
    #[test]
    fn stages_that_leave_a_core_idle_say_why() {
        let stages = [
            timing("learn", 342.2, 678.2),
            timing("policy", 0.016, 0.01),
            timing("jtable", 572.1, 949.7),
            timing("tree", 0.4, 0.2),
            timing("eval", 517.6, 1029.9),
        ];
        let md = timings_md(&stages, 2, 0);
        let notes = &md[md.find("Below 90 % CPU use:").expect("a note")..];
        assert_eq!(
            notes,
            "Below 90 % CPU use:\n\n\
             - policy: 0.016 s on one thread by design: fixed rules and mirrored tables are copied, not simulated\n\
             - jtable: 83 %: part of its 572.1 s had fewer units left than threads; a search or a learner is one sequential unit (its longest unit: the critical path in timings.md)\n\
             - tree: 0.400 s, too short to measure (the kernel counts CPU time in 10 ms ticks)\n"
        );
        assert!(!timings_md(&[stages[0].clone(), stages[4].clone(), timing("total (stages + log)", 1.0, 0.1)], 2, 0).contains("Below"));
        assert!(!timings_md(&stages, 1, 0).contains("Below"));
    }

    /// A tally of 10 episodes per evaluation bin, succeeding in every bin but those whose
    /// midpoint `fails`.
    fn tally(edges: &[f64], fails: impl Fn(f64) -> bool) -> Tally {
        let bins: Vec<BinTally> = edges
            .windows(2)
            .map(|w| {
                let success = if fails(0.5 * (w[0] + w[1])) { 0 } else { 10 };
                BinTally { low: w[0], high: w[1], episodes: 10, success, mean_steps_success: 0.0, mean_cost: 0.0 }
            })
            .collect();
        let success = bins.iter().map(|b| b.success).sum();
        let episodes = bins.iter().map(|b| b.episodes).sum();
        Tally { episodes, success, outside: 0, over: episodes - success, mean_steps_success: 0.0, mean_cost: 0.0, cost_se: 0.0, bins }
    }

    #[test]
    fn success_per_cell_merges_bins_and_names_each_sets_best_member_at_the_ends() {
        let scenario = crate::load_scenario(std::path::Path::new("scenarios/peg_in_hole.toml"), Some("ci")).unwrap();
        let bins = scenario.evaluation.bins.as_deref().unwrap();
        assert_eq!((bins.len(), scenario.theta.grid.edges.len()), (41, 9));
        let row = |name: &str, tally| TableRow { name: name.into(), learner: String::new(), tally };
        // robust fails below −1.7 mm (3 of the first cell's 5 bins), its mirror above +1.7 mm.
        let rows = [row("robust", tally(bins, |t| t < -0.0017)), row("robust-mirror", tally(bins, |t| t > 0.0017))];
        let md = success_by_cell(&scenario, &rows);
        let lines: Vec<&str> = md.lines().skip_while(|l| !l.starts_with("| row |")).collect();
        assert_eq!(lines[2], "| robust | 40.0 | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 |", "{md}");
        assert_eq!(lines[3], "| robust-mirror | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 | 40.0 |", "{md}");
        assert!(lines[0].starts_with("| row | [-2.00, -1.50) | [-1.50, -1.00) |"), "{md}");
        assert!(lines[0].ends_with(" [+1.50, +2.00) |") && lines[4].is_empty(), "{md}");
        assert!(md.contains("M1's best member: first cell robust-mirror 100.0 %, last cell robust 100.0 %\n"), "{md}");
        assert!(md.contains("F's best member: first cell not evaluated, last cell not evaluated (not evaluated: feel, down)"), "{md}");
        assert!(md.contains("(not evaluated: robust-left, robust-left-mirror)"), "{md}");
        // Knowing the bin, M1 follows the mirror below −1.7 mm and robust above +1.7 mm.
        assert!(md.contains("M1 with θ known to an evaluation bin (in each, the member with the most successes, then the fewest steps): 100.00 % at 0.00 mean steps\n"), "{md}");
        assert!(!md.contains("M2 with θ known"), "M2's left members are not evaluated: {md}");
    }

    /// A cell no evaluation bin reaches is blank, and the table says why; a table without
    /// blanks carries no such line (so a run over all of Θ writes the table it wrote before).
    #[test]
    fn blank_cells_are_explained_only_when_there_are_some() {
        let scenario = crate::load_scenario(std::path::Path::new("scenarios/peg_in_hole.toml"), Some("ci")).unwrap();
        let bins = scenario.evaluation.bins.as_deref().unwrap();
        let row = |tally| [TableRow { name: "robust-left".into(), learner: String::new(), tally }];
        // The left learner's bed evaluates on [−2, −1] mm: the first 10 bins.
        let md = success_by_cell(&scenario, &row(tally(&bins[..11], |t| t < -0.0019)));
        assert!(md.contains("| robust-left | 80.0 | 100.0 | | | | | | |\n\nA blank cell had no episode"), "{md}");
        let md = success_by_cell(&scenario, &row(tally(bins, |_| false)));
        assert!(!md.contains("blank"), "{md}");
    }

    #[test]
    fn the_informed_member_takes_the_most_successes_then_the_fewest_steps_per_bin() {
        let tally = |bins: [(u32, f64); 2]| {
            let bins: Vec<BinTally> = bins
                .iter()
                .zip([(-1.0, 0.0), (0.0, 1.0)])
                .map(|(&(success, steps), (low, high))| BinTally {
                    low,
                    high,
                    episodes: 10,
                    success,
                    mean_steps_success: steps,
                    mean_cost: 0.0,
                })
                .collect();
            Tally { episodes: 20, success: 0, outside: 0, over: 0, mean_steps_success: 0.0, mean_cost: 0.0, cost_se: 0.0, bins }
        };
        let a = tally([(10, 20.0), (5, 10.0)]);
        let b = tally([(10, 16.0), (8, 30.0)]);
        // Bin 0: a tie at 10 successes goes to b's 16 steps; bin 1: b's 8 successes at 30 steps.
        // 18 of 20 = 90 %, (10·16 + 8·30)/18 = 400/18 steps.
        assert_eq!(informed_member(&[&a, &b]), Some((90.0, 400.0 / 18.0)));
        assert_eq!(informed_member(&[&b, &a]), Some((90.0, 400.0 / 18.0)));
        let mut other = b.clone();
        other.bins[1].episodes = 9;
        assert_eq!(informed_member(&[&a, &other]), None, "rows that did not share θ");
    }
}
