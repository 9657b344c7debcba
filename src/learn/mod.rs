//! Learners and what they produce: Q tables, stationary policies (greedy, fixed, mirrored) and
//! the J tables the Bayesian leaf reads.

mod certainty_equivalence;
mod jtable;
mod policy;
mod robust_q;

pub use certainty_equivalence::CertaintyEquivalence;
pub use jtable::{JTable, JTableInput, QFallback, estimate_jtable};
pub use policy::{Controller, Policy, PolicySource, fixed_policy, greedy_actions, mirror_policy};
pub use robust_q::{LearnOutput, QTable, TemporalDifference, Tick, Update, learn};

use crate::model::{Model, Outcome, observe};
use crate::rng::Stream;

/// Runs `policy` from `x` under θ for at most `step_cap` steps; returns (cost, steps, outcome).
/// The one rollout loop shared by J tables and the BAMCP leaf.
pub fn rollout<M: Model>(model: &M, policy: &Policy, theta: f64, x: &M::State, step_cap: u32, rng: &mut Stream) -> (f64, u32, Outcome) {
    let mut x = x.clone();
    let mut cost = 0.0;
    for t in 0..step_cap {
        let tr = model.step(theta, &x, policy.act(model.discretize(&x)), rng);
        cost += tr.cost;
        if tr.outcome != Outcome::Running {
            debug_assert!(observe(model, &tr) >= model.num_states());
            return (cost, t + 1, tr.outcome);
        }
        x = tr.next;
    }
    (cost, step_cap, Outcome::Running)
}
