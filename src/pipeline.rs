//! The stages in data-flow order — learn, policies, J tables, trees, evaluation — each a pure
//! function of the scenario and the streams it derives, each digested as it finishes. Parallel
//! work (learners, J-table cells, trees, evaluation episodes) is split by index and merged in
//! index order, so the result is the same for any thread count. Records stream to the recorder
//! while a stage runs, through [`Ordered`] lanes that keep index order; each stage's digest is
//! logged as soon as it is known. The recorder never feeds back.

use crate::codec;
use crate::eval::{EvalJob, EvalOutput, evaluate};
use crate::grid::ThetaGrid;
use crate::learn::{Controller, JTable, JTableInput, LearnOutput, Policy, QFallback, estimate_jtable, fixed_policy, learn, mirror_policy};
use crate::model::{Model, WithModel};
use crate::plan::{Deployed, Replanner, SearchInput, Tree, search};
use crate::record::{Ordered, Record, Recorder};
use crate::scenario::{Fallback, LeafSpec, Prior, Scenario};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::time::Instant;

/// Wall and CPU time of one stage, and the transitions it simulated. Timing observes only.
#[derive(Clone, Debug, Serialize)]
pub struct StageTiming {
    pub stage: String,
    pub wall_s: f64,
    pub transitions: u64,
    /// Physics steps the model simulated in the stage (0 for models without physics).
    pub physics_steps: u64,
    /// Transitions of the stage that hit the model's hold cap.
    pub hold_caps: u64,
    /// CPU time of the whole process during the stage (all threads).
    pub cpu_s: f64,
}

/// Everything a run produced.
#[derive(Debug)]
pub struct RunOutput {
    pub scenario_digest: String,
    pub learned: BTreeMap<String, LearnOutput>,
    pub policies: BTreeMap<String, Policy>,
    pub jtables: BTreeMap<String, JTable>,
    pub trees: BTreeMap<String, Tree>,
    pub evals: Vec<EvalOutput>,
    /// Stage name → blake3 of its canonical output; `run` digests all of them.
    pub digests: BTreeMap<String, String>,
    pub timings: Vec<StageTiming>,
}

/// Progress reports for long stages (the CLI shows bars; tests pass a no-op).
pub trait Progress: Sync {
    fn stage(&self, _name: &str, _total: u64) {}
    fn advance(&self, _n: u64) {}
    fn finish_stage(&self) {}
}

/// A progress sink that shows nothing.
pub struct Quiet;
impl Progress for Quiet {}

/// A stage of the pipeline, in data-flow order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    Learn,
    Policies,
    Jtables,
    Plan,
    Eval,
}

impl Stage {
    pub const ALL: [Stage; 5] = [Stage::Learn, Stage::Policies, Stage::Jtables, Stage::Plan, Stage::Eval];

    /// The name used for log topics' stage (`audit::stage_of`) and in messages.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Learn => "learn",
            Stage::Policies => "policies",
            Stage::Jtables => "jtables",
            Stage::Plan => "plan",
            Stage::Eval => "eval",
        }
    }
}

impl RunOutput {
    /// An output holding nothing yet but the scenario's digest.
    pub fn empty(scenario: &Scenario) -> RunOutput {
        RunOutput {
            scenario_digest: scenario.digest(),
            learned: BTreeMap::new(),
            policies: BTreeMap::new(),
            jtables: BTreeMap::new(),
            trees: BTreeMap::new(),
            evals: Vec::new(),
            digests: BTreeMap::new(),
            timings: Vec::new(),
        }
    }
}

/// Runs every stage of `scenario` on `model`, logging to `rec` (a `NullRecorder` keeps nothing).
pub fn run<M: Model>(model: &M, scenario: &Scenario, rec: &mut (dyn Recorder + Send), progress: &dyn Progress) -> RunOutput {
    run_with(model, scenario, None, rec, progress)
}

