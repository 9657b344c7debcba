//! Robust Q-learning (the paper's §3.1): tabular, undiscounted Q-learning where every episode
//! draws θ from the learner's belief and an initial state from the model, so the greedy policy
//! minimises the expected cost over that belief.

use super::Prefix;
use super::certainty_equivalence::CertaintyEquivalence;
use super::policy::{Policy, PolicySource, greedy_actions};
use crate::grid;
use crate::lanes::Ordered;
use crate::model::{Driver, Model, Step, simulate};
use crate::record::{RecordExt, Recorder, Stage, Topic};
use crate::rng::Stream;
use crate::scenario::{GreedyOver, LastSolve, LearnMethod, LearnerSpec, Linear};
use rayon::prelude::*;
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

    /// argmin over the actions with at least one update in `s` (ties to the lowest index); the
    /// plain argmin where none has one.
    pub fn best_tried_action(&self, s: u32) -> u32 {
        let tried = |u: usize| self.updates[self.at(s, 0) + u] > 0;
        let row = &self.q[self.at(s, 0)..self.at(s, 0) + self.actions as usize];
        let mut best: Option<usize> = None;
        for (u, v) in row.iter().enumerate() {
            if tried(u) && best.is_none_or(|b| *v < row[b]) {
                best = Some(u);
            }
        }
        best.map_or_else(|| self.best_action(s), |u| u as u32)
    }

    /// min_u Q(s, u) over the actions with at least one update in `s`; `None` where none has one.
    pub fn min_tried_value(&self, s: u32) -> Option<f64> {
        let tried = self.updates[self.at(s, 0)..self.at(s, 0) + self.actions as usize].iter().any(|&n| n > 0);
        tried.then(|| self.value(s, self.best_tried_action(s)))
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
    /// `Some(k)` if `transition` never changes the Q values and `episode_end` changes them only
    /// after episodes k − 1, 2k − 1, …: the episodes of such a block all act on the same Q, so
    /// they may run in parallel, their transitions applied afterwards in episode order.
    fn frozen_blocks(&self) -> Option<u32> {
        None
    }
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
pub fn learn<M: Model>(
    model: &M,
    name: &str,
    spec: &LearnerSpec,
    seed: u64,
    rec: &mut (impl Recorder + Send),
    tick: Tick<'_>,
) -> LearnOutput {
    let (source, update): (PolicySource, Box<dyn Update>) = match &spec.method {
        LearnMethod::Q => (PolicySource::RobustQ, Box::new(TemporalDifference)),
        LearnMethod::Ce { resolve_every, max_sweeps, tolerance, last_solve } => (
            PolicySource::RobustCe,
            Box::new(CertaintyEquivalence::new(*resolve_every, *max_sweeps, *tolerance).with_last_solve(*last_solve)),
        ),
    };
    explore(model, Episodes { name, spec, seed, tick }, rec, source, update)
}

/// The actions the learned policy's argmin runs over: the spec's, or the tried ones after a last
/// re-solve that values only those.
fn greedy_over(spec: &LearnerSpec) -> GreedyOver {
    match spec.method {
        LearnMethod::Ce { last_solve: LastSolve::Tried, .. } => GreedyOver::Tried,
        _ => spec.greedy_over,
    }
}

/// What the episode loop needs to know besides the model.
struct Episodes<'a> {
    name: &'a str,
    spec: &'a LearnerSpec,
    seed: u64,
    tick: Tick<'a>,
}

/// ε-greedy on `q`: a uniform action with probability ε, else the greedy one.
fn choose(q: &QTable, epsilon: f64, s: u32, rng: &mut Stream) -> u32 {
    if rng.bernoulli(epsilon) { rng.below(q.actions) } else { q.best_action(s) }
}

/// A uniform action while the episode's random prefix lasts, then ε-greedy on `q`.
fn choose_after(prefix: &mut Prefix, q: &QTable, epsilon: f64, s: u32, rng: &mut Stream) -> u32 {
    if prefix.take() { rng.below(q.actions) } else { choose(q, epsilon, s, rng) }
}

/// Where an episode's transitions are logged.
struct EpisodeLog<'a, R: Recorder> {
    episode: u32,
    theta: f64,
    topic: &'a Topic,
    rec: &'a mut R,
}

impl<R: Recorder> EpisodeLog<'_, R> {
    fn transition<S: serde::Serialize>(&mut self, step: &Step<'_, S>) {
        self.rec.record_with(self.topic, || step.record(self.episode, self.theta));
    }
}

