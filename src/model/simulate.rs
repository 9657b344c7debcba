//! The one episode loop (the simulation standard): from a start state under θ, for at most
//! `step_cap` transitions, discretise the state, let the driver pick an action, take the
//! transition, add its cost, show the driver the step; the terminal check follows the
//! transition. Learning, J tables, rollouts, evaluation and drawings all run episodes through
//! [`simulate`] and differ only in their [`Driver`].

use super::{ExactKey, Model, Outcome, Transition, observe};
use crate::rng::Stream;
use std::collections::BTreeMap;

/// One step of an episode, as the loop shows it to its driver.
pub struct Step<'a, S> {
    /// Transitions taken before this one.
    pub t: u32,
    /// The discrete state the action was chosen in.
    pub s: u32,
    pub action: u32,
    pub transition: &'a Transition<S>,
    /// The discrete outcome: the next discrete state, GOAL or OUTSIDE (see [`observe`]).
    pub outcome: u32,
}

/// Picks the actions of an episode and sees each step.
pub trait Driver<M: Model> {
    /// The action in discrete state `s` (continuous state `x`); may draw from the episode's stream.
    fn act(&mut self, model: &M, s: u32, x: &M::State, rng: &mut Stream) -> u32;
    /// Called after every transition, before the terminal check.
    fn after(&mut self, _step: &Step<'_, M::State>) {}
}

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ending {
    /// Sum of the transitions' costs, in step order.
    pub cost: f64,
    /// Transitions taken.
    pub steps: u32,
    /// GOAL, OUTSIDE, or `Running` when the step cap ended it (over).
    pub outcome: Outcome,
}

/// Runs one episode from `start` under θ; every draw (the driver's and the model's) comes from
/// `rng`, in step order.
pub fn simulate<M: Model>(model: &M, theta: f64, start: M::State, step_cap: u32, rng: &mut Stream, driver: &mut impl Driver<M>) -> Ending {
    simulate_with(model, theta, start, step_cap, rng, driver, &mut Taken::new())
}

/// [`simulate`], answering repeated transitions from `taken`, which holds transitions taken
/// under this same θ (by this episode, or by other episodes that ran under it: the evaluation's
/// rows of one episode index) and gains this episode's.
pub fn simulate_with<M: Model>(
    model: &M,
    theta: f64,
    start: M::State,
    step_cap: u32,
    rng: &mut Stream,
    driver: &mut impl Driver<M>,
    taken: &mut Taken<M::State>,
) -> Ending {
    let mut x = start;
    let mut cost = 0.0;
    for t in 0..step_cap {
        let s = model.discretize(&x);
        let action = driver.act(model, s, &x, rng);
        let transition = taken.transition(model, theta, &x, action, rng);
        let outcome = observe(model, &transition);
        cost += transition.cost;
        driver.after(&Step { t, s, action, transition: &transition, outcome });
        if transition.outcome != Outcome::Running {
            return Ending { cost, steps: t + 1, outcome: transition.outcome };
        }
        x = transition.next;
    }
    Ending { cost, steps: step_cap, outcome: Outcome::Running }
}

/// Transitions taken under one θ, by [`Model::exact_key`]. A model gives a key only when a
/// transition reads nothing but (θ, the key's bits) and draws nothing, so a repeated key is
/// answered with the same bits the model would compute: the driver, the stream and the log see
/// exactly what they would have seen. It lives as long as its caller keeps it (one episode, or
/// the evaluation's rows of one episode index) and is never shared between threads or θ values.
pub struct Taken<S> {
    transitions: BTreeMap<ExactKey, Transition<S>>,
}

impl<S: Clone> Taken<S> {
    /// Nothing taken yet.
    pub fn new() -> Taken<S> {
        Taken { transitions: BTreeMap::new() }
    }

    fn transition<M: Model<State = S>>(&mut self, model: &M, theta: f64, x: &S, action: u32, rng: &mut Stream) -> Transition<S> {
        let Some(key) = model.exact_key(x, action) else {
            return model.step(theta, x, action, rng);
        };
        if let Some(seen) = self.transitions.get(&key) {
            model.note_repeat();
            return seen.clone();
        }
        let fresh = model.step(theta, x, action, rng);
        self.transitions.insert(key, fresh.clone());
        fresh
    }
}

impl<S: Clone> Default for Taken<S> {
    fn default() -> Taken<S> {
        Taken::new()
    }
}

impl<S: serde::Serialize> Step<'_, S> {
    /// The step's log record in episode `episode` under θ.
    pub fn record(&self, episode: u32, theta: f64) -> crate::record::TransitionRecord {
        crate::record::TransitionRecord {
            episode,
            t: self.t,
            theta,
            s: self.s,
            action: self.action,
            next: self.outcome,
            cost: self.transition.cost,
            state: serde_json::to_value(&self.transition.next).unwrap_or_default(),
        }
    }
}

impl Ending {
    /// The episode's log record (no handover).
    pub fn record(&self, episode: u32, theta: f64) -> crate::record::EpisodeRecord {
        crate::record::EpisodeRecord {
            episode,
            theta,
            steps: self.steps,
            cost: self.cost,
            outcome: self.outcome.name().to_string(),
            switched_to: None,
            switch_step: None,
            switch_node: None,
            switch_predicted: None,
            switch_spent: None,
            policy_changes: None,
        }
    }
}
