//! UCT over discrete histories with costs. Every simulation draws θ from b0 at the root (as in
//! BAMCP), steps the continuous model from the true root state, counts each outcome under θ's
//! cell, and values a new node — or any node at depth D — with the leaf rule, computed from the
//! counts current at that simulation (the current sample included). No rollouts unless the
//! tree's leaf is the BAMCP baseline.

use super::posterior::{best_policy, posterior};
use super::tree::{Action, NodeId, Obs, ROOT, Tree};
use crate::grid::{self, ThetaGrid};
use crate::learn::{JTable, Policy, rollout};
use crate::model::{Model, Outcome, observe};
use crate::record::{RecordExt, Recorder, SimulationRecord, Topic};
use crate::rng::Stream;
use crate::scenario::{Backup, Condition, Prior, TreeSpec};
use rayon::prelude::*;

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

/// Visits of the simulations of a batch that have descended but are not backed up yet, per
/// edge, and the value an edge reads while its only visits are pending: the worst simulation
/// total backed up so far in this tree (a deterministic virtual loss, in the tree's own cost
/// scale). Empty for a batch of one, whose search is the sequential one bit for bit.
#[derive(Default)]
struct Pending {
    visits: Vec<u32>,
    loss: f64,
}

impl Pending {
    fn at(&self, edge: usize) -> u32 {
        self.visits.get(edge).copied().unwrap_or(0)
    }

    fn add(&mut self, tree: &Tree, path: &[(NodeId, Action, f64, Obs)]) {
        self.visits.resize(tree.edge_n.len(), 0);
        for (node, action, _, _) in path {
            self.visits[tree.edge(*node, *action)] += 1;
        }
    }

    fn remove(&mut self, tree: &Tree, path: &[(NodeId, Action, f64, Obs)]) {
        for (node, action, _, _) in path {
            self.visits[tree.edge(*node, *action)] -= 1;
        }
    }
}

/// UCT's choice at `node`: an untried action first (lowest index), else
/// argmin Q − c·√(ln N / n), lowest index on ties. Pending visits count as tried and add to n
/// and N; an edge whose visits are all pending reads the virtual loss as Q. An edge without
/// pending visits reads exactly as in sequential UCT.
///
/// (The first rule pulled Q toward the virtual loss on every pending edge — the classic virtual
/// loss. On the peg, whose worst total is an outside failure ≈ 1e5, one pending visit made the
/// best edge look failed, and the `quick` BAMCP row lost all its successes at B ≥ 2;
/// docs/throughput.md.)
fn select(tree: &Tree, node: NodeId, c: f64, pending: &Pending) -> Action {
    let e = tree.edge(node, Action(0));
    let actions = tree.actions as usize;
    let n = |u: usize| tree.edge_n[e + u] + pending.at(e + u);
    if let Some(u) = (0..actions).position(|u| n(u) == 0) {
        return Action(u as u32);
    }
    let log_n = libm::log(f64::from((0..actions).map(n).sum::<u32>()));
    let mut best = (0u32, f64::INFINITY);
    for u in 0..actions {
        let virtual_visits = pending.at(e + u);
        // A pending visit only adds to n (its edge keeps its own Q, so the batch spreads by the
        // exploration bonus alone); an edge whose only visits are pending has no Q yet and reads
        // the virtual loss, so the batch tries the other untried edges first.
        let q = if virtual_visits > 0 && tree.edge_n[e + u] == 0 { pending.loss } else { tree.edge_q[e + u] };
        let score = q - c * (log_n / f64::from(n(u))).sqrt();
        if score < best.1 {
            best = (u as u32, score);
        }
    }
    Action(best.0)
}

fn count(tree: &mut Tree, node: NodeId, action: Action, outcome: Obs, child: NodeId, cell: usize) {
    let cells = tree.cells as usize;
    let edge = tree.edge(node, action);
    tree.edge_total[edge * cells + cell] += 1;
    tree.arrivals[child.index() * cells + cell] += 1;
    if tree.condition == Condition::State {
        let key = (tree.outcome[node.index()], action);
        let pooled = tree.pooled.entry(key).or_default();
        pooled.total.resize(cells, 0);
        pooled.total[cell] += 1;
        let row = pooled.by_outcome.entry(outcome).or_insert_with(|| vec![0; cells]);
        row[cell] += 1;
    }
}

