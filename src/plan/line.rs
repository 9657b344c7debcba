//! A test model for the planner's unit tests.

use crate::model::{Describe, Model, Outcome, Transition};
use crate::rng::Stream;

/// A deterministic two-state line that ignores θ: `step` (u0) from s costs s + 1 and moves to
/// s1; `finish` (u1) costs 6 and reaches GOAL (outcome 2).
pub struct Line;

impl Describe for Line {
    fn actions(&self) -> &[&'static str] {
        &["step", "finish"]
    }
    fn num_states(&self) -> u32 {
        2
    }
    fn state_label(&self, s: u32) -> String {
        format!("s{s}")
    }
}

impl Model for Line {
    type State = u32;
    fn discretize(&self, x: &u32) -> u32 {
        *x
    }
    fn initial(&self, _which: crate::scenario::Initial, _theta: f64, _rng: &mut Stream) -> u32 {
        0
    }
    fn step(&self, _theta: f64, x: &u32, action: u32, _rng: &mut Stream) -> Transition<u32> {
        match action {
            0 => Transition { next: 1, outcome: Outcome::Running, cost: f64::from(x + 1) },
            _ => Transition { next: *x, outcome: Outcome::Goal, cost: 6.0 },
        }
    }
    fn draws_noise(&self) -> bool {
        false
    }
}
