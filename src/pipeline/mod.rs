//! The stages in data-flow order — learn, policies, J tables, trees, evaluation — each a pure
//! function of the scenario and the streams it derives, each digested as it finishes. Parallel
//! work (learners, J-table cells, trees, evaluation episodes) is split by index and merged in
//! index order, so the result is the same for any thread count. Records stream to the recorder
//! while a stage runs, through `Ordered` lanes that keep index order; each stage's digest is
//! logged as soon as it is known. The recorder never feeds back.

mod refine;
mod stages;
mod timing;
pub mod units;

pub use timing::{StageTiming, TOTAL_ROW, peak_memory_bytes, process_cpu_seconds};

use crate::codec;
use crate::error::Result;
use crate::eval::EvalOutput;
use crate::grid::ThetaGrid;
use crate::learn::{Controller, JTable, LearnOutput, Policy};
use crate::model::{Model, WithModel};
use crate::plan::{Deployed, Handoff, Replanner, Tree};
use crate::record::{DigestRecord, Message, NullRecorder, RecordExt, Recorder, Stage, Topic};
use crate::scenario::{Leaf, Names, PolicyId, ResolvedTree, Row, Scenario, TreeId};
pub use stages::{EVAL_UNIT_EPISODES, StageContext};
use std::collections::BTreeMap;
pub use units::{Discard, Shard, UnitPlan, UnitTimes, UnitsOf};

/// Everything a run produced, keyed by the scenario's resolved ids.
#[derive(Debug)]
pub struct RunOutput {
    pub scenario_digest: String,
    /// The scenario's names, resolved once: what the ids below stand for.
    pub names: Names,
    pub learned: BTreeMap<PolicyId, LearnOutput>,
    pub policies: BTreeMap<PolicyId, Policy>,
    pub jtables: BTreeMap<PolicyId, JTable>,
    pub trees: BTreeMap<TreeId, Tree>,
    pub evals: Vec<EvalOutput>,
    /// Stage name → blake3 of its canonical output; `run` digests all of them.
    pub digests: BTreeMap<String, String>,
    pub timings: Vec<StageTiming>,
    /// Wall seconds of every work unit, by stage, in index order (computed by this process or
    /// read from the unit's file): what the critical path on many machines is estimated from.
    pub unit_times: BTreeMap<Stage, UnitTimes>,
}

/// Progress reports for long stages (the CLI shows bars; tests pass a no-op).
pub trait Progress: Sync {
    fn stage(&self, _name: &str, _total: u64) {}
    fn advance(&self, _n: u64) {}
    fn finish_stage(&self) {}
    /// A stage digest, the moment the run knows it. An observer, like the rest of the trait:
    /// nothing it does reaches a result.
    fn digest(&self, _stage: &str, _digest: &str) {}
}

/// A progress sink that shows nothing.
pub struct Quiet;
impl Progress for Quiet {}

impl RunOutput {
    /// An output holding nothing yet but the scenario's digest.
    pub fn empty(scenario: &Scenario) -> RunOutput {
        RunOutput {
            scenario_digest: scenario.digest(),
            names: Names::of(scenario),
            learned: BTreeMap::new(),
            policies: BTreeMap::new(),
            jtables: BTreeMap::new(),
            trees: BTreeMap::new(),
            evals: Vec::new(),
            digests: BTreeMap::new(),
            timings: Vec::new(),
            unit_times: BTreeMap::new(),
        }
    }

    /// Policy `name` (learned, fixed or mirrored).
    pub fn policy(&self, name: &str) -> &Policy {
        &self.policies[&self.names.policy(name)]
    }

    /// The J table of policy `name`.
    pub fn jtable(&self, name: &str) -> &JTable {
        &self.jtables[&self.names.policy(name)]
    }

    /// Tree `name`.
    pub fn tree(&self, name: &str) -> &Tree {
        &self.trees[&self.names.tree(name)]
    }

    /// What learner `name` produced.
    pub fn learned_by(&self, name: &str) -> &LearnOutput {
        &self.learned[&self.names.policy(name)]
    }
}

/// Runs every stage of `scenario` on `model`, logging to `rec` (a `NullRecorder` keeps nothing).
pub fn run<M: Model>(model: &M, scenario: &Scenario, rec: &mut (dyn Recorder + Send), progress: &dyn Progress) -> RunOutput {
    run_with(model, scenario, None, rec, progress)
}

/// The outputs of the stages before the trees, taken from an earlier run of the same upstream
/// scenario (`tenon run --reuse`): its policies and J tables, and the records those stages
/// logged (learning records, policies, J-table rows, their digests), in the order they were
/// logged.
pub struct Upstream {
    pub policies: BTreeMap<PolicyId, Policy>,
    pub jtables: BTreeMap<PolicyId, JTable>,
    /// The upstream stages' digests (also among `records`, on `/digest`).
    pub digests: BTreeMap<String, String>,
    pub records: Vec<Message>,
    /// The first stage the run runs: `Tree` (policies and J tables given) or `Jtable` (policies
    /// only; `jtables` is empty).
    pub first: Stage,
}

/// Runs `scenario`: every stage, or — on top of `upstream` — only the stages from its `first`.
/// The upstream records are logged again as they were, so the file reads like a run that learned
/// them itself, and because every stage is a pure function of its inputs the digests equal those
/// of a full run.
pub fn run_with<M: Model>(
    model: &M,
    scenario: &Scenario,
    upstream: Option<Upstream>,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) -> RunOutput {
    run_units(model, scenario, upstream, &UnitPlan::none(), rec, progress).expect("without unit files no stage can fail")
}

