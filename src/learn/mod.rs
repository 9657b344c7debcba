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

/// An episode's random prefix (J's and the learners' `random_prefix`): its first `length`
/// actions are uniform, then the episode's own rule acts.
#[derive(Clone, Copy, Default)]
struct Prefix {
    length: u32,
    taken: u32,
}

impl Prefix {
    /// A length uniform in 0..=max; no draw for max = 0, so a scenario without the key keeps
    /// its streams.
    fn draw(max: u32, rng: &mut Stream) -> Prefix {
        Prefix { length: if max > 0 { rng.below(max + 1) } else { 0 }, taken: 0 }
    }

    /// Whether this action is still one of the prefix's (counting it if so).
    fn take(&mut self) -> bool {
        let within = self.taken < self.length;
        self.taken += u32::from(within);
        within
    }
}