/// ε-greedy on the current Q, updating it after every transition (and logging it).
struct Explorer<'a, R: Recorder> {
    q: &'a mut QTable,
    update: &'a mut dyn Update,
    prefix: Prefix,
    epsilon: f64,
    alpha: f64,
    transitions: u64,
    log: EpisodeLog<'a, R>,
}

impl<M: Model, R: Recorder> Driver<M> for Explorer<'_, R> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, rng: &mut Stream) -> u32 {
        choose_after(&mut self.prefix, self.q, self.epsilon, s, rng)
    }

    fn after(&mut self, step: &Step<'_, M::State>) {
        self.update.transition(self.q, step.s, step.action, step.transition.cost, step.outcome, self.alpha);
        self.transitions += 1;
        self.log.transition(step);
    }
}

/// One transition as an update sees it: (s, u, cost, outcome).
type Seen = (u32, u32, f64, u32);

/// ε-greedy on a Q that stays fixed for the episode (a frozen block): keeps the transitions
/// for the update instead of applying them (and logs them).
struct FrozenExplorer<'a, R: Recorder> {
    q: &'a QTable,
    prefix: Prefix,
    epsilon: f64,
    seen: Vec<Seen>,
    log: EpisodeLog<'a, R>,
}

impl<M: Model, R: Recorder> Driver<M> for FrozenExplorer<'_, R> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, rng: &mut Stream) -> u32 {
        choose_after(&mut self.prefix, self.q, self.epsilon, s, rng)
    }

    fn after(&mut self, step: &Step<'_, M::State>) {
        self.seen.push((step.s, step.action, step.transition.cost, step.outcome));
        self.log.transition(step);
    }
}

