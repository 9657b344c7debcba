//! The five stages, each with one signature: read what earlier stages left in [`RunOutput`], add
//! its own results and digests, log its records, and return the transitions it simulated.
//! Parallel work is split by index and its records merged in index order ([`Ordered`]).

use super::{Progress, RunOutput, controller_for, note_digest};
use crate::codec;
use crate::eval::{EvalJob, evaluate};
use crate::grid::ThetaGrid;
use crate::lanes::Ordered;
use crate::learn::{JTableInput, LearnOutput, QFallback, estimate_jtable, fixed_policy, learn, mirror_policy};
use crate::model::Model;
use crate::plan::{SearchInput, Tree, search};
use crate::record::{RecordExt, Recorder, Topic};
use crate::scenario::{Fallback, Leaf, Prior, Scenario, TreeId};
use rayon::prelude::*;

/// What every stage is handed.
pub struct StageContext<'a, M: Model> {
    pub model: &'a M,
    pub scenario: &'a Scenario,
    /// The scenario's θ grid with b0's mass.
    pub theta_grid: &'a ThetaGrid,
    pub progress: &'a dyn Progress,
}

/// Learners in parallel, each sequential in its episodes.
pub fn learn_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> u64 {
    let StageContext { model, scenario, progress, .. } = *cx;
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
        let id = out.names.policy(&name);
        out.policies.insert(id, output.policy.clone());
        out.learned.insert(id, output);
    }
    transitions
}

/// Fixed policies, then mirrors (of learned or fixed policies); every policy logged.
pub fn policy_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> u64 {
    let StageContext { model, scenario, .. } = *cx;
    for (name, spec) in &scenario.fixed_policies {
        out.policies.insert(out.names.policy(name), fixed_policy(model, name, spec, scenario.state_grid.as_ref()));
    }
    for (name, spec) in &scenario.mirrors {
        let mirrored = mirror_policy(model, name, &out.policies[&out.names.policy(&spec.of)]);
        out.policies.insert(out.names.policy(name), mirrored);
    }
    for (id, policy) in &out.policies {
        rec.record(&Topic::policy(out.names.policy_name(*id)), policy);
    }
    let policy_digests: Vec<(String, String)> =
        out.policies.iter().map(|(id, p)| (format!("policy/{}", out.names.policy_name(*id)), codec::digest(p))).collect();
    for (stage, digest) in policy_digests {
        note_digest(rec, out, &stage, digest);
    }
    rec.boundary();
    0
}

/// J tables for every policy in a policy set, cells in parallel.
pub fn jtable_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> u64 {
    let StageContext { model, scenario, theta_grid, progress } = *cx;
    let tick = |n: u64| progress.advance(n);
    let needed = out.names.in_policy_sets();
    progress.stage("jtable", (needed.len() * theta_grid.cells()) as u64);
    let mut transitions = 0;
    for id in needed {
        let name = out.names.policy_name(id).to_string();
        let q_fallback = match scenario.jtables.fallback {
            Fallback::Cap | Fallback::Improper => None,
            Fallback::Q => fallback_from_q(model, scenario, out, &name),
        };
        let table = estimate_jtable(&JTableInput {
            model,
            q_fallback: q_fallback.as_ref().map(|(values, covers)| QFallback { values, covers }),
            tick: &tick,
            policy: &out.policies[&id],
            prior: &scenario.theta.prior,
            theta_grid,
            spec: &scenario.jtables,
            step_cost: scenario.costs.step,
            seed: scenario.seed,
        });
        transitions += table.transitions;
        let topic = Topic::jtable(&name);
        for row in table.rows(&theta_grid.edges) {
            rec.record(&topic, &row);
        }
        note_digest(rec, out, &format!("jtable/{name}"), codec::digest(&table));
        rec.boundary();
        out.jtables.insert(id, table);
    }
    progress.finish_stage();
    rec.boundary();
    transitions
}