/// One simulation between its descent and its backup.
struct Descent<S> {
    k: u32,
    theta: f64,
    cell: usize,
    path: Vec<(NodeId, Action, f64, Obs)>,
    leaf: LeafState<S>,
}

enum LeafState<S> {
    /// Known at the end of the descent: 0 after a terminal outcome, or the Bayesian leaf from
    /// the counts current then (the simulation's own sample included).
    Known(f64),
    /// The BAMCP rollout still to run from the state, on the simulation's stream as the descent
    /// left it (boxed: a peg state and a stream are large beside an f64).
    Rollout(Box<(S, Stream)>),
}

/// Simulations between two log flushes and progress ticks: a simulation is a few microseconds,
/// so a flush (a closed MCAP chunk) after each would cost more than the search.
const SIMULATIONS_PER_FLUSH: u32 = 1024;

/// The least Q over `node`'s tried actions (it has one: the backup just updated it).
fn best_tried_q(tree: &Tree, node: NodeId) -> f64 {
    let e = tree.edge(node, Action(0));
    (e..e + tree.actions as usize).filter(|&i| tree.edge_n[i] > 0).map(|i| tree.edge_q[i]).fold(f64::INFINITY, f64::min)
}

/// Simulation `k` from the root to its leaf: θ from b0 on the stream (seed, "plan", name, k),
/// UCT with the pending visits, outcomes counted under θ's cell as they happen.
fn descend<M: Model>(input: &SearchInput<'_, M>, tree: &mut Tree, pending: &Pending, k: u32, transitions: &mut u64) -> Descent<M::State> {
    let (model, spec) = (input.model, input.spec);
    let mut rng = Stream::derive(input.seed, "plan", input.name, u64::from(k));
    let theta = grid::sample(input.prior, &mut rng);
    let cell = input.theta_grid.cell_of(theta);
    let mut x = input.root.clone();
    let mut node = ROOT;
    let mut path = Vec::with_capacity(spec.depth as usize);
    let leaf = loop {
        if tree.depth[node.index()] >= spec.depth {
            break at_leaf(input, tree, node, x, rng);
        }
        let action = select(tree, node, spec.uct_c, pending);
        let tr = model.step(theta, &x, action.0, &mut rng);
        *transitions += 1;
        let outcome = Obs(observe(model, &tr));
        let (child, created) = tree.child_or_insert(node, action, outcome);
        count(tree, node, action, outcome, child, cell);
        path.push((node, action, tr.cost, outcome));
        if tr.outcome != Outcome::Running {
            break LeafState::Known(0.0);
        }
        x = tr.next;
        node = child;
        if created {
            break at_leaf(input, tree, node, x, rng);
        }
    };
    Descent { k, theta, cell, path, leaf }
}

/// A new node or a depth-D node: the Bayesian leaf now, or a rollout for later.
fn at_leaf<M: Model>(input: &SearchInput<'_, M>, tree: &Tree, node: NodeId, x: M::State, rng: Stream) -> LeafState<M::State> {
    match input.rollout {
        Some(_) => LeafState::Rollout(Box::new((x, rng))),
        None => {
            let belief = posterior(tree, &input.theta_grid.mass, node);
            LeafState::Known(best_policy(&belief, &input.jtables, tree.outcome[node.index()].0).value)
        }
    }
}

/// Runs a pending rollout; returns its transitions.
fn roll<M: Model>(input: &SearchInput<'_, M>, descent: &mut Descent<M::State>) -> u64 {
    let LeafState::Rollout(pending) = &mut descent.leaf else { return 0 };
    let (policy, cap) = input.rollout.expect("a rollout leaf");
    let (x, rng) = &mut **pending;
    let ending = rollout(input.model, policy, descent.theta, x, cap, rng);
    descent.leaf = LeafState::Known(ending.cost);
    u64::from(ending.steps)
}

