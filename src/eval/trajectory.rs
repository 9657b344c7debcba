//! One episode's full state sequence, for drawings and spot checks. Same simulation standard as
//! `episode.rs`; the policy sees the continuous state, so reference controllers that read
//! forces directly can be drawn too.

use crate::model::{Model, Outcome};
use crate::rng::Stream;

/// The states visited from `start` under θ (start included) and how the episode ended.
pub fn trajectory<M: Model>(
    model: &M,
    theta: f64,
    start: &M::State,
    step_cap: u32,
    rng: &mut Stream,
    mut policy: impl FnMut(&M::State) -> u32,
) -> (Vec<M::State>, Outcome) {
    let mut states = vec![start.clone()];
    let mut x = start.clone();
    for _ in 0..step_cap {
        let tr = model.step(theta, &x, policy(&x), rng);
        states.push(tr.next.clone());
        if tr.outcome != Outcome::Running {
            return (states, tr.outcome);
        }
        x = tr.next;
    }
    (states, Outcome::Running)
}
