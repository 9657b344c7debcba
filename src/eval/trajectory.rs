//! One episode's full state sequence, for drawings. The episode runs through the one loop
//! ([`simulate`]); the driver is either a `Controller` on discrete states (any Table 1 row) or a
//! closure on the continuous state (reference controllers that read forces directly).

use crate::learn::Controller;
use crate::model::{Driver, Model, Outcome, Step, simulate};
use crate::rng::Stream;

/// A closure on the continuous state.
pub struct OnState<F>(pub F);

impl<M: Model, F: FnMut(&M::State) -> u32> Driver<M> for OnState<F> {
    fn act(&mut self, _model: &M, _s: u32, x: &M::State, _rng: &mut Stream) -> u32 {
        (self.0)(x)
    }
}

/// A controller on the discrete state.
pub struct OnDiscrete<C>(pub C);

impl<M: Model, C: Controller> Driver<M> for OnDiscrete<C> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, _rng: &mut Stream) -> u32 {
        self.0.act(s)
    }
    fn after(&mut self, step: &Step<'_, M::State>) {
        self.0.observe(step.action, step.outcome);
    }
}

/// Keeps every state the inner driver's episode visits.
struct Keep<'a, M: Model, D> {
    inner: &'a mut D,
    states: Vec<M::State>,
}

impl<M: Model, D: Driver<M>> Driver<M> for Keep<'_, M, D> {
    fn act(&mut self, model: &M, s: u32, x: &M::State, rng: &mut Stream) -> u32 {
        self.inner.act(model, s, x, rng)
    }
    fn after(&mut self, step: &Step<'_, M::State>) {
        self.inner.after(step);
        self.states.push(step.transition.next.clone());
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
    let mut keep = Keep { inner: driver, states: vec![start.clone()] };
    let ending = simulate(model, theta, start.clone(), step_cap, rng, &mut keep);
    (keep.states, ending.outcome)
}
