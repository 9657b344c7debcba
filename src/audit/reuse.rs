//! What an earlier run can lend a new one: its policies and J tables, when everything upstream of
//! the trees is the same (`tenon run --reuse`), so that search settings and evaluation can be
//! varied without re-learning; or only its policies (`--from jtable`), so that J-table settings
//! can be varied too. Replay of a single stage reads its inputs the same way.

use super::diff::{KeyChange, scenario_changes};
use super::replay::written_by;
use crate::error::{Error, Result};
use crate::learn::{JTable, Policy};
use crate::log::RunLog;
use crate::pipeline::Upstream;
use crate::record::{Message, Stage, Topic};
use crate::scenario::{Names, PolicyId, Scenario};
use std::collections::BTreeMap;

/// Scenario sections the trees and the evaluation do not feed back into: a reusing run may
/// change these and nothing else. (`name` only labels the run.)
const DOWNSTREAM_KEYS: [&str; 4] = ["name", "trees", "replanners", "evaluation"];
/// What a run that starts at the J tables may change besides.
const JTABLE_KEYS: [&str; 2] = ["jtables", "policy_sets"];

/// Every policy of `scenario`, from its record in `log`.
pub fn logged_policies(log: &RunLog, names: &Names) -> Result<BTreeMap<PolicyId, Policy>> {
    names.policies().map(|(id, name)| Ok((id, log.policy(name)?))).collect()
}

/// The J table of every policy in one of `scenario`'s policy sets, from its rows in `log`, with
/// `scenario`'s fallback value for states no cell visited; a table of another shape than the
/// scenario's θ grid and model is refused, naming it.
pub fn logged_jtables(log: &RunLog, scenario: &Scenario, names: &Names) -> Result<BTreeMap<PolicyId, JTable>> {
    let fallback = crate::learn::unvisited_value(&scenario.jtables, scenario.costs.step);
    let cells = scenario.theta.grid.edges.len() as u32 - 1;
    let states = crate::model::describe(scenario).num_states();
    let mut tables = BTreeMap::new();
    for id in names.in_policy_sets() {
        let name = names.policy_name(id);
        if log.logged(&Topic::jtable(name)).next().is_none() {
            return Err(Error::Usage(format!("{}: the run has no J table for `{name}` (it was cut before the J tables?)", log.file)));
        }
        let mut table = log.jtable(name)?;
        if (table.cells, table.states) != (cells, states) {
            return Err(Error::Usage(format!(
                "{}: {}: {} cells × {} states, but the scenario's θ grid and model have {cells} × {states}",
                log.file,
                Topic::jtable(name).path(),
                table.cells,
                table.states
            )));
        }
        table.fallback = fallback;
        tables.insert(id, table);
    }
    Ok(tables)
}

/// The upstream of `log` for `scenario`, refused (naming the keys) if `scenario` differs from
/// the logged one anywhere but in its trees, replanners and evaluation, or if the log lacks a
/// policy or J table the scenario's policy sets need.
///
/// `first` is the first stage the new run runs: [`Stage::Tree`] (policies and J tables reused) or
/// [`Stage::Jtable`] (policies only; refused for the `q` fallback, which reads the learners' Q
/// tables, and the log does not hold them).
pub fn upstream(log: &RunLog, file: &str, scenario: &Scenario, first: Stage) -> Result<Upstream> {
    if let Some(why) = log.incomplete() {
        return Err(Error::Usage(format!("--reuse {file}: the file holds only part of a run ({why}); reuse a finished run")));
    }
    let from_jtables = match first {
        Stage::Tree => false,
        Stage::Jtable if scenario.jtables.fallback == crate::scenario::Fallback::Q => {
            return Err(Error::Usage(format!(
                "--reuse {file} --from jtable: jtables.fallback = \"q\" reads the learners' Q tables, which a run file does not hold; use \"cap\" or \"improper\", or run every stage"
            )));
        }
        Stage::Jtable => true,
        other => return Err(Error::Usage(format!("--from {}: a reusing run starts at `jtable` or `tree`", other.name()))),
    };
    let logged = log.scenario()?;
    // Refined J tables are searched for on the trees and started where the evaluation starts.
    let feeds_jtables =
        |key: &str| scenario.jtables.refine.is_some() && (key.split('.').next() == Some("trees") || key.starts_with("evaluation.start"));
    let may_differ = |key: &str| {
        let section = key.split('.').next().unwrap_or_default();
        (DOWNSTREAM_KEYS.contains(&section) && (from_jtables || !feeds_jtables(key))) || (from_jtables && JTABLE_KEYS.contains(&section))
    };
    let upstream_changes: Vec<String> = scenario_changes(&logged, scenario)
        .into_iter()
        .filter(|c| !may_differ(&c.key))
        .map(|c| format!("{} {} -> {}", c.key, KeyChange::show(&c.a), KeyChange::show(&c.b)))
        .collect();
    if !upstream_changes.is_empty() {
        return Err(Error::Usage(format!(
            "--reuse {file}: the scenario differs from that run's upstream of the {} ({}); only {}[trees], [replanners] and [evaluation] may differ{}",
            if from_jtables { "J tables" } else { "trees" },
            upstream_changes.join("; "),
            if from_jtables { "[jtables], [policy_sets], " } else { "" },
            if scenario.jtables.refine.is_some() && !from_jtables {
                " (with jtables.refine, not [trees] or evaluation.start: the J tables are refined along the trees; add --from jtable)"
            } else {
                ""
            }
        )));
    }
    let names = Names::of(scenario);
    let policies = logged_policies(log, &names)?;
    let jtables = if from_jtables { BTreeMap::new() } else { logged_jtables(log, scenario, &names)? };
    let upstream_stages: &[Stage] =
        if from_jtables { &[Stage::Learn, Stage::Policy] } else { &[Stage::Learn, Stage::Policy, Stage::Jtable] };
    let records = log
        .sequence
        .iter()
        .filter(|m| upstream_stages.iter().any(|stage| written_by(m, *stage)))
        .map(|m| Message { topic: m.topic.clone(), json: serde_json::to_vec(&m.value).expect("JSON values serialise") })
        .collect();
    let digests =
        log.digests().into_iter().filter(|(stage, _)| Stage::of_digest(stage).is_some_and(|s| upstream_stages.contains(&s))).collect();
    Ok(Upstream { policies, jtables, digests, records, first })
}
