//! J episodes along a searched tree: the J tables' refinement (`jtables.refine`, issue 10).
//!
//! A J table's entry is the mean over every J episode that passed through its discrete state, and
//! the random prefixes that start J episodes reach a depth-D state's bin mostly along other paths
//! than the one a tree hands over on, so the leaf rule reads an aliased value exactly where it
//! matters (docs/calibration.md, issue 10 steps 2–4). These episodes start where the evaluation
//! starts, follow a searched tree (as π^p_D would, or drawing actions by the tree's visits), and
//! hand over to one fixed member of its set; only the steps from the handover on count, so each
//! adds one visit at a handover state the tree reaches under its θ, and every-visit costs-to-go
//! along the member's path after it.

use super::deploy::{Deployed, Handoff, step_along};
use super::tree::{Action, NodeId, ROOT, Tree};
use crate::grid::{self, ThetaGrid};
use crate::learn::{CellRow, Controller, Policy};
use crate::model::{Driver, Model, Outcome, Step, simulate};
use crate::rng::Stream;
use crate::scenario::{Follow, Initial, Prior};

/// What one (member, θ cell) unit of a refinement round reads.
pub struct RefineInput<'a, M: Model> {
    pub model: &'a M,
    /// The member whose J table the episodes add to.
    pub policy: &'a Policy,
    /// The round's pilot trees whose policy set holds `policy`, in tree name order, each with
    /// its tree's name.
    pub pilots: Vec<(&'a str, &'a Tree)>,
    pub prior: &'a Prior,
    pub theta_grid: &'a ThetaGrid,
    /// Where every episode starts (the evaluation's start: the trees' root).
    pub start: Initial,
    /// Episodes per pilot.
    pub episodes: u32,
    /// How an episode follows a pilot before it hands over.
    pub follow: Follow,
    /// The member's step cap after the handover (the J tables').
    pub step_cap: u32,
    /// One stream per (pilot, round, θ cell, episode) for every member alike (`jtables.common_draws`).
    pub common_draws: bool,
    /// Added to every cost-to-go of an episode the cap cut (as in the J tables).
    pub truncated_cost: f64,
    pub round: u32,
    pub seed: u64,
}

/// Plays a deployed tree whose handoff is the member, and keeps (state, cost) of every step from
/// the handover on.
struct AlongTree<'a> {
    deployed: Deployed<'a>,
    visited: Vec<(u32, f64)>,
}

impl<M: Model> Driver<M> for AlongTree<'_> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, _rng: &mut Stream) -> u32 {
        self.deployed.act(s)
    }
    fn after(&mut self, step: &Step<'_, M::State>) {
        self.deployed.observe(step.action, step.outcome);
        if self.deployed.has_switched() {
            self.visited.push((step.s, step.transition.cost));
        }
    }
}

/// Walks a tree drawing each action in proportion to its visits (from the episode's stream), and
/// hands over to the member at depth D, at a node without visits, or once the walk leaves the
/// tree, as π^p_D does; keeps (state, cost) of every step from the handover on.
struct ByVisits<'a> {
    tree: &'a Tree,
    policy: &'a Policy,
    node: Option<NodeId>,
    switched: bool,
    weights: Vec<f64>,
    visited: Vec<(u32, f64)>,
}

impl<M: Model> Driver<M> for ByVisits<'_> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, rng: &mut Stream) -> u32 {
        if !self.switched
            && let Some(node) = self.node
            && self.tree.depth[node.index()] < self.tree.depth_limit
            && self.tree.visits(node) > 0
        {
            let e = self.tree.edge(node, Action(0));
            self.weights.clear();
            self.weights.extend(self.tree.edge_n[e..e + self.tree.actions as usize].iter().map(|n| f64::from(*n)));
            return rng.weighted(&self.weights) as u32;
        }
        self.switched = true;
        self.policy.act(s)
    }
    fn after(&mut self, step: &Step<'_, M::State>) {
        if self.switched {
            self.visited.push((step.s, step.transition.cost));
        } else {
            step_along(self.tree, &mut self.node, step.action, step.outcome);
        }
    }
}

/// One episode's visits from the handover on, by the follow mode.
fn walk<M: Model>(
    model: &M,
    (tree, policy, prior): (&Tree, &Policy, &[f64]),
    follow: Follow,
    (theta, start, cap): (f64, M::State, u32),
    rng: &mut Stream,
) -> (crate::model::Ending, Vec<(u32, f64)>) {
    match follow {
        Follow::Deployment => {
            let mut along = AlongTree { deployed: Deployed::new(tree, prior, Handoff::Rollout(policy)), visited: Vec::new() };
            along.deployed.begin();
            let ending = simulate(model, theta, start, cap, rng, &mut along);
            (ending, along.visited)
        }
        Follow::Visits => {
            let mut walker = ByVisits { tree, policy, node: Some(ROOT), switched: false, weights: Vec::new(), visited: Vec::new() };
            let ending = simulate(model, theta, start, cap, rng, &mut walker);
            (ending, walker.visited)
        }
    }
}