/// Runs `spec.simulations` simulations, `spec.batch` at a time: each batch descends in index
/// order (each simulation steering away from the earlier ones' pending paths), runs its
/// rollouts (in parallel when the batch has more than one), then backs up in index order. The
/// tree, every record and the transition count are the same for any thread count; a batch of
/// one is the sequential search.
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
        Obs(root_state),
    );
    tree.dirichlet_pooled = spec.dirichlet_pooled;
    let topic = Topic::simulation(input.name);
    let mut transitions = 0u64;
    let mut pending = Pending::default();
    let batch = spec.batch.max(1);
    for first in (0..spec.simulations).step_by(batch as usize) {
        let last = spec.simulations.min(first.saturating_add(batch));
        let mut descents = Vec::with_capacity((last - first) as usize);
        for k in first..last {
            let descent = descend(input, &mut tree, &pending, k, &mut transitions);
            if batch > 1 {
                pending.add(&tree, &descent.path);
            }
            descents.push(descent);
        }
        transitions += if descents.len() > 1 {
            descents.par_iter_mut().map(|d| roll(input, d)).collect::<Vec<u64>>().iter().sum::<u64>()
        } else {
            descents.iter_mut().map(|d| roll(input, d)).sum()
        };
        for descent in descents {
            if batch > 1 {
                pending.remove(&tree, &descent.path);
            }
            let Descent { k, theta, cell, path, leaf } = descent;
            let LeafState::Known(leaf) = leaf else { unreachable!("every rollout ran") };
            if k % SIMULATIONS_PER_FLUSH == SIMULATIONS_PER_FLUSH - 1 {
                (input.tick)(u64::from(SIMULATIONS_PER_FLUSH));
            }
            // `total` is the sampled cost-to-go (logged, and the batch's virtual loss); `to_go`
            // what each edge receives, the same sums under the mean backup.
            let (mut total, mut to_go) = (leaf, leaf);
            for (n, u, cost, _) in path.iter().rev() {
                total += cost;
                to_go += cost;
                let e = tree.edge(*n, *u);
                tree.edge_n[e] += 1;
                tree.edge_q[e] += (to_go - tree.edge_q[e]) / f64::from(tree.edge_n[e]);
                if spec.backup == Backup::Best {
                    to_go = best_tried_q(&tree, *n);
                }
            }
            pending.loss = pending.loss.max(total);
            rec.record_with(&topic, || SimulationRecord {
                simulation: k,
                theta,
                cell: cell as u32,
                path: path.iter().map(|(_, u, _, o)| [u.0, o.0]).collect(),
                leaf_value: leaf,
                total,
            });
            if (k + 1) % SIMULATIONS_PER_FLUSH == 0 {
                rec.boundary();
            }
        }
    }
    (input.tick)(u64::from(spec.simulations % SIMULATIONS_PER_FLUSH));
    (tree, transitions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::PolicySource;
    use crate::plan::line::Line;
    use crate::plan::tree::ids::{o, u};
    use crate::record::{Buffer, Level};
    use crate::scenario::LeafSpec;
    use std::collections::BTreeMap;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// A tree whose root has `n` and `q` on its edges (one θ cell, one running state).
    fn root_with(n: &[u32], q: &[f64]) -> Tree {
        let mut t = Tree::new(n.len() as u32, 1, 1, 3, 1.0, Condition::History, o(0));
        t.edge_n.copy_from_slice(n);
        t.edge_q.copy_from_slice(q);
        t
    }

    #[test]
    fn select_tries_the_lowest_untried_action_first() {
        assert_eq!(select(&root_with(&[0, 0, 0], &[0.0; 3]), ROOT, 1.0, &Pending::default()), u(0));
        // Even a tried action with a very low Q waits until every action was tried once.
        assert_eq!(select(&root_with(&[2, 0, 0], &[-100.0, 0.0, 0.0]), ROOT, 1.0, &Pending::default()), u(1));
        assert_eq!(select(&root_with(&[2, 1, 0], &[-100.0, -100.0, 0.0]), ROOT, 0.0, &Pending::default()), u(2));
        assert_eq!(select(&root_with(&[0, 5, 5], &[0.0, -1.0, -1.0]), ROOT, 1.0, &Pending::default()), u(0));
    }

    #[test]
    fn select_subtracts_the_exploration_bonus_from_q() {
        // n = [7, 1], Q = [1, 1.5], N = 8, ln 8 = 2.07944:
        //   score_0 = 1   − c·√(2.07944 / 7) = 1   − c·0.54503
        //   score_1 = 1.5 − c·√(2.07944 / 1) = 1.5 − c·1.44202
        // c = 0: 1 < 1.5, the greedy u0. c = 0.5: 0.72748 < 0.77899, still u0.
        // c = 1: 0.45497 > 0.05798, exploration flips the choice to the rarely tried u1
        // (the flip is at c = 0.5 / (1.44202 − 0.54503) = 0.5574).
        let t = root_with(&[7, 1], &[1.0, 1.5]);
        assert_eq!(select(&t, ROOT, 0.0, &Pending::default()), u(0));
        assert_eq!(select(&t, ROOT, 0.5, &Pending::default()), u(0));
        assert_eq!(select(&t, ROOT, 1.0, &Pending::default()), u(1));
        assert_eq!(t.greedy(ROOT), Some(u(0)));
    }

    #[test]
    fn select_breaks_exact_ties_to_the_lowest_index() {
        // Equal n: score_u = Q_u − c·√(ln 3), the same bonus, so u1 and u2 tie exactly at 1 − 1.048.
        assert_eq!(select(&root_with(&[1, 1, 1], &[2.0, 1.0, 1.0]), ROOT, 1.0, &Pending::default()), u(1));
        assert_eq!(select(&root_with(&[4, 4, 4], &[1.0, 1.0, 1.0]), ROOT, 3.0, &Pending::default()), u(0));
        // c = 0: the bonus is 0·√(…) = 0 whatever n is, so u1 (n = 2) and u2 (n = 9) tie at 1.
        assert_eq!(select(&root_with(&[1, 2, 9], &[3.0, 1.0, 1.0]), ROOT, 0.0, &Pending::default()), u(1));
    }

    #[test]
    fn a_pending_visit_keeps_its_edges_own_q_and_an_edge_with_only_pending_visits_reads_the_loss() {
        let pending = |visits: Vec<u32>| Pending { visits, loss: 100.0 };
        // c = 0: u0 (Q 4, one visit pending) against u1 (Q 4.5). The pending visit leaves u0's Q
        // at 4, so u0 is taken again; pulling Q toward the loss would read (2·4 + 100)/3 = 36.
        let t = root_with(&[2, 1], &[4.0, 4.5]);
        assert_eq!(select(&t, ROOT, 0.0, &pending(vec![1, 0])), u(0));
        // ...but its bonus shrinks, which spreads the batch: at c = 1.5, without the pending visit
        // u0 scores 4 − 1.5·√(ln 3 / 2) = 2.888 against u1's 4.5 − 1.5·√(ln 3) = 2.928; with
        // it, u0 4 − 1.5·√(ln 4 / 3) = 2.980 against u1 4.5 − 1.5·√(ln 4) = 2.734.
        assert_eq!(select(&t, ROOT, 1.5, &Pending::default()), u(0));
        assert_eq!(select(&t, ROOT, 1.5, &pending(vec![1, 0])), u(1));
        // u1 has no visit but a pending one: tried, and its Q is the loss, so u0 is taken.
        let t = root_with(&[2, 0], &[4.0, 0.0]);
        assert_eq!(select(&t, ROOT, 0.0, &pending(vec![0, 1])), u(0));
    }

    #[test]
    fn count_adds_one_to_the_edge_total_and_the_childs_arrivals_per_cell() {
        // 2 actions, 3 cells, 2 running states (outcome 2 = GOAL); the root is in s1.
        let mut t = Tree::new(2, 3, 2, 3, 1.0, Condition::History, o(1));
        let (a, _) = t.child_or_insert(ROOT, u(1), o(0));
        let (g, _) = t.child_or_insert(ROOT, u(1), o(2));
        count(&mut t, ROOT, u(1), o(0), a, 2);
        count(&mut t, ROOT, u(1), o(0), a, 0);
        count(&mut t, ROOT, u(1), o(2), g, 2);
        let e = t.edge(ROOT, u(1));
        assert_eq!(&t.edge_total[e * 3..e * 3 + 3], &[1, 0, 2]);
        assert_eq!(&t.edge_total[0..3], &[0, 0, 0]);
        assert_eq!(&t.arrivals[a.index() * 3..a.index() * 3 + 3], &[1, 0, 1]);
        assert_eq!(&t.arrivals[g.index() * 3..g.index() * 3 + 3], &[0, 0, 1]);
        assert_eq!(t.arrivals_total(ROOT), 0);
        // `count` leaves visits and Q to the backup.
        assert_eq!((t.edge_n[e], t.edge_q[e]), (0, 0.0));
        assert!(t.pooled.is_empty());
    }

    #[test]
    fn count_pools_by_the_nodes_state_and_action_under_condition_state() {
        let mut t = Tree::new(2, 3, 2, 3, 1.0, Condition::State, o(1));
        let (a, _) = t.child_or_insert(ROOT, u(1), o(0)); // s1 —u1→ s0
        let (g, _) = t.child_or_insert(ROOT, u(1), o(2)); // s1 —u1→ GOAL
        let (b, _) = t.child_or_insert(a, u(0), o(1)); // s0 —u0→ s1
        let (c, _) = t.child_or_insert(b, u(1), o(0)); // s1 —u1→ s0, a second (s1, u1) edge
        count(&mut t, ROOT, u(1), o(0), a, 2);
        count(&mut t, ROOT, u(1), o(2), g, 2);
        count(&mut t, a, u(0), o(1), b, 0);
        count(&mut t, b, u(1), o(0), c, 0);
        // (s1, u1) = root's edge + b's edge: totals [0, 0, 2] + [1, 0, 0].
        let s1u1 = &t.pooled[&(o(1), u(1))];
        assert_eq!(s1u1.total, vec![1, 0, 2]);
        assert_eq!(s1u1.by_outcome, BTreeMap::from([(o(0), vec![1, 0, 1]), (o(2), vec![0, 0, 1])]));
        let s0u0 = &t.pooled[&(o(0), u(0))];
        assert_eq!((s0u0.total.clone(), s0u0.by_outcome.clone()), (vec![1, 0, 0], BTreeMap::from([(o(1), vec![1, 0, 0])])));
        assert_eq!(t.pooled.len(), 2);
        // The per-edge counts are kept as well.
        let e = t.edge(ROOT, u(1));
        assert_eq!(&t.edge_total[e * 3..e * 3 + 3], &[0, 0, 2]);
        assert_eq!(&t.arrivals[c.index() * 3..c.index() * 3 + 3], &[1, 0, 0]);
    }

    fn spec(depth: u32, simulations: u32, uct_c: f64) -> TreeSpec {
        TreeSpec {
            policy_set: "M".into(),
            depth,
            simulations,
            uct_c,
            dirichlet_e: 1.0,
            dirichlet_pooled: 0.0,
            condition: Condition::History,
            leaf: LeafSpec::Bayes,
            batch: 1,
            backup: Backup::Mean,
        }
    }

    fn one_cell() -> (Prior, ThetaGrid) {
        let prior = Prior::Points { points: vec![0.0], weights: vec![1.0] };
        let grid = ThetaGrid::new(&[-1.0, 1.0], &prior);
        (prior, grid)
    }

    /// `search` on the test model from s0, with its simulation records.
    fn grow(
        spec: &TreeSpec,
        (prior, grid): (&Prior, &ThetaGrid),
        jtables: Vec<&JTable>,
        rollout: Option<(&Policy, u32)>,
        seed: u64,
        tick: crate::learn::Tick<'_>,
    ) -> (Tree, u64, Buffer) {
        let input = SearchInput { model: &Line, name: "t", spec, prior, theta_grid: grid, jtables, rollout, root: 0, seed, tick };
        let mut buffer = Buffer::new(Level::Episodes);
        let (tree, transitions) = search(&input, &mut buffer);
        (tree, transitions, buffer)
    }

    /// (path, leaf value, total) of every simulation record.
    fn simulations(buffer: &Buffer) -> Vec<(Vec<[u32; 2]>, f64, f64)> {
        assert!(buffer.messages.iter().all(|m| m.topic == Topic::simulation("t")), "only simulation records");
        buffer.records::<SimulationRecord>(&Topic::simulation("t")).into_iter().map(|s| (s.path, s.leaf_value, s.total)).collect()
    }

    /// (path, leaf, total) of the five simulations worked out by hand below, sequential and in
    /// batches alike (on this model the pending visits steer the batches onto the same paths).
    fn five_on_the_line() -> Vec<(Vec<[u32; 2]>, f64, f64)> {
        vec![
            (vec![[0, 1]], 2.0, 3.0),
            (vec![[1, 2]], 0.0, 6.0),
            (vec![[0, 1], [0, 1]], 2.0, 5.0),
            (vec![[0, 1], [1, 2]], 0.0, 7.0),
            (vec![[0, 1], [0, 1]], 2.0, 5.0),
        ]
    }

    #[test]
    fn search_backs_the_running_mean_of_the_cost_to_go_up_the_path() {
        let (prior, grid) = one_cell();
        // One cell, so every posterior is [1] and the Bayesian leaf is J[s]: J(s0) = 100, J(s1) = 2.
        let j =
            JTable { policy: "p".into(), cells: 1, states: 2, value: vec![100.0, 2.0], visits: vec![1, 1], fallback: 0.0, transitions: 0 };
        let spec = spec(2, 5, 0.0);
        let ticks = AtomicU64::new(0);
        let tick = |n: u64| {
            ticks.fetch_add(n, Ordering::Relaxed);
        };
        let (tree, transitions, buffer) = grow(&spec, (&prior, &grid), vec![&j], None, 7, &tick);
        // c = 0 and D = 2. Edges are written (node, u); totals are leaf + costs from the bottom.
        // k = 0: root u0 untried: cost 1 → s1, new node 1, leaf J(s1) = 2. total 2 + 1 = 3.
        //        (0, u0): n 1, q = 0 + (3 − 0)/1 = 3.
        // k = 1: root u1 untried: cost 6 → GOAL (node 2), leaf 0. total 6. (0, u1): n 1, q 6.
        // k = 2: root argmin(3, 6) = u0 → node 1 (old); its u0 untried: cost 2 → s1, new node 3
        //        at depth 2, leaf 2. (1, u0): total 2 + 2 = 4, n 1, q 4.
        //        (0, u0): total 4 + 1 = 5, n 2, q = 3 + (5 − 3)/2 = 4.
        // k = 3: root argmin(4, 6) = u0 → node 1; its u1 untried: cost 6 → GOAL (node 4), leaf 0.
        //        (1, u1): total 6, n 1, q 6. (0, u0): total 6 + 1 = 7, n 3, q = 4 + (7 − 4)/3 = 5.
        // k = 4: root argmin(5, 6) = u0 → node 1, argmin(4, 6) = u0 → node 3 (old) at depth D:
        //        leaf J(s1) = 2, not expanded. (1, u0): total 4, n 2, q = 4 + (4 − 4)/2 = 4.
        //        (0, u0): total 5, n 4, q = 5 + (5 − 5)/4 = 5.
        assert_eq!(simulations(&buffer), five_on_the_line());
        assert_eq!(tree.len(), 5);
        assert_eq!(tree.path(NodeId(3)), vec![(u(0), o(1)), (u(0), o(1))]);
        assert_eq!(tree.path(NodeId(4)), vec![(u(0), o(1)), (u(1), o(2))]);
        // Edges: root = 0, 1; node 1 = 2, 3; nodes 2, 3, 4 were never left.
        assert_eq!(tree.edge_n, vec![4, 1, 2, 1, 0, 0, 0, 0, 0, 0]);
        assert_eq!(tree.edge_q, vec![5.0, 6.0, 4.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(tree.edge_total, tree.edge_n);
        assert_eq!(tree.arrivals, vec![0, 4, 1, 2, 1]);
        // Steps: 1 + 1 + 2 + 2 + 2; the Bayesian leaf simulates none.
        assert_eq!(transitions, 8);
        assert_eq!(ticks.load(Ordering::Relaxed), 5);
    }

    #[test]
    fn the_best_backup_passes_the_childs_best_q_up_the_path() {
        let (prior, grid) = one_cell();
        let j =
            JTable { policy: "p".into(), cells: 1, states: 2, value: vec![100.0, 2.0], visits: vec![1, 1], fallback: 0.0, transitions: 0 };
        let spec = TreeSpec { backup: Backup::Best, ..spec(2, 5, 0.0) };
        let (tree, _, buffer) = grow(&spec, (&prior, &grid), vec![&j], None, 7, &|_| {});
        // The five simulations of the mean backup's test choose the same paths; they log the
        // same sampled totals. What differs is what the root's u0 receives:
        // k = 0: 3 (n 1, q 3). k = 2: (1, u0) q 4, node 1's best 4, root gets 1 + 4: q 4.
        // k = 3: (1, u1) q 6, node 1's best min(4, 6) = 4: root gets 5, not 7: q = 4 + 1/3.
        // k = 4: (1, u0) q 4, best 4: root gets 5: q = 13/3 + (5 − 13/3)/4 = 4.5.
        assert_eq!(simulations(&buffer), five_on_the_line());
        assert_eq!(tree.edge_n, vec![4, 1, 2, 1, 0, 0, 0, 0, 0, 0]);
        assert!((tree.edge_q[0] - 4.5).abs() < 1e-12, "{}", tree.edge_q[0]);
        assert_eq!(tree.edge_q[1..4], [6.0, 4.0, 6.0]);
    }

    #[test]
    fn the_bayesian_leaf_counts_the_current_sample() {
        // Two θ points, one per cell, b0 = [1/2, 1/2]; Line ignores θ. One simulation: root u0 →
        // new node 1 in s1, counted under the sample's cell c before the leaf is valued. With
        // K = 4, e = 1: l_c = (1 + 1)/(4 + 1) = 2/5, the other cell's l = (1 + 0)/(4 + 0) = 1/4;
        // posterior ∝ [2/5, 1/4] = [8/20, 5/20] → c: 8/13, other: 5/13.
        // J(s1) = [0, 13] per cell: leaf = 13·5/13 = 5 if c = 0, 13·8/13 = 8 if c = 1 (the prior
        // alone would give 6.5). Total = leaf + 1.
        let prior = Prior::Points { points: vec![0.0, 1.0], weights: vec![1.0, 1.0] };
        let grid = ThetaGrid::new(&[-0.5, 0.5, 1.5], &prior);
        assert_eq!(grid.mass, vec![0.5, 0.5]);
        let j = JTable {
            policy: "p".into(),
            cells: 2,
            states: 2,
            value: vec![0.0, 0.0, 0.0, 13.0],
            visits: vec![1; 4],
            fallback: 0.0,
            transitions: 0,
        };
        let mut seen = [false; 2];
        for seed in 0..8 {
            let spec = spec(3, 1, 1.0);
            let (tree, _, buffer) = grow(&spec, (&prior, &grid), vec![&j], None, seed, &|_| {});
            let sim = &buffer.records::<SimulationRecord>(&Topic::simulation("t"))[0];
            let c = sim.cell as usize;
            assert_eq!(tree.arrivals[2 + c], 1);
            let want = if c == 0 { 5.0 } else { 8.0 };
            assert!((sim.leaf_value - want).abs() <= 1e-14, "seed {seed}, cell {c}: {}", sim.leaf_value);
            assert_eq!(tree.edge_q[0], sim.leaf_value + 1.0);
            seen[c] = true;
        }
        assert_eq!(seen, [true, true], "the seeds drew θ from both cells");
    }

    #[test]
    fn a_rollout_leaf_adds_its_cost_and_its_steps() {
        let (prior, grid) = one_cell();
        // The rollout policy steps forever; capped at 3 steps from s1 it costs 3·2 = 6.
        let stepper = Policy { name: "stepper".into(), source: PolicySource::Fixed, actions: vec![0, 0] };
        let spec = spec(2, 3, 0.0);
        let (tree, transitions, buffer) = grow(&spec, (&prior, &grid), vec![], Some((&stepper, 3)), 1, &|_| {});
        // k = 0: u0 (cost 1) → new node, rollout 6: total 7. k = 1: u1 → GOAL: total 6.
        // k = 2: argmin(7, 6) = u1 → GOAL again: (0, u1) q = 6 + (6 − 6)/2 = 6.
        assert_eq!(simulations(&buffer), vec![(vec![[0, 1]], 6.0, 7.0), (vec![[1, 2]], 0.0, 6.0), (vec![[1, 2]], 0.0, 6.0)]);
        assert_eq!((tree.edge_n[0], tree.edge_q[0], tree.edge_n[1], tree.edge_q[1]), (1, 7.0, 2, 6.0));
        // Steps: (1 + 3 rollout) + 1 + 1.
        assert_eq!(transitions, 6);
    }

    /// Batch 3, then 2, on the test model (c = 0, D = 2, J(s0) = 100, J(s1) = 2). Pending
    /// visits count as tried; an edge with no other visits reads the virtual loss (the worst
    /// total backed up so far); backups apply in index order.
    #[test]
    fn a_batch_steers_its_simulations_apart_by_their_pending_visits() {
        let (prior, grid) = one_cell();
        let j =
            JTable { policy: "p".into(), cells: 1, states: 2, value: vec![100.0, 2.0], visits: vec![1, 1], fallback: 0.0, transitions: 0 };
        let mut spec = spec(2, 5, 0.0);
        spec.batch = 3;
        let (tree, transitions, buffer) = grow(&spec, (&prior, &grid), vec![&j], None, 7, &|_| {});
        // Batch k = 0, 1, 2 (no backup yet, loss 0):
        //   k = 0: root u0 untried → node 1 (s1), leaf 2. Pending (0, u0).
        //   k = 1: u0 is pending, so tried: u1 untried → GOAL. Pending (0, u1).
        //   k = 2: both pending: Q_eff = (0·0 + 0·1)/1 = 0 for both, a tie → u0 → node 1, whose
        //          u0 is untried → node 3 at depth 2, leaf 2.
        //   Backups: k0 total 3 → (0,u0) 1, 3; loss 3. k1 total 6 → (0,u1) 1, 6; loss 6.
        //   k2 total 5 → (1,u0) 1, 4; (0,u0) 2, 4.
        // Batch k = 3, 4:
        //   k = 3: root argmin(4, 6) = u0 → node 1: u1 untried → GOAL. Pending (0,u0), (1,u1).
        //   k = 4: root u0 keeps its own Q, 4 < 6 → u0 → node 1: (1, u1) has only a pending
        //          visit, so it reads the loss, 6 > Q(u0) = 4 → u0 → node 3 at depth D, leaf 2.
        //          (Without the virtual loss (1, u1) would read Q = 0 and be taken again.)
        //   Backups: k3 total 7 → (1,u1) 1, 6; (0,u0) 3, 5. k4 total 5 → (1,u0) 2, 4; (0,u0) 4, 5.
        assert_eq!(simulations(&buffer), five_on_the_line());
        assert_eq!(tree.edge_n, vec![4, 1, 2, 1, 0, 0, 0, 0, 0, 0]);
        assert_eq!(tree.edge_q, vec![5.0, 6.0, 4.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(transitions, 8);
    }

    /// Batched rollouts run in parallel, yet the tree, the records and the transition count
    /// are the same with one thread and with three.
    #[test]
    fn a_batched_search_is_the_same_on_any_number_of_threads() {
        let (prior, grid) = one_cell();
        let stepper = Policy { name: "stepper".into(), source: PolicySource::Fixed, actions: vec![0, 0] };
        let mut spec = spec(3, 200, 2.0);
        spec.batch = 8;
        let grown = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let (tree, transitions, buffer) = grow(&spec, (&prior, &grid), vec![], Some((&stepper, 5)), 3, &|_| {});
                (tree.edge_n.clone(), tree.edge_q.clone(), transitions, simulations(&buffer))
            })
        };
        let one = grown(1);
        assert_eq!(one.3.len(), 200);
        assert_eq!(one, grown(3));
    }
}
