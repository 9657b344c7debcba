//! How long a run would take on N machines, from its work units' measured wall times: stages
//! run one after another (each waits for the merge of the one before), and within a stage a unit
//! goes to shard `index mod N`, as `tenon run --shard K/N` assigns it, so a stage lasts as long
//! as its busiest shard; the units its merge computes (the J tables' refinement rounds) follow
//! in full on one machine. Reading units back is left out (it is not measured here).

use crate::pipeline::UnitTimes;
use crate::record::Stage;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Machine counts the table shows.
pub const MACHINES: [u32; 3] = [1, 8, 64];

/// The stage's length on `n` machines: the largest sum of unit times over one shard's units,
/// given the finished units as (index, wall seconds).
pub fn stage_on(done: &[(usize, f64)], n: u32) -> f64 {
    let count = n.max(1) as usize;
    let mut shards = vec![0.0f64; count];
    for (i, t) in done {
        shards[i % count] += t;
    }
    shards.into_iter().fold(0.0, f64::max)
}

/// The stage's length on `n` machines: its busiest shard, then the units its merge computes.
pub fn stage_times_on(times: &UnitTimes, n: u32) -> f64 {
    let merge_from = times.merge_from.unwrap_or(usize::MAX);
    let sharded: Vec<(usize, f64)> = times.done.iter().copied().filter(|(i, _)| *i < merge_from).collect();
    let merged: f64 = times.done.iter().filter(|(i, _)| *i >= merge_from).map(|(_, t)| t).sum();
    stage_on(&sharded, n) + merged
}

/// The markdown table of the critical path, a row per stage with units and one column per
/// machine count, and the run's total; empty when no unit was timed. A stage not finished
/// shows its units as "done of all" and its columns cover the finished ones only.
pub fn critical_path_md(unit_times: &BTreeMap<Stage, UnitTimes>) -> String {
    if unit_times.values().all(|t| t.done.is_empty()) {
        return String::new();
    }
    let mut md = String::from(
        "\n## Critical path on N machines (from the work units' wall times)\n\nEach unit's wall seconds as measured in this run (units that ran side by side on this machine's threads shared its cores); a stage on N machines lasts as long as its busiest `--shard K/N`, plus the units its merge computes (the J tables' refinement rounds: they read the stage's earlier units).\n\n| stage | units | unit s (sum) | longest unit s |",
    );
    for n in MACHINES {
        let _ = write!(md, " N = {n} s |");
    }
    md.push_str("\n| --- | ---: | ---: | ---: |");
    md.push_str(&" ---: |".repeat(MACHINES.len()));
    md.push('\n');
    let mut totals = [0.0f64; MACHINES.len()];
    for (stage, times) in unit_times {
        let walls = times.done.iter().map(|(_, t)| *t);
        let longest = walls.clone().fold(0.0, f64::max);
        let units = match times.done.len() {
            done if done >= times.of => done.to_string(),
            done => format!("{done} of {}", times.of),
        };
        let _ = write!(md, "| {} | {units} | {:.1} | {:.1} |", stage.name(), walls.sum::<f64>(), longest);
        for (k, n) in MACHINES.iter().enumerate() {
            let s = stage_times_on(times, *n);
            totals[k] += s;
            let _ = write!(md, " {s:.1} |");
        }
        md.push('\n');
    }
    md.push_str("| run (stages in sequence) | | | |");
    for t in totals {
        let _ = write!(md, " {t:.1} |");
    }
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stage_lasts_as_long_as_its_busiest_shard() {
        let times: Vec<(usize, f64)> = [5.0, 1.0, 1.0, 1.0, 2.0].into_iter().enumerate().collect();
        assert_eq!(stage_on(&times, 1), 10.0);
        // Shard 0 of 2 takes units 0, 2, 4 (8 s), shard 1 units 1, 3 (2 s).
        assert_eq!(stage_on(&times, 2), 8.0);
        assert_eq!(stage_on(&times, 64), 5.0, "more machines than units: the longest unit");
        let all = |done: Vec<(usize, f64)>| UnitTimes { of: done.len(), done, merge_from: None };
        let md = critical_path_md(&BTreeMap::from([(Stage::Tree, all(times.clone())), (Stage::Learn, all(vec![(0, 3.0)]))]));
        assert!(md.contains("| learn | 1 | 3.0 | 3.0 | 3.0 | 3.0 | 3.0 |"), "{md}");
        assert!(md.contains("| run (stages in sequence) | | | | 13.0 | 8.0 | 8.0 |"), "{md}");
        assert_eq!(critical_path_md(&BTreeMap::new()), "");
    }

    #[test]
    fn a_stage_not_finished_counts_its_finished_units_by_their_own_index() {
        // Units 1 and 3 of 4 done: on 2 machines both are shard 1's (1 + 3 s).
        let md =
            critical_path_md(&BTreeMap::from([(Stage::Jtable, UnitTimes { of: 4, done: vec![(1, 1.0), (3, 3.0)], merge_from: None })]));
        assert!(md.contains("| jtable | 2 of 4 | 4.0 | 3.0 | 4.0 | 3.0 | 3.0 |"), "{md}");
        assert_eq!(stage_on(&[(1, 1.0), (3, 3.0)], 2), 4.0);
    }

    #[test]
    fn the_units_a_merge_computes_count_in_full_on_any_number_of_machines() {
        // Units 0–3 go to the shards (1, 2, 3, 4 s), units 4 and 5 (10 s, 20 s) to the merge.
        let times = UnitTimes { of: 6, done: [1.0, 2.0, 3.0, 4.0, 10.0, 20.0].into_iter().enumerate().collect(), merge_from: Some(4) };
        assert_eq!(stage_times_on(&times, 1), 40.0);
        assert_eq!(stage_times_on(&times, 2), 6.0 + 30.0, "shard 1 of 2 takes units 1 and 3");
        assert_eq!(stage_times_on(&times, 64), 4.0 + 30.0);
        let md = critical_path_md(&BTreeMap::from([(Stage::Jtable, times)]));
        assert!(md.contains("| jtable | 6 | 40.0 | 20.0 | 40.0 | 34.0 | 34.0 |"), "{md}");
    }
}
