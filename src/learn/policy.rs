//! Stationary policies: one action per discrete state.

use super::robust_q::QTable;
use crate::grid::StateGrid;
use crate::model::{Describe, Driver, Model};
use crate::rng::Stream;
use crate::scenario::{BinRule, FixedPolicySpec, GreedyOver, StateGridSpec};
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

/// argmin_u Q(s, u) for every state, over all actions or over the tried ones; ties go to the
/// lowest action index.
pub fn greedy_actions(q: &QTable, over: GreedyOver) -> Vec<u32> {
    match over {
        GreedyOver::All => (0..q.states).map(|s| q.best_action(s)).collect(),
        GreedyOver::Tried => (0..q.states).map(|s| q.best_tried_action(s)).collect(),
    }
}

/// A hand-written policy, listed per state or compiled from its rules over the state grid; the
/// scenario check made sure every name is an action and every rule value an edge of its axis.
pub fn fixed_policy(model: &dyn Describe, name: &str, spec: &FixedPolicySpec, grid: Option<&StateGridSpec>) -> Policy {
    let index = |a: &str| model.actions().iter().position(|n| *n == a).expect("checked against the model") as u32;
    let actions = match &spec.otherwise {
        None => spec.actions.iter().map(|a| index(a)).collect(),
        Some(otherwise) => {
            let grid = grid.expect("checked: rules need a state grid");
            let rules: Vec<(u32, Vec<BinBound>)> = spec.rules.iter().map(|r| (index(&r.action), bin_bounds(grid, r))).collect();
            let shape = StateGrid::new(grid);
            (0..model.num_states())
                .map(|s| {
                    let bins = shape.decode(s);
                    rules.iter().find(|(_, bounds)| bounds.iter().all(|b| b.holds(&bins))).map_or_else(|| index(otherwise), |(a, _)| *a)
                })
                .collect()
        }
    };
    Policy { name: name.to_string(), source: PolicySource::Fixed, actions }
}

/// One condition of a rule, in bins: axis `axis`'s bin is at least `min` (above an edge) or at
/// most `max` (below one). Bin b of an axis holds readings in [edge b−1, edge b).
struct BinBound {
    axis: usize,
    min: u32,
    max: u32,
}

impl BinBound {
    fn holds(&self, bins: &[u32]) -> bool {
        (self.min..=self.max).contains(&bins[self.axis])
    }
}

fn bin_bounds(grid: &StateGridSpec, rule: &BinRule) -> Vec<BinBound> {
    let edge = |axis: &str, value: f64| {
        let a = grid.axes.iter().position(|x| x.name == axis).expect("checked: an axis of the grid");
        (a, grid.axes[a].edges.iter().position(|e| *e == value).expect("checked: an edge of the axis") as u32)
    };
    let above = rule.above.iter().map(|(axis, v)| edge(axis, *v)).map(|(axis, k)| BinBound { axis, min: k + 1, max: u32::MAX });
    let below = rule.below.iter().map(|(axis, v)| edge(axis, *v)).map(|(axis, k)| BinBound { axis, min: 0, max: k });
    above.chain(below).collect()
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
    /// A deployed tree handed over to `policy` at step `step`, at tree node `node` (`None`: the
    /// step before left the tree), where its leaf rule expected the rest to cost `predicted`
    /// (the posterior-weighted J of `policy` in the state there; `None` for a rollout handoff).
    Switched { policy: String, step: u32, node: Option<u32>, predicted: Option<f64> },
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

#[cfg(test)]
mod tests {
    use crate::scenario::{AxisSpec, BinRule, FixedPolicySpec, StateGridSpec};

    /// Twelve states and three actions: all `fixed_policy` asks of a model.
    struct Letters;

    impl crate::model::Describe for Letters {
        fn actions(&self) -> &[&'static str] {
            &["a", "b", "c"]
        }
        fn num_states(&self) -> u32 {
            12
        }
        fn state_label(&self, s: u32) -> String {
            format!("s{s}")
        }
    }

    /// A 3 × 4 grid (edges [0, 1] and [−1, 0, 1]); "a" where axis u is above 1 and axis v below
    /// −1, else "b" where v is above 0, else "c": every state's action follows from its bins.
    #[test]
    fn rules_compile_to_the_first_matching_action_per_state() {
        let grid = StateGridSpec {
            axes: vec![
                AxisSpec { name: "u".into(), edges: vec![0.0, 1.0], mirror: false },
                AxisSpec { name: "v".into(), edges: vec![-1.0, 0.0, 1.0], mirror: false },
            ],
        };
        let rule = |action: &str, above: &[(&str, f64)], below: &[(&str, f64)]| BinRule {
            action: action.into(),
            above: above.iter().map(|(a, v)| (a.to_string(), *v)).collect(),
            below: below.iter().map(|(a, v)| (a.to_string(), *v)).collect(),
        };
        let spec = FixedPolicySpec {
            actions: vec![],
            rules: vec![rule("a", &[("u", 1.0)], &[("v", -1.0)]), rule("b", &[("v", 0.0)], &[])],
            otherwise: Some("c".into()),
        };
        let policy = super::fixed_policy(&Letters, "r", &spec, Some(&grid));
        // Rows: u bins 0, 1, 2; columns: v bins 0..=3 (v bin 0 is below −1, bins 2 and 3 above 0).
        let expect = [[2, 2, 1, 1], [2, 2, 1, 1], [0, 2, 1, 1]];
        assert_eq!(policy.actions, expect.concat());
    }
}