/// As [`run_with`], each stage's work units run or read back as `units` says: kept in unit files
/// (a run that can be resumed), taken from them (a resumed run, a merge), or only one shard's
/// (the output then holds the stages before the shard's). Fails only on unit files.
pub fn run_units<M: Model>(
    model: &M,
    scenario: &Scenario,
    upstream: Option<Upstream>,
    units: &UnitPlan,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) -> Result<RunOutput> {
    let mut out = RunOutput::empty(scenario);
    let digest = out.scenario_digest.clone();
    note_digest(progress, rec, &mut out, "scenario", digest);
    let stages: &[Stage] = match upstream {
        None => &Stage::ALL,
        Some(upstream) => {
            for message in upstream.records {
                if rec.wants(message.topic.level()) {
                    rec.push(message);
                }
            }
            rec.boundary();
            for (stage, digest) in &upstream.digests {
                progress.digest(stage, digest);
            }
            out.digests.extend(upstream.digests);
            out.policies = upstream.policies;
            out.jtables = upstream.jtables;
            match upstream.first {
                Stage::Jtable => &[Stage::Jtable, Stage::Tree, Stage::Eval],
                _ => &[Stage::Tree, Stage::Eval],
            }
        }
    };
    let theta_grid = ThetaGrid::of(&scenario.theta);
    let cx = StageContext { model, scenario, theta_grid: &theta_grid, progress, units };
    for stage in stages {
        // A shard reads the stages before its own back from their units; their records are
        // written by the merge, not here.
        let before_shard = units.shard_stage().is_some_and(|s| *stage < s);
        let stage_rec: &mut (dyn Recorder + Send) = if before_shard { &mut NullRecorder } else { &mut *rec };
        let finished = run_stage(&cx, *stage, &mut out, stage_rec)?;
        out.unit_times = units.times();
        if !finished || units.ends_with(*stage) {
            return Ok(out);
        }
    }
    let run_digest = codec::digest(&out.digests);
    note_digest(progress, rec, &mut out, "run", run_digest);
    rec.boundary();
    Ok(out)
}

/// Runs one stage, reading what earlier stages left in `out` and adding its own results and
/// its timing; false when this process is a shard of the stage and so stops after it.
pub fn run_stage<M: Model>(cx: &StageContext<'_, M>, stage: Stage, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> Result<bool> {
    let body = match stage {
        Stage::Learn => stages::learn_stage,
        Stage::Policy => stages::policy_stage,
        Stage::Jtable => stages::jtable_stage,
        Stage::Tree => stages::tree_stage,
        Stage::Eval => stages::eval_stage,
    };
    let clock = timing::Clock::start(cx.model);
    let Some(transitions) = body(cx, out, rec)? else { return Ok(false) };
    out.timings.push(clock.stop(cx.model, stage.name(), transitions));
    Ok(true)
}

/// Records a stage's digest in the output and on `/digest`, the moment it is known, so a
/// partial log carries the digests of every stage it finished, and tells `progress` (which can
/// then say at once that a run will not match a published one).
fn note_digest(progress: &dyn Progress, rec: &mut (dyn Recorder + Send), out: &mut RunOutput, stage: &str, digest: String) {
    progress.digest(stage, &digest);
    rec.record(&Topic::digest(), &DigestRecord { stage: stage.to_string(), blake3: digest.clone() });
    out.digests.insert(stage.to_string(), digest);
}

/// The controller that plays row `row` of Table 1: a stationary policy, a deployed tree
/// (π^p_D, or the BAMCP deployment for a rollout leaf), or a robust replanner.
pub fn controller_for<'a>(out: &'a RunOutput, theta_grid: &'a ThetaGrid, row: &str) -> Box<dyn Controller + 'a> {
    let set_of =
        |tree: &ResolvedTree| (tree.set.iter().map(|p| &out.jtables[p]).collect(), tree.set.iter().map(|p| &out.policies[p]).collect());
    match out.names.row(row).expect("the scenario check made every row a policy, tree or replanner") {
        Row::Policy(id) => Box::new(&out.policies[&id]),
        Row::Replanner(id) => {
            let (jtables, policies) = set_of(out.names.tree_of(id));
            Box::new(Replanner::new(&out.trees[&id], &theta_grid.mass, jtables, policies))
        }
        Row::Tree(id) => {
            let tree = out.names.tree_of(id);
            let handoff = match tree.leaf {
                Leaf::Rollout { policy, .. } => Handoff::Rollout(&out.policies[&policy]),
                Leaf::Bayes => {
                    let (jtables, policies) = set_of(tree);
                    Handoff::BestOf { jtables, policies }
                }
            };
            Box::new(Deployed::new(&out.trees[&id], &theta_grid.mass, handoff))
        }
    }
}

/// Runs a whole scenario with whichever model it names, or only its trees and evaluation on top
/// of an earlier run's upstream, its work units as `units` says.
pub struct RunJob<'a> {
    pub scenario: &'a Scenario,
    pub upstream: Option<Upstream>,
    pub units: &'a UnitPlan,
    pub rec: &'a mut (dyn Recorder + Send),
    pub progress: &'a dyn Progress,
}

impl WithModel for RunJob<'_> {
    type Output = Result<RunOutput>;
    fn call<M: Model>(self, model: &M) -> Result<RunOutput> {
        run_units(model, self.scenario, self.upstream, self.units, self.rec, self.progress)
    }
}
