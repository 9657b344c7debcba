//! The five stages, each with one signature: read what earlier stages left in [`RunOutput`], add
//! its own results and digests, log its records, and return the transitions it simulated (`None`
//! when this process is a shard of the stage). Parallel work is split into work units by index,
//! run or read back by the [`UnitPlan`], and its records merged in index order.

use super::refine::{refine_tables, refine_units};
use super::units::{UnitPlan, dearest_first};
use super::{Progress, RunOutput, controller_for, note_digest};
use crate::codec;
use crate::error::Result;
use crate::eval::{EpisodeResult, EvalJob, EvalOutput, Switch, evaluate_rows};
use crate::grid::ThetaGrid;
use crate::learn::{CellRow, JTable, JTableInput, Policy, QFallback, assemble_jtable, estimate_cell, fixed_policy, learn, mirror_policy};
use crate::model::Model;
use crate::plan::{SearchInput, Tree, search};
use crate::record::{RecordExt, Recorder, Stage, Topic};
use crate::scenario::{Fallback, Leaf, PolicyId, Prior, ResolvedTree, Scenario, TreeSpec};
use std::collections::BTreeMap;

/// What every stage is handed.
pub struct StageContext<'a, M: Model> {
    pub model: &'a M,
    pub scenario: &'a Scenario,
    /// The scenario's θ grid with b0's mass.
    pub theta_grid: &'a ThetaGrid,
    pub progress: &'a dyn Progress,
    /// Where the stages' work units come from and go.
    pub units: &'a UnitPlan,
}

/// Episode indices in one evaluation work unit, every row: 16 jobs of 64, so a `paper` run
/// of 50,000 episodes is 49 units and a shard has something to share while each unit still
/// keeps both cores busy.
pub const EVAL_UNIT_EPISODES: u32 = 16 * 64;

/// Learners in parallel (one work unit each), each sequential in its episodes.
pub fn learn_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> Result<Option<u64>> {
    let StageContext { model, scenario, progress, units, .. } = *cx;
    let tick = |n: u64| progress.advance(n);
    progress.stage("learn", scenario.learners.values().map(|l| u64::from(l.episodes)).sum());
    let learners: Vec<_> = scenario.learners.iter().collect();
    let learned = units.run(Stage::Learn, 0..learners.len(), learners.len(), rec, |i, lane| {
        let (name, spec) = learners[i];
        learn(model, name, spec, scenario.seed, lane, &tick)
    })?;
    progress.finish_stage();
    let Some(learned) = learned else { return Ok(None) };
    let mut transitions = 0;
    for ((name, _), output) in learners.iter().zip(learned) {
        transitions += output.transitions;
        note_digest(cx.progress, rec, out, &format!("learn/{name}"), codec::digest(&(&output.q, &output.policy)));
        let id = out.names.policy(name);
        out.policies.insert(id, output.policy.clone());
        out.learned.insert(id, output);
    }
    Ok(Some(transitions))
}

/// Fixed policies, then mirrors (of learned or fixed policies); every policy logged.
pub fn policy_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> Result<Option<u64>> {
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
        note_digest(cx.progress, rec, out, &stage, digest);
    }
    rec.boundary();
    Ok(Some(0))
}