/// Trees in parallel, each sequential in its simulations.
pub fn tree_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> u64 {
    let StageContext { model, scenario, theta_grid, progress } = *cx;
    let tick = |n: u64| progress.advance(n);
    progress.stage("tree", scenario.trees.values().map(|t| u64::from(t.simulations)).sum());
    let trees: Vec<_> = out.names.trees().collect();
    let ordered = Ordered::new(rec, trees.len());
    let grown: Vec<(TreeId, Tree, u64)> = trees
        .par_iter()
        .enumerate()
        .map(|(i, (id, tree))| {
            let mut lane = ordered.lane(i);
            let name = &tree.name;
            let mut rng = crate::rng::Stream::derive(scenario.seed, "plan", &format!("{name}/root"), 0);
            let input = SearchInput {
                model,
                name,
                spec: &tree.spec,
                prior: &scenario.theta.prior,
                theta_grid,
                jtables: tree.set.iter().map(|p| &out.jtables[p]).collect(),
                rollout: match tree.leaf {
                    Leaf::Bayes => None,
                    Leaf::Rollout { policy, step_cap } => Some((&out.policies[&policy], step_cap)),
                },
                root: model.initial(scenario.evaluation.start, 0.0, &mut rng),
                seed: scenario.seed,
                tick: &tick,
            };
            let (grown, n) = search(&input, &mut lane);
            let topic = Topic::node(name);
            for node in grown.nodes() {
                lane.record_with(&topic, || grown.node_record(node));
            }
            lane.boundary();
            (*id, grown, n)
        })
        .collect();
    drop(ordered);
    progress.finish_stage();
    let mut transitions = 0;
    for (id, tree, n) in grown {
        transitions += n;
        let stage = format!("tree/{}", out.names.tree_of(id).name);
        note_digest(rec, out, &stage, codec::digest(&tree));
        out.trees.insert(id, tree);
    }
    rec.boundary();
    transitions
}

/// Evaluation rows in order, episodes in parallel.
pub fn eval_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> u64 {
    let StageContext { model, scenario, theta_grid, progress } = *cx;
    let tick = |n: u64| progress.advance(n);
    let bins = scenario.evaluation.bins.clone().unwrap_or_else(|| theta_grid.edges.clone());
    let spec = &scenario.evaluation;
    let mut transitions = 0;
    for row in &spec.policies {
        progress.stage(&format!("eval {row}"), u64::from(spec.episodes));
        let job = EvalJob { spec, bins: &bins, seed: scenario.seed, tick: &tick };
        let output = evaluate(model, row, || controller_for(out, theta_grid, row), &job, rec);
        progress.finish_stage();
        transitions += output.transitions;
        rec.record(&Topic::tally(row), &output.tally);
        note_digest(rec, out, &format!("eval/{row}"), codec::digest(&(&output.episodes, &output.tally)));
        rec.boundary();
        out.evals.push(output);
    }
    transitions
}

/// min_u Q(s, u) per state for a learned policy, or for a mirror from its original's table read
/// through the mirror map, with the θ cells its learner's belief covers (mirrored for a mirror);
/// `None` for fixed policies.
fn fallback_from_q<M: Model>(model: &M, scenario: &Scenario, out: &RunOutput, name: &str) -> Option<(Vec<f64>, Vec<bool>)> {
    let learned = |name: &str| out.learned.get(&out.names.policy(name));
    let states = model.num_states();
    let covers = |belief: &Prior| ThetaGrid::new(&scenario.theta.grid.edges, belief).mass.iter().map(|m| *m > 0.0).collect();
    if let Some(own) = learned(name) {
        let belief = &scenario.learners[name].belief;
        return Some(((0..states).map(|s| own.q.min_value(s)).collect(), covers(belief)));
    }
    let of = &scenario.mirrors.get(name)?.of;
    let original = learned(of)?;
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
