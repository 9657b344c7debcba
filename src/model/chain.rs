//! A corridor with three fast lanes, of which θ ∈ {0, 1, 2} says which is safe: the other two
//! drop the agent into a pit (OUTSIDE). `crawl` is safe whatever θ is but moves only with
//! probability `crawl_success`; `probe` shows θ for one step, at a cost. The signal is gone after
//! the next action, so a stationary policy cannot use it for long, but a history can.

use super::{Describe, Model, Outcome, Transition};
use crate::rng::Stream;
use crate::scenario::{Costs, Initial};

pub const CRAWL: u32 = 3;
pub const PROBE: u32 = 4;
/// Signal values: 0 = none, 1 + k = "lane k is safe".
const SIGNALS: u32 = 4;

/// (cell, signal).
pub type ChainState = (u32, u32);

pub struct Chain {
    length: u32,
    crawl_success: f64,
    probe_cost: f64,
    costs: Costs,
}

impl Chain {
    pub fn new(length: u32, crawl_success: f64, probe_cost: f64, costs: &Costs) -> Chain {
        Chain { length, crawl_success, probe_cost, costs: costs.clone() }
    }

    fn advance(&self, cell: u32, cost: f64) -> Transition<ChainState> {
        if cell + 1 >= self.length {
            Transition { next: (self.length, 0), outcome: Outcome::Goal, cost: self.costs.goal }
        } else {
            Transition { next: (cell + 1, 0), outcome: Outcome::Running, cost }
        }
    }
}

/// The safe lane for θ (θ is rounded to the nearest of 0, 1, 2).
pub fn safe_lane(theta: f64) -> u32 {
    theta.round().clamp(0.0, 2.0) as u32
}

impl Describe for Chain {
    fn actions(&self) -> &[&'static str] {
        &["fast-0", "fast-1", "fast-2", "crawl", "probe"]
    }

    fn num_states(&self) -> u32 {
        self.length * SIGNALS
    }

    fn state_label(&self, s: u32) -> String {
        let (cell, signal) = (s / SIGNALS, s % SIGNALS);
        match signal {
            0 => format!("cell{cell}"),
            k => format!("cell{cell}+safe{}", k - 1),
        }
    }
}

impl Model for Chain {
    type State = ChainState;

    fn discretize(&self, x: &ChainState) -> u32 {
        x.0 * SIGNALS + x.1
    }

    fn initial(&self, which: Initial, theta: f64, rng: &mut Stream) -> ChainState {
        match which {
            Initial::Start => (0, 0),
            Initial::Train => {
                let cell = rng.below(self.length);
                let signal = if rng.bernoulli(0.5) { 0 } else { 1 + safe_lane(theta) };
                (cell, signal)
            }
        }
    }

    fn step(&self, theta: f64, x: &ChainState, action: u32, rng: &mut Stream) -> Transition<ChainState> {
        let (cell, _) = *x;
        let safe = safe_lane(theta);
        match action {
            lane @ 0..=2 if lane == safe => self.advance(cell, self.costs.step),
            0..=2 => Transition { next: (cell, 0), outcome: Outcome::Outside, cost: self.costs.outside },
            CRAWL if rng.bernoulli(self.crawl_success) => self.advance(cell, self.costs.step),
            CRAWL => Transition { next: (cell, 0), outcome: Outcome::Running, cost: self.costs.step },
            PROBE => Transition { next: (cell, 1 + safe), outcome: Outcome::Running, cost: self.probe_cost },
            _ => panic!("chain has 5 actions, got {action}"),
        }
    }
}