/// The outputs of the stages before the trees, taken from an earlier run of the same upstream
/// scenario (`tenon run --reuse`): its policies and J tables, and the records those stages
/// logged (learning records, policies, J-table rows, their digests) with the level each was
/// logged at, in the order they were logged.
pub struct Upstream {
    pub policies: BTreeMap<String, Policy>,
    pub jtables: BTreeMap<String, JTable>,
    /// The upstream stages' digests (also among `records`, on `/digest`).
    pub digests: BTreeMap<String, String>,
    pub records: Vec<(String, crate::record::Level, serde_json::Value)>,
}

/// Runs `scenario`: every stage, or — on top of `upstream` — only the trees and the evaluation.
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
    let mut out = RunOutput::empty(scenario);
    let digest = out.scenario_digest.clone();
    note_digest(rec, &mut out, "scenario", digest);
    let stages: &[Stage] = match upstream {
        None => &Stage::ALL,
        Some(upstream) => {
            for (topic, level, value) in upstream.records {
                if rec.wants(level) {
                    rec.push(&topic, Record::Json(value));
                }
            }
            rec.boundary();
            out.digests.extend(upstream.digests);
            out.policies = upstream.policies;
            out.jtables = upstream.jtables;
            &[Stage::Plan, Stage::Eval]
        }
    };
    for stage in stages {
        run_stage(model, scenario, *stage, &mut out, rec, progress);
    }
    let run_digest = codec::digest(&out.digests);
    note_digest(rec, &mut out, "run", run_digest);
    rec.boundary();
    out
}

/// Runs one stage, reading what earlier stages left in `out` and adding its own results.
pub fn run_stage<M: Model>(
    model: &M,
    scenario: &Scenario,
    stage: Stage,
    out: &mut RunOutput,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) {
    let clock = Clock::start(model);
    let transitions = match stage {
        Stage::Learn => learn_stage(model, scenario, out, rec, progress),
        Stage::Policies => {
            policies_stage(model, scenario, out, rec);
            return;
        }
        Stage::Jtables => jtables_stage(model, scenario, out, rec, progress),
        Stage::Plan => plan_stage(model, scenario, out, rec, progress),
        Stage::Eval => eval_stage(model, scenario, out, rec, progress),
    };
    timing(out, model, stage.name(), clock, transitions);
}

/// Learners in parallel, each sequential in its episodes. Returns the transitions simulated.
fn learn_stage<M: Model>(
    model: &M,
    scenario: &Scenario,
    out: &mut RunOutput,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) -> u64 {
    let tick = |n: u64| progress.advance(n);
    progress.stage("learn", scenario.learners.values().map(|l| u64::from(l.episodes)).sum());
    let learners: Vec<_> = scenario.learners.iter().collect();
    let learned: Vec<(String, LearnOutput)> = {
        let ordered = Ordered::new(rec, learners.len());
        learners
            .par_iter()
            .enumerate()
            .map(|(i, (name, spec))| {
                let output = learn(model, name, spec, scenario.seed, &mut ordered.lane(i), &tick);
                ((*name).clone(), output)
            })
            .collect()
    };
    progress.finish_stage();
    let mut transitions = 0;
    for (name, output) in learned {
        transitions += output.transitions;
        note_digest(rec, out, &format!("learn/{name}"), codec::digest(&(&output.q, &output.policy)));
        out.policies.insert(name.clone(), output.policy.clone());
        out.learned.insert(name, output);
    }
    transitions
}

