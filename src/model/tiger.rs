//! The tiger problem (Kaelbling, Littman & Cassandra 1998) as a tenon model. θ < 0.5: the tiger
//! is behind the left door. The state is the last thing heard, so a stationary policy can act on
//! one observation; the tree search adds memory.

use super::{Describe, Model, Outcome, Transition};
use crate::rng::Stream;
use crate::scenario::{Costs, Initial};

pub const LISTEN: u32 = 0;
pub const OPEN_LEFT: u32 = 1;
pub const OPEN_RIGHT: u32 = 2;
/// Discrete states: nothing heard yet, heard the tiger on the left, on the right.
pub const START: u32 = 0;
pub const HEARD_LEFT: u32 = 1;
pub const HEARD_RIGHT: u32 = 2;

pub struct Tiger {
    listen_accuracy: f64,
    costs: Costs,
}

impl Tiger {
    pub fn new(listen_accuracy: f64, costs: &Costs) -> Tiger {
        Tiger { listen_accuracy, costs: costs.clone() }
    }
}

fn tiger_left(theta: f64) -> bool {
    theta < 0.5
}

impl Describe for Tiger {
    fn actions(&self) -> &[&'static str] {
        &["listen", "open-left", "open-right"]
    }

    fn num_states(&self) -> u32 {
        3
    }

    fn state_label(&self, s: u32) -> String {
        ["start", "heard-left", "heard-right"][s as usize].to_string()
    }

    fn mirror_action(&self, action: u32) -> Option<u32> {
        Some([LISTEN, OPEN_RIGHT, OPEN_LEFT][action as usize])
    }

    fn mirror_state(&self, s: u32) -> Option<u32> {
        Some([START, HEARD_RIGHT, HEARD_LEFT][s as usize])
    }
}

impl Model for Tiger {
    type State = u32;

    fn discretize(&self, x: &u32) -> u32 {
        *x
    }

    /// `Train`: nothing heard (one time in three) or what one listen would have heard under θ,
    /// so every state is reached with the belief it would really carry.
    fn initial(&self, which: Initial, theta: f64, rng: &mut Stream) -> u32 {
        match which {
            Initial::Start => START,
            Initial::Train if rng.below(3) == 0 => START,
            Initial::Train => self.step(theta, &START, LISTEN, rng).next,
        }
    }

    fn step(&self, theta: f64, _x: &u32, action: u32, rng: &mut Stream) -> Transition<u32> {
        let left = tiger_left(theta);
        match action {
            LISTEN => {
                let correct = rng.bernoulli(self.listen_accuracy);
                let next = if left == correct { HEARD_LEFT } else { HEARD_RIGHT };
                Transition { next, outcome: Outcome::Running, cost: self.costs.step }
            }
            OPEN_LEFT | OPEN_RIGHT => {
                let eaten = left == (action == OPEN_LEFT);
                if eaten {
                    Transition { next: START, outcome: Outcome::Outside, cost: self.costs.outside }
                } else {
                    Transition { next: START, outcome: Outcome::Goal, cost: self.costs.goal }
                }
            }
            _ => panic!("tiger has 3 actions, got {action}"),
        }
    }
}
