//! J episodes along a tree's deployment: the J tables' refinement (`jtables.refine`, issue 10).
//!
//! A J table's entry is the mean over every J episode that passed through its discrete state, and
//! the random prefixes that start J episodes reach a depth-D state's bin mostly along other paths
//! than the one a tree hands over on, so the leaf rule reads an aliased value exactly where it
//! matters (docs/calibration.md, issue 10 steps 2–4). These episodes start where the evaluation
//! starts, follow a searched tree as π^p_D would, and hand over to one fixed member of its set;
//! only the steps from the handover on count, so each adds one visit at the handover state the
//! deployed tree reaches under its θ, and every-visit costs-to-go along the member's path after.

use super::deploy::{Deployed, Handoff};
use super::tree::Tree;
use crate::grid::{self, ThetaGrid};
use crate::learn::{CellRow, Controller, Policy};
use crate::model::{Driver, Model, Outcome, Step, simulate};
use crate::rng::Stream;
use crate::scenario::{Initial, Prior};

/// What one (member, θ cell) unit of a refinement round reads.
pub struct RefineInput<'a, M: Model> {
    pub model: &'a M,
    /// The member whose J table the episodes add to.
    pub policy: &'a Policy,
    /// The round's pilot trees whose policy set holds `policy`, in tree name order.
    pub pilots: Vec<&'a Tree>,
    pub prior: &'a Prior,
    pub theta_grid: &'a ThetaGrid,
    /// Where every episode starts (the evaluation's start: the trees' root).
    pub start: Initial,
    /// Episodes per pilot.
    pub episodes: u32,
    /// The member's step cap after the handover (the J tables').
    pub step_cap: u32,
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

/// The refinement's sums of costs-to-go and visits per discrete state for one θ cell, and the
/// transitions taken: [`CellRow`] with sums where the J tables hold means. Pure in its inputs;
/// episode k of pilot p draws from (seed, "refine", policy, round·2⁴⁸ + p·2⁴⁰ + cell·2³² + k).
pub fn refine_cell<M: Model>(input: &RefineInput<'_, M>, cell: usize) -> CellRow {
    let RefineInput { model, policy, prior, theta_grid, .. } = *input;
    let states = model.num_states() as usize;
    let mut sum = vec![0.0f64; states];
    let mut visits = vec![0u32; states];
    let mut transitions = 0u64;
    if theta_grid.mass[cell] == 0.0 {
        return (sum, visits, transitions);
    }
    for (p, pilot) in input.pilots.iter().enumerate() {
        let mut along = AlongTree { deployed: Deployed::new(pilot, &theta_grid.mass, Handoff::Rollout(policy)), visited: Vec::new() };
        for k in 0..input.episodes {
            let index = (u64::from(input.round) << 48) | ((p as u64) << 40) | ((cell as u64) << 32) | u64::from(k);
            let mut rng = Stream::derive(input.seed, "refine", &policy.name, index);
            let theta = grid::sample_in_cell(prior, theta_grid, cell, &mut rng);
            let start = model.initial(input.start, theta, &mut rng);
            along.deployed.begin();
            along.visited.clear();
            let ending = simulate(model, theta, start, pilot.depth_limit + input.step_cap, &mut rng, &mut along);
            transitions += u64::from(ending.steps);
            let mut to_go = if ending.outcome != Outcome::Running { 0.0 } else { input.truncated_cost };
            for (s, cost) in along.visited.iter().rev() {
                to_go += cost;
                sum[*s as usize] += to_go;
                visits[*s as usize] += 1;
            }
        }
    }
    (sum, visits, transitions)
}