/// Fixed policies, then mirrors (of learned or fixed policies); every policy logged.
fn policies_stage<M: Model>(model: &M, scenario: &Scenario, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) {
    for (name, spec) in &scenario.fixed_policies {
        out.policies.insert(name.clone(), fixed_policy(model, name, spec));
    }
    for (name, spec) in &scenario.mirrors {
        let mirrored = mirror_policy(model, name, &out.policies[&spec.of]);
        out.policies.insert(name.clone(), mirrored);
    }
    for (name, policy) in &out.policies {
        rec.push(&format!("/policy/{name}"), Record::Json(json!({ "name": name, "source": policy.source, "actions": policy.actions })));
    }
    let policy_digests: Vec<(String, String)> = out.policies.iter().map(|(n, p)| (format!("policy/{n}"), codec::digest(p))).collect();
    for (stage, digest) in policy_digests {
        note_digest(rec, out, &stage, digest);
    }
    rec.boundary();
}

/// J tables for every policy in a policy set, cells in parallel.
fn jtables_stage<M: Model>(
    model: &M,
    scenario: &Scenario,
    out: &mut RunOutput,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) -> u64 {
    let tick = |n: u64| progress.advance(n);
    let theta_grid = ThetaGrid::new(&scenario.theta.grid.edges, &scenario.theta.prior);
    let needed: Vec<&String> = {
        let mut names: Vec<&String> = scenario.policy_sets.values().flatten().collect();
        names.sort();
        names.dedup();
        names
    };
    progress.stage("jtables", (needed.len() * theta_grid.cells()) as u64);
    let mut transitions = 0;
    for name in needed {
        let q_fallback = match scenario.jtables.fallback {
            Fallback::Cap => None,
            Fallback::Q => fallback_from_q(model, scenario, &out.learned, name),
        };
        let table = estimate_jtable(&JTableInput {
            model,
            q_fallback: q_fallback.as_ref().map(|(values, covers)| QFallback { values, covers }),
            tick: &tick,
            policy: &out.policies[name],
            prior: &scenario.theta.prior,
            theta_grid: &theta_grid,
            spec: &scenario.jtables,
            step_cost: scenario.costs.step,
            seed: scenario.seed,
        });
        transitions += table.transitions;
        for cell in 0..table.cells as usize {
            let row = cell * table.states as usize..(cell + 1) * table.states as usize;
            rec.push(
                &format!("/jtable/{name}"),
                Record::Json(json!({ "cell": cell, "low": theta_grid.edges[cell], "high": theta_grid.edges[cell + 1], "value": &table.value[row.clone()], "visits": &table.visits[row] })),
            );
        }
        note_digest(rec, out, &format!("jtable/{name}"), codec::digest(&table));
        rec.boundary();
        out.jtables.insert(name.clone(), table);
    }
    progress.finish_stage();
    rec.boundary();
    transitions
}

/// Trees in parallel, each sequential in its simulations.
fn plan_stage<M: Model>(
    model: &M,
    scenario: &Scenario,
    out: &mut RunOutput,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) -> u64 {
    let tick = |n: u64| progress.advance(n);
    let theta_grid = ThetaGrid::new(&scenario.theta.grid.edges, &scenario.theta.prior);
    progress.stage("plan", scenario.trees.values().map(|t| u64::from(t.simulations)).sum());
    let trees: Vec<_> = scenario.trees.iter().collect();
    let ordered = Ordered::new(rec, trees.len());
    let grown: Vec<(String, Tree, u64)> = trees
        .par_iter()
        .enumerate()
        .map(|(i, (name, spec))| {
            let mut lane = ordered.lane(i);
            let set = &scenario.policy_sets[&spec.policy_set];
            let mut rng = crate::rng::Stream::derive(scenario.seed, "plan", &format!("{name}/root"), 0);
            let input = SearchInput {
                model,
                name,
                spec,
                prior: &scenario.theta.prior,
                theta_grid: &theta_grid,
                jtables: set.iter().map(|p| &out.jtables[p]).collect(),
                rollout: match &spec.leaf {
                    LeafSpec::Bayes => None,
                    LeafSpec::Rollout { policy, step_cap } => Some((&out.policies[policy], *step_cap)),
                },
                root: model.initial(scenario.evaluation.start, 0.0, &mut rng),
                seed: scenario.seed,
                tick: &tick,
            };
            let (tree, n) = search(&input, &mut lane);
            log_nodes(&mut lane, name, &tree);
            lane.boundary();
            ((*name).clone(), tree, n)
        })
        .collect();
    drop(ordered);
    progress.finish_stage();
    let mut transitions = 0;
    for (name, tree, n) in grown {
        transitions += n;
        note_digest(rec, out, &format!("tree/{name}"), codec::digest(&tree));
        out.trees.insert(name, tree);
    }
    rec.boundary();
    transitions
}

