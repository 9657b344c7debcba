//! Learners and what they produce: Q tables, stationary policies (greedy, fixed, mirrored) and
//! the J tables the Bayesian leaf reads.

mod certainty_equivalence;
mod jtable;
mod policy;
mod robust_q;

pub use certainty_equivalence::CertaintyEquivalence;
pub use jtable::{CellRow, JTable, JTableInput, JTableRow, QFallback, assemble_jtable, estimate_cell, estimate_jtable, unvisited_value};
pub use policy::{Controller, Handover, Policy, PolicySource, fixed_policy, greedy_actions, mirror_policy};
pub use robust_q::{LearnOutput, QTable, TemporalDifference, Tick, Update, learn};

use crate::model::{Ending, Model, simulate};
use crate::rng::Stream;

/// Runs `policy` from `x` under θ for at most `step_cap` steps (the BAMCP leaf's rollout).
pub fn rollout<M: Model>(model: &M, policy: &Policy, theta: f64, x: &M::State, step_cap: u32, rng: &mut Stream) -> Ending {
    simulate(model, theta, x.clone(), step_cap, rng, &mut { policy })
}
