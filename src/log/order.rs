//! The order a run writes its records in, checked over a whole file. The pipeline writes stage
//! after stage, each stage's units (learners, policies, J tables, trees, rows) in index order
//! and its digests where the stage notes them; a valid MCAP file holding tenon's records in
//! another order, twice, or about names its scenario lacks was not written by tenon. Every
//! command refuses it at the first record out of place (exit 2), rather than reading a
//! different run out of it.

use super::mcap_read::{Logged, RunLog};
use crate::error::{Error, Result};
use crate::record::{Kind, Stage};
use crate::scenario::{Names, Scenario};
use std::collections::{BTreeMap, BTreeSet};

/// Where a record sits in a run: (stage rank, then a pair whose order depends on the stage).
type Place = (usize, usize, usize);

/// The rank after every stage: the `run` digest, then the writer's summary.
const END: usize = Stage::ALL.len() + 1;

/// Checks that `log`'s records come in the order a run of `scenario` writes them, each
/// one-per-run record (policy, tally, digest) once.
pub fn check_order(log: &RunLog, scenario: &Scenario) -> Result<()> {
    let units = Units::of(scenario);
    let mut last: Option<(Place, &Logged)> = None;
    let mut singletons: BTreeSet<Place> = BTreeSet::new();
    for m in &log.sequence {
        let here = place(m, &units).map_err(|found| out_of_place(log, m, "a record about a name of the run's scenario", found))?;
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

/// Each stage's units in the order the stage writes them: learners, policies, J tables (the
/// policies of some set), trees, evaluated rows.
struct Units(BTreeMap<Stage, BTreeMap<String, usize>>);

impl Units {
    fn of(scenario: &Scenario) -> Units {
        let names = Names::of(scenario);
        let in_sets: Vec<String> = names.in_policy_sets().into_iter().map(|p| names.policy_name(p).to_string()).collect();
        let stages: [(Stage, Vec<String>); 5] = [
            (Stage::Learn, scenario.learners.keys().cloned().collect()),
            (Stage::Policy, names.policies().map(|(_, p)| p.to_string()).collect()),
            (Stage::Jtable, in_sets),
            (Stage::Tree, names.trees().map(|(_, t)| t.name.clone()).collect()),
            (Stage::Eval, scenario.evaluation.policies.clone()),
        ];
        Units(stages.into_iter().map(|(stage, units)| (stage, units.into_iter().enumerate().map(|(i, u)| (u, i)).collect())).collect())
    }

    /// The place of a record of `stage` about `unit`. Learners, policies and trees are written
    /// unit by unit with all their digests after the last one; J tables each close with their
    /// own digest; evaluation rows run together (their episodes interleave, episode by
    /// episode) and then close one by one, each with its tally and digest.
    fn place(&self, stage: Stage, unit: &str, phase: Phase) -> Option<Place> {
        let rank = 1 + Stage::ALL.iter().position(|s| *s == stage)?;
        let index = *self.0.get(&stage)?.get(unit)?;
        Some(match (stage, phase) {
            (Stage::Learn | Stage::Policy | Stage::Tree, _) => (rank, phase as usize, index),
            (Stage::Jtable, _) => (rank, index, phase as usize),
            (Stage::Eval, Phase::Work) => (rank, 0, 0),
            (Stage::Eval, _) => (rank, 1 + index, phase as usize),
        })
    }
}

/// The place of one record, or what is wrong with its name.
fn place(m: &Logged, units: &Units) -> std::result::Result<Place, String> {
    match m.topic.kind {
        Kind::RunSummary => Ok((END, 1, 0)),
        Kind::Digest => match m.value.get("stage").and_then(|v| v.as_str()) {
            None => Err("a digest record without its stage".to_string()),
            Some("scenario") => Ok((0, 0, 0)),
            Some("run") => Ok((END, 0, 0)),
            Some(name) => {
                let stage = Stage::of_digest(name).ok_or_else(|| format!("a digest of `{name}`"))?;
                let unit = name.split_once('/').map_or("", |(_, unit)| unit);
                units.place(stage, unit, Phase::Digest).ok_or_else(|| format!("a digest of `{name}`"))
            }
        },
        _ => {
            let stage = m.topic.stage.ok_or_else(|| format!("{} without a stage", m.topic.path()))?;
            let phase = if m.topic.kind == Kind::Tally { Phase::Tally } else { Phase::Work };
            units.place(stage, &m.topic.name, phase).ok_or_else(|| format!("{} about `{}`", m.topic.path(), m.topic.name))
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