/// Evaluation rows in order, episodes in parallel.
fn eval_stage<M: Model>(
    model: &M,
    scenario: &Scenario,
    out: &mut RunOutput,
    rec: &mut (dyn Recorder + Send),
    progress: &dyn Progress,
) -> u64 {
    let tick = |n: u64| progress.advance(n);
    let theta_grid = ThetaGrid::new(&scenario.theta.grid.edges, &scenario.theta.prior);
    let bins = scenario.evaluation.bins.clone().unwrap_or_else(|| theta_grid.edges.clone());
    let spec = &scenario.evaluation;
    let mut transitions = 0;
    for row in &spec.policies {
        progress.stage(&format!("eval {row}"), u64::from(spec.episodes));
        let job = EvalJob { spec, bins: &bins, seed: scenario.seed, tick: &tick };
        let output = evaluate(model, row, || controller_for(scenario, out, &theta_grid, row), &job, rec);
        progress.finish_stage();
        transitions += output.transitions;
        rec.push(&format!("/eval/{row}/summary"), Record::Json(serde_json::to_value(&output.tally).expect("tally serialises")));
        note_digest(rec, out, &format!("eval/{row}"), codec::digest(&(&output.episodes, &output.tally)));
        rec.boundary();
        out.evals.push(output);
    }
    transitions
}

/// Records a stage's digest in the output and on `/digest`, the moment it is known, so a
/// partial log carries the digests of every stage it finished.
fn note_digest(rec: &mut (dyn Recorder + Send), out: &mut RunOutput, stage: &str, digest: String) {
    rec.push("/digest", Record::Json(json!({ "stage": stage, "blake3": digest })));
    out.digests.insert(stage.to_string(), digest);
}

/// The controller that plays row `row` of Table 1: a stationary policy, a deployed tree
/// (π^p_D, or the BAMCP deployment for a rollout leaf), or a robust replanner.
pub fn controller_for<'a>(scenario: &'a Scenario, out: &'a RunOutput, theta_grid: &'a ThetaGrid, row: &str) -> Box<dyn Controller + 'a> {
    if let Some(policy) = out.policies.get(row) {
        return Box::new(policy);
    }
    let (tree_name, replan) = match scenario.replanners.get(row) {
        Some(r) => (r.tree.as_str(), true),
        None => (row, false),
    };
    let tree = &out.trees[tree_name];
    let tree_spec = &scenario.trees[tree_name];
    let set = &scenario.policy_sets[&tree_spec.policy_set];
    let jtables = set.iter().map(|p| &out.jtables[p]).collect();
    let policies = set.iter().map(|p| &out.policies[p]).collect();
    if replan {
        return Box::new(Replanner::new(tree, &theta_grid.mass, jtables, policies));
    }
    let fallback = match &tree_spec.leaf {
        LeafSpec::Bayes => None,
        LeafSpec::Rollout { policy, .. } => Some(&out.policies[policy]),
    };
    Box::new(Deployed::new(tree, &theta_grid.mass, jtables, policies, fallback))
}

