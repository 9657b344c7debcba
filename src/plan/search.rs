//! UCT over discrete histories with costs. Every simulation draws θ from b0 at the root (as in
//! BAMCP), steps the continuous model from the true root state, counts each outcome under θ's
//! cell, and values a new node — or any node at depth D — with the leaf rule, computed from the
//! counts current at that simulation (the current sample included). No rollouts unless the
//! tree's leaf is the BAMCP baseline.

use super::posterior::{best_policy, posterior};
use super::tree::{ROOT, Tree};
use crate::grid::{self, ThetaGrid};
use crate::learn::{JTable, Policy, rollout};
use crate::model::{Model, Outcome, observe};
use crate::record::{RecordExt, Recorder, SimulationRecord, Topic};
use crate::rng::Stream;
use crate::scenario::{Condition, Prior, TreeSpec};

/// Everything a search reads. Building it computes nothing (construction is cheap; `search` runs).
pub struct SearchInput<'a, M: Model> {
    pub model: &'a M,
    pub name: &'a str,
    pub spec: &'a TreeSpec,
    pub prior: &'a Prior,
    pub theta_grid: &'a ThetaGrid,
    /// J tables of the policy set, in the set's order (the Bayesian leaf).
    pub jtables: Vec<&'a JTable>,
    /// The rollout policy and its step cap (the BAMCP leaf).
    pub rollout: Option<(&'a Policy, u32)>,
    /// The true continuous start state.
    pub root: M::State,
    pub seed: u64,
    /// Called with the simulations done, every [`SIMULATIONS_PER_FLUSH`] and at the end.
    pub tick: crate::learn::Tick<'a>,
}

/// UCT's choice at `node`: an untried action first (lowest index), else
/// argmin Q − c·√(ln N / n), lowest index on ties.
fn select(tree: &Tree, node: u32, c: f64) -> u32 {
    let e = tree.edge(node, 0);
    let n_edges = &tree.edge_n[e..e + tree.actions as usize];
    if let Some(u) = n_edges.iter().position(|n| *n == 0) {
        return u as u32;
    }
    let log_n = f64::from(n_edges.iter().sum::<u32>()).ln();
    let mut best = (0u32, f64::INFINITY);
    for (u, n) in n_edges.iter().enumerate() {
        let score = tree.edge_q[e + u] - c * (log_n / f64::from(*n)).sqrt();
        if score < best.1 {
            best = (u as u32, score);
        }
    }
    best.0
}

fn count(tree: &mut Tree, node: u32, action: u32, outcome: u32, child: u32, cell: usize) {
    let cells = tree.cells as usize;
    let edge = tree.edge(node, action);
    tree.edge_total[edge * cells + cell] += 1;
    tree.arrivals[child as usize * cells + cell] += 1;
    if tree.condition == Condition::State {
        let key = (tree.outcome[node as usize], action);
        let pooled = tree.pooled.entry(key).or_default();
        pooled.total.resize(cells, 0);
        pooled.total[cell] += 1;
        let row = pooled.by_outcome.entry(outcome).or_insert_with(|| vec![0; cells]);
        row[cell] += 1;
    }
}

/// The leaf's value and the transitions a rollout simulated for it.
fn leaf_value<M: Model>(input: &SearchInput<'_, M>, tree: &Tree, node: u32, theta: f64, x: &M::State, rng: &mut Stream) -> (f64, u64) {
    match input.rollout {
        Some((policy, cap)) => {
            let ending = rollout(input.model, policy, theta, x, cap, rng);
            (ending.cost, u64::from(ending.steps))
        }
        None => {
            let belief = posterior(tree, &input.theta_grid.mass, node);
            (best_policy(&belief, &input.jtables, tree.outcome[node as usize]).value, 0)
        }
    }
}

/// Simulations between two log flushes and progress ticks: a simulation is a few microseconds,
/// so a flush (a closed MCAP chunk) after each would cost more than the search.
const SIMULATIONS_PER_FLUSH: u32 = 1024;

/// Runs `spec.simulations` simulations; simulation k uses the stream (seed, "plan", name, k).
pub fn search<M: Model>(input: &SearchInput<'_, M>, rec: &mut impl Recorder) -> (Tree, u64) {
    let model = input.model;
    let spec = input.spec;
    let root_state = model.discretize(&input.root);
    let mut tree = Tree::new(
        model.actions().len() as u32,
        input.theta_grid.cells() as u32,
        model.num_states(),
        spec.depth,
        spec.dirichlet_e,
        spec.condition,
        root_state,
    );
    let topic = Topic::simulation(input.name);
    let mut transitions = 0u64;
    let mut path: Vec<(u32, u32, f64, u32)> = Vec::with_capacity(spec.depth as usize);
    for k in 0..spec.simulations {
        if k % SIMULATIONS_PER_FLUSH == SIMULATIONS_PER_FLUSH - 1 {
            (input.tick)(u64::from(SIMULATIONS_PER_FLUSH));
        }
        let mut rng = Stream::derive(input.seed, "plan", input.name, u64::from(k));
        let theta = grid::sample(input.prior, &mut rng);
        let cell = input.theta_grid.cell_of(theta);
        let mut x = input.root.clone();
        let mut node = ROOT;
        path.clear();
        let leaf = loop {
            if tree.depth[node as usize] >= spec.depth {
                let (value, steps) = leaf_value(input, &tree, node, theta, &x, &mut rng);
                transitions += steps;
                break value;
            }
            let action = select(&tree, node, spec.uct_c);
            let tr = model.step(theta, &x, action, &mut rng);
            transitions += 1;
            let outcome = observe(model, &tr);
            let (child, created) = tree.child_or_insert(node, action, outcome);
            count(&mut tree, node, action, outcome, child, cell);
            path.push((node, action, tr.cost, outcome));
            if tr.outcome != Outcome::Running {
                break 0.0;
            }
            x = tr.next;
            node = child;
            if created {
                let (value, steps) = leaf_value(input, &tree, node, theta, &x, &mut rng);
                transitions += steps;
                break value;
            }
        };
        let mut total = leaf;
        for (n, u, cost, _) in path.iter().rev() {
            total += cost;
            let e = tree.edge(*n, *u);
            tree.edge_n[e] += 1;
            tree.edge_q[e] += (total - tree.edge_q[e]) / f64::from(tree.edge_n[e]);
        }
        rec.record_with(&topic, || SimulationRecord {
            simulation: k,
            theta,
            cell: cell as u32,
            path: path.iter().map(|(_, u, _, o)| [*u, *o]).collect(),
            leaf_value: leaf,
            total,
        });
        if (k + 1) % SIMULATIONS_PER_FLUSH == 0 {
            rec.boundary();
        }
    }
    (input.tick)(u64::from(spec.simulations % SIMULATIONS_PER_FLUSH));
    (tree, transitions)
}