/// J tables for every policy in a policy set: one work unit per (policy, θ cell), all in
/// parallel; each table's rows and digest logged in policy order.
pub fn jtable_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> Result<Option<u64>> {
    let StageContext { model, scenario, theta_grid, progress, units } = *cx;
    let tick = |n: u64| progress.advance(n);
    let needed = out.names.in_policy_sets();
    let cells = theta_grid.cells();
    let refine = scenario.jtables.refine.as_ref();
    progress.stage("jtable", (needed.len() * cells) as u64);
    let fallbacks: Vec<_> = needed
        .iter()
        .map(|id| match scenario.jtables.fallback {
            Fallback::Cap | Fallback::Improper => None,
            Fallback::Q => fallback_from_q(model, scenario, out, out.names.policy_name(*id)),
        })
        .collect();
    let inputs: Vec<JTableInput<'_, M>> = needed
        .iter()
        .zip(&fallbacks)
        .map(|(id, q_fallback)| JTableInput {
            model,
            q_fallback: q_fallback.as_ref().map(|(values, covers)| QFallback { values, covers }),
            tick: &tick,
            policy: &out.policies[id],
            prior: &scenario.theta.prior,
            theta_grid,
            spec: &scenario.jtables,
            step_cost: scenario.costs.step,
            seed: scenario.seed,
        })
        .collect();
    let estimates = needed.len() * cells;
    let total = estimates + refine_units(refine, &out.names, needed.len(), cells);
    let rows: Option<Vec<CellRow>> =
        units.run(Stage::Jtable, 0..estimates, total, rec, |i, _lane| estimate_cell(&inputs[i / cells], i % cells))?;
    progress.finish_stage();
    let Some(rows) = rows else { return Ok(None) };
    let mut tables: Vec<_> =
        inputs.iter().zip(rows.chunks(cells.max(1))).map(|(input, rows)| assemble_jtable(input, rows.to_vec())).collect();
    drop(inputs);
    let Some(mut transitions) = refine_tables(cx, out, &needed, &mut tables, (estimates, total), rec)? else {
        return Ok(None);
    };
    for (id, table) in needed.into_iter().zip(tables) {
        let name = out.names.policy_name(id).to_string();
        transitions += table.transitions;
        let topic = Topic::jtable(&name);
        for row in table.rows(&theta_grid.edges) {
            rec.record(&topic, &row);
        }
        note_digest(cx.progress, rec, out, &format!("jtable/{name}"), codec::digest(&table));
        rec.boundary();
        out.jtables.insert(id, table);
    }
    rec.boundary();
    Ok(Some(transitions))
}

/// Trees in parallel (one work unit each), each sequential in its simulations.
pub fn tree_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> Result<Option<u64>> {
    let StageContext { scenario, progress, units, .. } = *cx;
    let tick = |n: u64| progress.advance(n);
    progress.stage("tree", scenario.trees.values().map(|t| u64::from(t.simulations)).sum());
    let trees: Vec<_> = out.names.trees().collect();
    let order = dearest_first(0, &trees.iter().map(|(_, t)| search_cost(t, &t.spec)).collect::<Vec<_>>());
    let grown: Option<Vec<(Tree, u64)>> = units.run(Stage::Tree, order, trees.len(), rec, |i, lane| {
        let tree = trees[i].1;
        let name = &tree.name;
        let input = search_input(cx, tree, tree.set.iter().map(|p| &out.jtables[p]).collect(), &out.policies, &tick);
        let (grown, n) = search(&input, lane);
        let topic = Topic::node(name);
        for node in grown.nodes() {
            lane.record_with(&topic, || grown.node_record(node));
        }
        lane.boundary();
        (grown, n)
    })?;
    progress.finish_stage();
    let Some(grown) = grown else { return Ok(None) };
    let ids: Vec<_> = trees.iter().map(|(id, _)| *id).collect();
    let mut transitions = 0;
    for (id, (tree, n)) in ids.into_iter().zip(grown) {
        transitions += n;
        let tree = with_spec_weights(tree, &out.names.tree_of(id).spec);
        let stage = format!("tree/{}", out.names.tree_of(id).name);
        note_digest(cx.progress, rec, out, &stage, codec::digest(&tree));
        out.trees.insert(id, tree);
    }
    rec.boundary();
    Ok(Some(transitions))
}

/// A search's expected cost, so that the dearest starts first: its simulations × the steps each
/// simulates (depth, plus a rollout leaf's cap) × its set's size (at paper size p4-M2's search
/// takes twice p4-M1's, at the same depth and budget). Only an order: no result depends on it.
pub(super) fn search_cost(tree: &ResolvedTree, spec: &TreeSpec) -> f64 {
    let rollout = match tree.leaf {
        Leaf::Rollout { step_cap, .. } => step_cap,
        Leaf::Bayes => 0,
    };
    f64::from(spec.simulations) * f64::from(spec.depth + rollout) * tree.set.len() as f64
}