/// The learners' episodes. Episode `k` uses its own stream (seed, "learn", name, k); θ from the
/// learner's belief, a start from the model, ε-greedy on the current Q. Plain Q-learning runs
/// them in order, because each reads the Q table the previous ones left; an update with frozen
/// blocks (certainty equivalence) runs each block's episodes in parallel by index and applies
/// their transitions in episode order, which is the sequential result bit for bit.
fn explore<M: Model>(
    model: &M,
    job: Episodes<'_>,
    rec: &mut (impl Recorder + Send),
    source: PolicySource,
    mut update: Box<dyn Update + '_>,
) -> LearnOutput {
    let Episodes { name, spec, seed, tick } = job;
    let mut q = QTable::new(model.num_states(), model.actions().len() as u32);
    let mut transitions = 0u64;
    let (transition_topic, episode_topic) = (Topic::transition(Stage::Learn, name), Topic::episode(Stage::Learn, name));
    let start = |episode: u32| {
        let mut rng = Stream::derive(seed, "learn", name, u64::from(episode));
        let theta = grid::sample(&spec.belief, &mut rng);
        let x = model.initial(spec.initial, theta, &mut rng);
        let prefix = Prefix::draw(spec.random_prefix, &mut rng);
        (rng, theta, x, prefix)
    };
    let block = update.frozen_blocks().unwrap_or(1).max(1);
    for first in (0..spec.episodes).step_by(block as usize) {
        let last = spec.episodes.min(first.saturating_add(block));
        if block == 1 {
            let episode = first;
            let (mut rng, theta, x, prefix) = start(episode);
            let mut explorer = Explorer {
                q: &mut q,
                update: update.as_mut(),
                prefix,
                epsilon: lerp(&spec.epsilon, episode, spec.episodes),
                alpha: lerp(&spec.alpha, episode, spec.episodes),
                transitions: 0,
                log: EpisodeLog { episode, theta, topic: &transition_topic, rec },
            };
            let ending = simulate(model, theta, x, prefix.length + spec.step_cap, &mut rng, &mut explorer);
            transitions += explorer.transitions;
            update.episode_end(&mut q, episode, episode + 1 == spec.episodes);
            tick(1);
            rec.record_with(&episode_topic, || ending.record(episode, theta));
            rec.boundary();
            continue;
        }
        let ordered = Ordered::new(rec, (last - first) as usize);
        let seen: Vec<Vec<Seen>> = (first..last)
            .into_par_iter()
            .map(|episode| {
                let mut lane = ordered.lane((episode - first) as usize);
                let (mut rng, theta, x, prefix) = start(episode);
                let mut explorer = FrozenExplorer {
                    q: &q,
                    prefix,
                    epsilon: lerp(&spec.epsilon, episode, spec.episodes),
                    seen: Vec::new(),
                    log: EpisodeLog { episode, theta, topic: &transition_topic, rec: &mut lane },
                };
                let ending = simulate(model, theta, x, prefix.length + spec.step_cap, &mut rng, &mut explorer);
                let seen = explorer.seen;
                tick(1);
                lane.record_with(&episode_topic, || ending.record(episode, theta));
                lane.boundary();
                seen
            })
            .collect();
        drop(ordered);
        for (episode, seen) in (first..last).zip(seen) {
            let alpha = lerp(&spec.alpha, episode, spec.episodes);
            transitions += seen.len() as u64;
            for (s, u, cost, outcome) in seen {
                update.transition(&mut q, s, u, cost, outcome, alpha);
            }
            update.episode_end(&mut q, episode, episode + 1 == spec.episodes);
        }
    }
    let policy = Policy { name: name.to_string(), source, actions: greedy_actions(&q, greedy_over(spec)) };
    LearnOutput { q, policy, transitions }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Tiger;
    use crate::record::{Buffer, Level};
    use crate::scenario::{Costs, Initial, Prior};

    /// Certainty equivalence without frozen blocks: the episode-by-episode loop.
    struct OneByOne(CertaintyEquivalence);

    impl Update for OneByOne {
        fn transition(&mut self, q: &mut QTable, s: u32, u: u32, cost: f64, outcome: u32, alpha: f64) {
            self.0.transition(q, s, u, cost, outcome, alpha);
        }
        fn episode_end(&mut self, q: &mut QTable, episode: u32, last: bool) {
            self.0.episode_end(q, episode, last);
        }
    }

    /// An untried action's Q = 0 wins the plain argmin; the tried argmin keeps to the actions with
    /// updates (ties to the lowest index), and falls back to the plain argmin where none has one.
    #[test]
    fn the_tried_argmin_skips_actions_the_learner_never_tried() {
        let mut q = QTable::new(3, 3);
        // s0: tried u1 (5) and u2 (3), u0 untried at 0. s1: all tried, u0 = u2 = 2. s2: none tried.
        for (s, u, v) in [(0, 1, 5.0), (0, 2, 3.0), (1, 0, 2.0), (1, 1, 4.0), (1, 2, 2.0)] {
            let i = q.at(s, u);
            q.q[i] = v;
            q.updates[i] = 1;
        }
        assert_eq!((q.best_action(0), q.best_tried_action(0)), (0, 2));
        assert_eq!((q.best_action(1), q.best_tried_action(1)), (0, 0));
        assert_eq!((q.best_action(2), q.best_tried_action(2)), (0, 0));
        assert_eq!(greedy_actions(&q, GreedyOver::Tried), vec![2, 0, 0]);
        assert_eq!(greedy_actions(&q, GreedyOver::All), vec![0, 0, 0]);
    }

    /// Frozen blocks run in parallel (1 and 3 threads) and give the episode-by-episode Q
    /// table, policy, transition count and every record, bit for bit (a block size that does
    /// not divide the episode count included), with and without a random prefix. Costs are not
    /// integers, so the order of the float sums shows.
    #[test]
    fn frozen_blocks_in_parallel_are_the_sequential_learner_bit_for_bit() {
        let model = Tiger::new(0.85, &Costs { step: 0.1, goal: -9.7, outside: 100.3 });
        let mut learned = Vec::new();
        for random_prefix in [0, 3] {
            let spec = LearnerSpec {
                belief: Prior::Uniform { low: 0.0, high: 1.0 },
                initial: Initial::Start,
                episodes: 1000,
                step_cap: 20,
                epsilon: Linear { start: 0.3, end: 0.05 },
                alpha: Linear { start: 0.1, end: 0.1 },
                method: LearnMethod::Ce { resolve_every: 64, max_sweeps: 50, tolerance: 1e-9, last_solve: LastSolve::Optimistic },
                greedy_over: GreedyOver::All,
                random_prefix,
            };
            let run = |make: &(dyn Fn() -> Box<dyn Update> + Sync), threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| {
                    let mut buffer = Buffer::new(Level::Full);
                    let job = Episodes { name: "ce", spec: &spec, seed: 11, tick: &|_| {} };
                    let out = explore(&model, job, &mut buffer, PolicySource::RobustCe, make());
                    (out, buffer.messages)
                })
            };
            let ce = || CertaintyEquivalence::new(64, 50, 1e-9);
            let (sequential, records) = run(&|| Box::new(OneByOne(ce())), 1);
            assert!(sequential.q.updates.iter().sum::<u32>() > 1000, "the learner saw transitions");
            for threads in [1, 3] {
                let (blocked, blocked_records) = run(&|| Box::new(ce()), threads);
                assert_eq!(blocked, sequential, "prefix {random_prefix}, {threads} threads");
                assert!(blocked_records == records, "prefix {random_prefix}, {threads} threads: the records differ");
            }
            learned.push(sequential);
        }
        assert_ne!(learned[0].q, learned[1].q, "a random prefix changes what the learner sees");
    }
}
