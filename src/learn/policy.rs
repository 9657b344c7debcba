//! Stationary policies: one action per discrete state.

use super::robust_q::QTable;
use crate::model::{Driver, Model};
use crate::rng::Stream;
use crate::scenario::FixedPolicySpec;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Where a policy came from (shown in reports).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PolicySource {
    /// Plain robust Q-learning.
    RobustQ,
    /// Robust certainty-equivalence Q-iteration.
    RobustCe,
    Fixed,
    Mirror {
        of: String,
    },
}

/// A stationary policy; also its log record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Policy {
    pub name: String,
    pub source: PolicySource,
    /// Action per non-terminal discrete state.
    pub actions: Vec<u32>,
}

impl Policy {
    pub fn act(&self, s: u32) -> u32 {
        self.actions[s as usize]
    }
}

/// argmin_u Q(s, u) for every state; ties go to the lowest action index.
pub fn greedy_actions(q: &QTable) -> Vec<u32> {
    (0..q.states).map(|s| q.best_action(s)).collect()
}

/// A hand-written policy; the scenario check made sure every name is an action.
pub fn fixed_policy<M: Model>(model: &M, name: &str, spec: &FixedPolicySpec) -> Policy {
    let actions =
        spec.actions.iter().map(|a| model.actions().iter().position(|n| n == a).expect("checked against the model") as u32).collect();
    Policy { name: name.to_string(), source: PolicySource::Fixed, actions }
}

/// The mirror image: in mirrored state s it does the mirror of what `of` does in mirror(s).
pub fn mirror_policy<M: Model>(model: &M, name: &str, of: &Policy) -> Policy {
    let actions = (0..model.num_states())
        .map(|s| {
            let ms = model.mirror_state(s).expect("checked: model has a mirror map");
            model.mirror_action(of.act(ms)).expect("checked: model has a mirror map")
        })
        .collect();
    Policy { name: name.to_string(), source: PolicySource::Mirror { of: of.name.clone() }, actions }
}

/// Anything that picks actions in an episode: stationary policies, deployed trees, replanners.
/// Evaluation drives every row through this one interface.
pub trait Controller {
    /// Called before the first step of each episode.
    fn begin(&mut self);
    /// The action in discrete state `s`.
    fn act(&mut self, s: u32) -> u32;
    /// What the last action led to (a discrete outcome, GOAL or OUTSIDE included).
    fn observe(&mut self, action: u32, outcome: u32);
    /// What the controller did about changing policy in this episode (for the log).
    fn handover(&self) -> Option<Handover> {
        None
    }
}

/// How a controller that can change policy ended an episode.
#[derive(Clone, Debug, PartialEq)]
pub enum Handover {
    /// A deployed tree handed over to `policy` at step `step`.
    Switched { policy: String, step: u32 },
    /// A replanner's last choice, and how many times its choice changed.
    Replanned { last: String, changes: u32 },
}

/// A stationary policy drives an episode by its table alone.
impl<M: Model> Driver<M> for &Policy {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, _rng: &mut Stream) -> u32 {
        Policy::act(self, s)
    }
}

impl Controller for &Policy {
    fn begin(&mut self) {}
    fn act(&mut self, s: u32) -> u32 {
        Policy::act(self, s)
    }
    fn observe(&mut self, _action: u32, _outcome: u32) {}
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn begin(&mut self) {
        (**self).begin()
    }
    fn act(&mut self, s: u32) -> u32 {
        (**self).act(s)
    }
    fn observe(&mut self, action: u32, outcome: u32) {
        (**self).observe(action, outcome)
    }
    fn handover(&self) -> Option<Handover> {
        (**self).handover()
    }
}