/// min_u Q(s, u) per state for a learned policy, or for a mirror from its original's table read
/// through the mirror map, with the θ cells its learner's belief covers (mirrored for a mirror);
/// `None` for fixed policies.
fn fallback_from_q<M: Model>(
    model: &M,
    scenario: &Scenario,
    learned: &BTreeMap<String, LearnOutput>,
    name: &str,
) -> Option<(Vec<f64>, Vec<bool>)> {
    let states = model.num_states();
    let covers = |belief: &Prior| ThetaGrid::new(&scenario.theta.grid.edges, belief).mass.iter().map(|m| *m > 0.0).collect();
    if let Some(own) = learned.get(name) {
        let belief = &scenario.learners[name].belief;
        return Some(((0..states).map(|s| own.q.min_value(s)).collect(), covers(belief)));
    }
    let of = &scenario.mirrors.get(name)?.of;
    let original = learned.get(of)?;
    let values = (0..states).map(|s| original.q.min_value(model.mirror_state(s).expect("mirrors need a mirror map"))).collect();
    Some((values, covers(&mirrored(&scenario.learners[of].belief))))
}

/// The belief over −θ: the mirror image of a policy sees the hole on the other side.
fn mirrored(belief: &Prior) -> Prior {
    match belief {
        Prior::Uniform { low, high } => Prior::Uniform { low: -high, high: -low },
        Prior::Points { points, weights } => Prior::Points { points: points.iter().map(|p| -p).collect(), weights: weights.clone() },
    }
}

/// CPU seconds this process has used so far (all threads), from /proc; 0 where unavailable.
pub fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    // Fields after the command name (which may contain spaces): utime and stime are 14 and 15.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else { return 0.0 };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(0.0);
    // fields[0] is field 3 (state); utime is field 14 → index 11, stime 15 → 12. 100 ticks/s on Linux.
    (ticks(11) + ticks(12)) / 100.0
}

/// A stage's stopwatch: wall time and the model's physics-step counter at its start.
struct Clock {
    start: Instant,
    cpu_s: f64,
    work: crate::model::Work,
}

impl Clock {
    fn start<M: Model>(model: &M) -> Clock {
        Clock { start: Instant::now(), cpu_s: process_cpu_seconds(), work: model.work() }
    }
}

fn timing<M: Model>(out: &mut RunOutput, model: &M, stage: &str, clock: Clock, transitions: u64) {
    out.timings.push(StageTiming {
        stage: stage.into(),
        wall_s: clock.start.elapsed().as_secs_f64(),
        transitions,
        physics_steps: model.work().physics_steps - clock.work.physics_steps,
        hold_caps: model.work().hold_caps - clock.work.hold_caps,
        cpu_s: process_cpu_seconds() - clock.cpu_s,
    });
}

/// One record per node with its final statistics: enough to rebuild the tree offline.
fn log_nodes(rec: &mut impl Recorder, name: &str, tree: &Tree) {
    let topic = format!("/plan/{name}/node");
    let cells = tree.cells as usize;
    for node in 0..tree.len() {
        let n = node as usize;
        let edges: Vec<_> = (0..tree.actions)
            .map(|u| {
                let e = tree.edge(node, u);
                json!({ "action": u, "n": tree.edge_n[e], "q": tree.edge_q[e], "theta_total": &tree.edge_total[e * cells..(e + 1) * cells] })
            })
            .collect();
        rec.push(
            &topic,
            Record::Json(json!({
                "id": node, "parent": tree.parent[n], "action": tree.action[n], "outcome": tree.outcome[n], "depth": tree.depth[n],
                "arrivals": &tree.arrivals[n * cells..(n + 1) * cells], "edges": edges,
            })),
        );
    }
}

/// Runs a whole scenario with whichever model it names, or only its trees and evaluation on top
/// of an earlier run's upstream.
pub struct RunJob<'a> {
    pub scenario: &'a Scenario,
    pub upstream: Option<Upstream>,
    pub rec: &'a mut (dyn Recorder + Send),
    pub progress: &'a dyn Progress,
}

impl WithModel for RunJob<'_> {
    type Output = RunOutput;
    fn call<M: Model>(self, model: &M) -> RunOutput {
        run_with(model, self.scenario, self.upstream, self.rec, self.progress)
    }
}