/// What a search of `tree` reads: the scenario's prior and θ grid, the given J tables of its set,
/// its rollout policy for a rollout leaf, and the root every tree of the run starts from (the
/// evaluation's start, from the stream (seed, "plan", "<tree>/root", 0)).
pub(super) fn search_input<'a, M: Model>(
    cx: &StageContext<'a, M>,
    tree: &'a ResolvedTree,
    jtables: Vec<&'a JTable>,
    policies: &'a BTreeMap<PolicyId, Policy>,
    tick: crate::learn::Tick<'a>,
) -> SearchInput<'a, M> {
    let StageContext { model, scenario, theta_grid, .. } = *cx;
    let mut rng = crate::rng::Stream::derive(scenario.seed, "plan", &format!("{}/root", tree.name), 0);
    SearchInput {
        model,
        name: &tree.name,
        spec: &tree.spec,
        prior: &scenario.theta.prior,
        theta_grid,
        jtables,
        rollout: match tree.leaf {
            Leaf::Bayes => None,
            Leaf::Rollout { policy, step_cap } => Some((&policies[&policy], step_cap)),
        },
        root: model.initial(scenario.evaluation.start, 0.0, &mut rng),
        seed: scenario.seed,
        tick,
    }
}

/// A searched tree as the stages use it: a unit read back from file carries no pooled prior
/// weight (see `Tree::dirichlet_pooled`), so it is set from the tree's spec here.
pub(super) fn with_spec_weights(mut tree: Tree, spec: &TreeSpec) -> Tree {
    tree.dirichlet_pooled = spec.dirichlet_pooled;
    tree
}

/// An evaluation unit's result: per row, its episodes with their handovers (which an
/// episode's own serialisation leaves out of the row's digest).
type EpisodesWithSwitches = Vec<Vec<(EpisodeResult, Option<Switch>)>>;

/// An episode and its handover apart, as a unit file keeps them.
fn switch_apart(mut episode: EpisodeResult) -> (EpisodeResult, Option<Switch>) {
    let switch = episode.switch.take();
    (episode, switch)
}

/// Evaluation units of [`EVAL_UNIT_EPISODES`] episode indices, every row in each (episode k of
/// all rows shares θ_k's transitions), run in parallel (and in parallel jobs within a unit);
/// then each row's tally and digest, in row order.
pub fn eval_stage<M: Model>(cx: &StageContext<'_, M>, out: &mut RunOutput, rec: &mut (dyn Recorder + Send)) -> Result<Option<u64>> {
    let StageContext { model, scenario, theta_grid, progress, units } = *cx;
    let tick = |n: u64| progress.advance(n);
    let bins = scenario.evaluation.bins.clone().unwrap_or_else(|| theta_grid.edges.clone());
    let spec = &scenario.evaluation;
    let rows = &spec.policies;
    let blocks = spec.episodes.div_ceil(EVAL_UNIT_EPISODES) as usize;
    progress.stage("eval", u64::from(spec.episodes) * rows.len() as u64);
    let job = EvalJob { spec, bins: &bins, seed: scenario.seed, tick: &tick };
    let done: Option<Vec<EpisodesWithSwitches>> = units.run(Stage::Eval, 0..blocks, blocks, rec, |block, lane| {
        let block = block as u32;
        let range = block * EVAL_UNIT_EPISODES..((block + 1) * EVAL_UNIT_EPISODES).min(spec.episodes);
        let by_row = evaluate_rows(model, rows, |r| controller_for(out, theta_grid, &rows[r]), &job, range, lane);
        by_row.into_iter().map(|episodes| episodes.into_iter().map(switch_apart).collect()).collect()
    })?;
    progress.finish_stage();
    let Some(mut done) = done else { return Ok(None) };
    let mut transitions = 0;
    for (r, row) in rows.iter().enumerate() {
        let episodes =
            done.iter_mut().flat_map(|unit| std::mem::take(&mut unit[r])).map(|(e, switch)| EpisodeResult { switch, ..e }).collect();
        let output = EvalOutput::of(row, episodes, &bins);
        transitions += output.transitions;
        rec.record(&Topic::tally(row), &output.tally);
        note_digest(cx.progress, rec, out, &format!("eval/{row}"), codec::digest(&(&output.episodes, &output.tally)));
        rec.boundary();
        out.evals.push(output);
    }
    Ok(Some(transitions))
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
