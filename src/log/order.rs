//! The order a run writes its records in, checked over a whole file. The pipeline writes stage
//! after stage, each stage's units (learners, policies, J tables, trees, rows) in index order
//! and its digests where the stage notes them; a valid MCAP file holding tenon's records in
//! another order, twice, or about names its scenario lacks was not written by tenon. Every
//! command refuses it at the first record out of place (exit 2), rather than reading a
//! different run out of it.

use super::mcap_read::{Logged, RunLog};
use crate::error::{Error, Result};
use crate::record::{DigestRecord, Kind, Stage};
use crate::scenario::{Names, Scenario};
use std::collections::BTreeSet;

/// Where a record sits in a run: (stage rank, then a pair whose order depends on the stage).
type Place = (usize, usize, usize);

/// The rank after every stage: the `run` digest, then the writer's summary.
const END: usize = Stage::ALL.len() + 1;

/// Checks that `log`'s records come in the order a run of `scenario` writes them, each
/// one-per-run record (policy, tally, digest) once.
pub fn check_order(log: &RunLog, scenario: &Scenario) -> Result<()> {
    let names = Names::of(scenario);
    let mut last: Option<(Place, &Logged)> = None;
    let mut singletons: BTreeSet<Place> = BTreeSet::new();
    for m in &log.sequence {
        let here =
            place(m, scenario, &names).map_err(|found| out_of_place(log, m, "a record about a name of the run's scenario", found))?;
        if let Some((before, previous)) = last
            && here < before
        {
            let found = format!("{} after {}", m.topic.path(), previous.topic.path());
            return Err(out_of_place(log, m, "records in the order a run writes them (stage by stage, each in index order)", found));
        }
        if matches!(m.topic.kind, Kind::Policy | Kind::Tally | Kind::Digest | Kind::RunSummary) && !singletons.insert(here) {
            return Err(out_of_place(log, m, "one record of its kind per run", format!("a second {} record", m.topic.path())));
        }
        last = Some((here, m));
    }
    Ok(())
}

fn out_of_place(log: &RunLog, m: &Logged, expected: &str, found: String) -> Error {
    Error::RunFile { file: log.file.clone(), offset: m.offset, expected: expected.to_string(), found }
}

/// The place of one record, or what is wrong with its name.
fn place(m: &Logged, scenario: &Scenario, names: &Names) -> std::result::Result<Place, String> {
    match m.topic.kind {
        Kind::RunSummary => Ok((END, 1, 0)),
        Kind::Digest => {
            let digest: DigestRecord =
                serde_json::from_value(m.value.clone()).map_err(|e| format!("a digest record that does not parse: {e}"))?;
            match digest.stage.as_str() {
                "scenario" => Ok((0, 0, 0)),
                "run" => Ok((END, 0, 0)),
                name => {
                    let stage = Stage::of_digest(name).ok_or_else(|| format!("a digest of `{name}`"))?;
                    let unit = name.split_once('/').map_or("", |(_, unit)| unit);
                    in_stage(stage, unit, Phase::Digest, scenario, names).ok_or_else(|| format!("a digest of `{name}`"))
                }
            }
        }
        _ => {
            let stage = m.topic.stage.ok_or_else(|| format!("{} without a stage", m.topic.path()))?;
            let phase = if m.topic.kind == Kind::Tally { Phase::Tally } else { Phase::Work };
            in_stage(stage, &m.topic.name, phase, scenario, names).ok_or_else(|| format!("{} about `{}`", m.topic.path(), m.topic.name))
        }
    }
}

/// What part of a unit's output a record is, in the order a unit writes them.
#[derive(Clone, Copy)]
enum Phase {
    /// Episodes, transitions, simulations, nodes, policies, J-table rows.
    Work = 0,
    /// An evaluation row's tally.
    Tally = 1,
    Digest = 2,
}

/// The place of a record of `stage` about `unit`. Learners, policies and trees are written unit
/// by unit with all their digests after the last one; J tables and evaluation rows each close
/// with their own digest (a row with its tally first).
fn in_stage(stage: Stage, unit: &str, phase: Phase, scenario: &Scenario, names: &Names) -> Option<Place> {
    let rank = 1 + Stage::ALL.iter().position(|s| *s == stage)?;
    let phase = phase as usize;
    match stage {
        Stage::Learn => Some((rank, phase, scenario.learners.keys().position(|l| l == unit)?)),
        Stage::Policy => Some((rank, phase, names.policies().position(|(_, p)| p == unit)?)),
        Stage::Jtable => Some((rank, names.in_policy_sets().iter().position(|p| names.policy_name(*p) == unit)?, phase)),
        Stage::Tree => Some((rank, phase, names.trees().position(|(_, t)| t.name == unit)?)),
        Stage::Eval => Some((rank, scenario.evaluation.policies.iter().position(|r| r == unit)?, phase)),
    }
}