/// The refinement's sums of costs-to-go and visits per discrete state for one θ cell, and the
/// transitions taken: [`CellRow`] with sums where the J tables hold means. Pure in its inputs;
/// episode k of pilot p draws from (seed, "refine", policy, round·2⁴⁸ + p·2⁴⁰ + cell·2³² + k),
/// or with `common_draws` from (seed, "refine/common", the pilot's tree, round·2⁴⁸ + cell·2³² +
/// k): every member then walks the pilot to the same handover under the same θ.
pub fn refine_cell<M: Model>(input: &RefineInput<'_, M>, cell: usize) -> CellRow {
    let RefineInput { model, policy, prior, theta_grid, .. } = *input;
    let states = model.num_states() as usize;
    let mut sum = vec![0.0f64; states];
    let mut visits = vec![0u32; states];
    let mut transitions = 0u64;
    if theta_grid.mass[cell] == 0.0 {
        return (sum, visits, transitions);
    }
    for (p, &(tree_name, pilot)) in input.pilots.iter().enumerate() {
        for k in 0..input.episodes {
            let episode = (u64::from(input.round) << 48) | ((cell as u64) << 32) | u64::from(k);
            let mut rng = if input.common_draws {
                Stream::derive(input.seed, "refine/common", tree_name, episode)
            } else {
                Stream::derive(input.seed, "refine", &policy.name, episode | ((p as u64) << 40))
            };
            let theta = grid::sample_in_cell(prior, theta_grid, cell, &mut rng);
            let start = model.initial(input.start, theta, &mut rng);
            let run = (theta, start, pilot.depth_limit + input.step_cap);
            let (ending, visited) = walk(model, (pilot, policy, &theta_grid.mass), input.follow, run, &mut rng);
            transitions += u64::from(ending.steps);
            let mut to_go = if ending.outcome != Outcome::Running { 0.0 } else { input.truncated_cost };
            for (s, cost) in visited.iter().rev() {
                to_go += cost;
                sum[*s as usize] += to_go;
                visits[*s as usize] += 1;
            }
        }
    }
    (sum, visits, transitions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::PolicySource;
    use crate::plan::line::Line;
    use crate::plan::tree::Obs;
    use crate::scenario::Condition;

    /// A depth-1 tree on [`Line`] whose root tried `step` 3 times (Q 7) and `finish` `finish_n`
    /// times (Q 8), so the greedy action is `step`.
    fn root_tried(finish_n: u32) -> Tree {
        let mut tree = Tree::new(2, 1, 2, 1, 1.0, Condition::History, Obs(0));
        tree.edge_n.copy_from_slice(&[3, finish_n]);
        tree.edge_q.copy_from_slice(&[7.0, 8.0]);
        tree
    }

    fn refined(tree: &Tree, follow: Follow) -> CellRow {
        let prior = Prior::Points { points: vec![0.0], weights: vec![1.0] };
        let grid = ThetaGrid::new(&[-1.0, 1.0], &prior);
        let finisher = Policy { name: "finisher".into(), source: PolicySource::Fixed, actions: vec![1, 1] };
        let input = RefineInput {
            model: &Line,
            policy: &finisher,
            pilots: vec![("tree", tree)],
            prior: &prior,
            theta_grid: &grid,
            start: Initial::Start,
            episodes: 200,
            follow,
            step_cap: 10,
            common_draws: false,
            truncated_cost: 1e5,
            round: 0,
            seed: 7,
        };
        refine_cell(&input, 0)
    }

    #[test]
    fn only_the_steps_from_the_handover_count() {
        // Deployment: the greedy `step` (cost 1, to s1), then the tree is at depth D and hands
        // over in s1, where the member's `finish` costs 6: one visit of s1 worth 6 per episode.
        let (sum, visits, transitions) = refined(&root_tried(1), Follow::Deployment);
        assert_eq!((sum, visits, transitions), (vec![0.0, 1200.0], vec![0, 200], 400));
        // By visits: `step` 3 times in 4, after which the same handover; `finish` ends the episode
        // inside the tree, before any handover, and adds nothing.
        let (sum, visits, transitions) = refined(&root_tried(1), Follow::Visits);
        let steps = visits[1];
        assert!((120..=180).contains(&steps), "about 150 of 200 draws take `step`: {steps}");
        assert_eq!((sum, visits[0], transitions), (vec![0.0, 6.0 * f64::from(steps)], 0, u64::from(200 + steps)));
        // An action the search never tried is never drawn.
        assert_eq!(refined(&root_tried(0), Follow::Visits), (vec![0.0, 1200.0], vec![0, 200], 400));
    }
}
