//! One episode's full state sequence, for drawings and spot checks. Same simulation standard as
//! `episode.rs`. The driver is either a `Controller` on discrete states (any Table 1 row) or a
//! closure on the continuous state (reference controllers that read forces directly).

use crate::learn::Controller;
use crate::model::{Model, Outcome, observe};
use crate::rng::Stream;

/// Picks actions in a trajectory.
pub trait Driver<M: Model> {
    fn action(&mut self, model: &M, x: &M::State) -> u32;
    fn observed(&mut self, _action: u32, _outcome: u32) {}
}

/// A closure on the continuous state.
pub struct OnState<F>(pub F);

impl<M: Model, F: FnMut(&M::State) -> u32> Driver<M> for OnState<F> {
    fn action(&mut self, _model: &M, x: &M::State) -> u32 {
        (self.0)(x)
    }
}

/// A controller on the discrete state.
pub struct OnDiscrete<C>(pub C);

impl<M: Model, C: Controller> Driver<M> for OnDiscrete<C> {
    fn action(&mut self, model: &M, x: &M::State) -> u32 {
        self.0.act(model.discretize(x))
    }
    fn observed(&mut self, action: u32, outcome: u32) {
        self.0.observe(action, outcome);
    }
}

/// The states visited from `start` under θ (start included) and how the episode ended.
pub fn trajectory<M: Model>(
    model: &M,
    theta: f64,
    start: &M::State,
    step_cap: u32,
    rng: &mut Stream,
    driver: &mut impl Driver<M>,
) -> (Vec<M::State>, Outcome) {
    let mut states = vec![start.clone()];
    let mut x = start.clone();
    for _ in 0..step_cap {
        let u = driver.action(model, &x);
        let tr = model.step(theta, &x, u, rng);
        driver.observed(u, observe(model, &tr));
        states.push(tr.next.clone());
        if tr.outcome != Outcome::Running {
            return (states, tr.outcome);
        }
        x = tr.next;
    }
    (states, Outcome::Running)
}
