//! Robust Q-learning (the paper's §3.1): tabular, undiscounted Q-learning where every episode
//! draws θ from the learner's belief and an initial state from the model, so the greedy policy
//! minimises the expected cost over that belief.

use super::certainty_equivalence::CertaintyEquivalence;
use super::policy::{Policy, PolicySource, greedy_actions};
use crate::grid;
use crate::model::{Driver, Model, Step, simulate};
use crate::record::{RecordExt, Recorder, Stage, Topic};
use crate::rng::Stream;
use crate::scenario::{LearnMethod, LearnerSpec, Linear};
use serde::{Deserialize, Serialize};

/// Q(s, u) and the number of updates behind each entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QTable {
    pub states: u32,
    pub actions: u32,
    pub q: Vec<f64>,
    pub updates: Vec<u32>,
}

impl QTable {
    /// All zeros: optimistic for positive costs, so unexplored actions get tried.
    pub fn new(states: u32, actions: u32) -> QTable {
        let n = (states * actions) as usize;
        QTable { states, actions, q: vec![0.0; n], updates: vec![0; n] }
    }

    pub(crate) fn at(&self, s: u32, u: u32) -> usize {
        (s * self.actions + u) as usize
    }

    pub fn value(&self, s: u32, u: u32) -> f64 {
        self.q[self.at(s, u)]
    }

    /// argmin_u Q(s, u), lowest index on ties.
    pub fn best_action(&self, s: u32) -> u32 {
        let row = &self.q[self.at(s, 0)..self.at(s, 0) + self.actions as usize];
        let mut best = 0;
        for (u, v) in row.iter().enumerate() {
            if *v < row[best] {
                best = u;
            }
        }
        best as u32
    }

    pub fn min_value(&self, s: u32) -> f64 {
        self.value(s, self.best_action(s))
    }
}

/// What a learner produces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnOutput {
    pub q: QTable,
    pub policy: Policy,
    /// Transitions simulated (for timings).
    pub transitions: u64,
}

fn lerp(schedule: &Linear, episode: u32, episodes: u32) -> f64 {
    let f = if episodes > 1 { f64::from(episode) / f64::from(episodes - 1) } else { 0.0 };
    schedule.start + (schedule.end - schedule.start) * f
}

/// How experience changes Q: one TD update per transition (plain Q-learning) or a model
/// re-solved at episode boundaries (certainty equivalence, `certainty_equivalence.rs`).
pub trait Update {
    /// One transition s —u→ outcome with its cost (outcomes ≥ `q.states` are terminal);
    /// `alpha` is the episode's learning rate.
    fn transition(&mut self, q: &mut QTable, s: u32, u: u32, cost: f64, outcome: u32, alpha: f64);
    /// After episode `episode` (`last` for the final one).
    fn episode_end(&mut self, _q: &mut QTable, _episode: u32, _last: bool) {}
}

/// Plain robust Q-learning: Q(s,u) += α (cost + min_u' Q(s',u') − Q(s,u)), no bootstrap past a
/// terminal outcome.
pub struct TemporalDifference;

impl Update for TemporalDifference {
    fn transition(&mut self, q: &mut QTable, s: u32, u: u32, cost: f64, outcome: u32, alpha: f64) {
        let target = cost + if outcome < q.states { q.min_value(outcome) } else { 0.0 };
        let i = q.at(s, u);
        q.q[i] += alpha * (target - q.q[i]);
        q.updates[i] += 1;
    }
}

/// Progress callback: called with a number of units done (episodes, simulations, cells).
pub type Tick<'a> = &'a (dyn Fn(u64) + Sync);

/// Runs the learner `name`: plain Q-learning or certainty equivalence, per its `method`.
/// `tick(1)` after every episode.
pub fn learn<M: Model>(model: &M, name: &str, spec: &LearnerSpec, seed: u64, rec: &mut impl Recorder, tick: Tick<'_>) -> LearnOutput {
    let (source, update): (PolicySource, Box<dyn Update>) = match &spec.method {
        LearnMethod::Q => (PolicySource::RobustQ, Box::new(TemporalDifference)),
        LearnMethod::Ce { resolve_every, max_sweeps, tolerance } => {
            (PolicySource::RobustCe, Box::new(CertaintyEquivalence::new(*resolve_every, *max_sweeps, *tolerance)))
        }
    };
    explore(model, Episodes { name, spec, seed, tick }, rec, source, update)
}

/// What the episode loop needs to know besides the model.
struct Episodes<'a> {
    name: &'a str,
    spec: &'a LearnerSpec,
    seed: u64,
    tick: Tick<'a>,
}

/// ε-greedy on the current Q, updating it after every transition (and logging it).
struct Explorer<'a, R: Recorder> {
    q: &'a mut QTable,
    update: &'a mut dyn Update,
    epsilon: f64,
    alpha: f64,
    episode: u32,
    theta: f64,
    transitions: u64,
    topic: &'a Topic,
    rec: &'a mut R,
}

impl<M: Model, R: Recorder> Driver<M> for Explorer<'_, R> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, rng: &mut Stream) -> u32 {
        if rng.bernoulli(self.epsilon) { rng.below(self.q.actions) } else { self.q.best_action(s) }
    }

    fn after(&mut self, step: &Step<'_, M::State>) {
        self.update.transition(self.q, step.s, step.action, step.transition.cost, step.outcome, self.alpha);
        self.transitions += 1;
        self.rec.record_with(self.topic, || step.record(self.episode, self.theta));
    }
}

/// The learners' episodes. Episode `k` uses its own stream (seed, "learn", name, k); θ from the
/// learner's belief, a start from the model, ε-greedy on the current Q. The episodes run in
/// order because each reads the Q table the previous ones left.
fn explore<M: Model>(
    model: &M,
    job: Episodes<'_>,
    rec: &mut impl Recorder,
    source: PolicySource,
    mut update: Box<dyn Update + '_>,
) -> LearnOutput {
    let Episodes { name, spec, seed, tick } = job;
    let mut q = QTable::new(model.num_states(), model.actions().len() as u32);
    let mut transitions = 0u64;
    let (transition_topic, episode_topic) = (Topic::transition(Stage::Learn, name), Topic::episode(Stage::Learn, name));
    for episode in 0..spec.episodes {
        let mut rng = Stream::derive(seed, "learn", name, u64::from(episode));
        let theta = grid::sample(&spec.belief, &mut rng);
        let start = model.initial(spec.initial, theta, &mut rng);
        let mut explorer = Explorer {
            q: &mut q,
            update: update.as_mut(),
            epsilon: lerp(&spec.epsilon, episode, spec.episodes),
            alpha: lerp(&spec.alpha, episode, spec.episodes),
            episode,
            theta,
            transitions: 0,
            topic: &transition_topic,
            rec,
        };
        let ending = simulate(model, theta, start, spec.step_cap, &mut rng, &mut explorer);
        transitions += explorer.transitions;
        update.episode_end(&mut q, episode, episode + 1 == spec.episodes);
        tick(1);
        rec.record_with(&episode_topic, || ending.record(episode, theta));
        rec.boundary();
    }
    let policy = Policy { name: name.to_string(), source, actions: greedy_actions(&q) };
    LearnOutput { q, policy, transitions }
}
