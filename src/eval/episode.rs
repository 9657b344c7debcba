//! The simulation standard, the same for every row of Table 1:
//! - episode k draws θ from the evaluation's θ stream (seed, "eval", "theta", k), shared by every
//!   row, then the start state; transition noise comes from (seed, "eval", row, k);
//! - a step: discretise the state, ask the controller, take one transition, add its cost, tell
//!   the controller the discrete outcome; the terminal check comes right after the transition;
//! - the episode ends at GOAL (success), OUTSIDE (left S), or after `step_cap` transitions
//!   without either (over); `steps` counts transitions taken.
//!
//! Every row sees the same θ in episode k, so the rows of one episode index run one after
//! another and share that θ's transitions ([`Taken`]): where two rows take the same action in
//! the same state (a tree and the policy it hands over to, before they part) the physics runs
//! once, with the same bits either way.

use super::tally::Tally;
use crate::grid;
use crate::lanes::Ordered;
use crate::learn::{Controller, Handover};
use crate::model::{Driver, Model, Outcome, Step, Taken, simulate_with};
use crate::record::{RecordExt, Recorder, Stage, Topic};
use crate::rng::Stream;
use crate::scenario::EvalSpec;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One evaluation episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    pub theta: f64,
    pub steps: u32,
    pub cost: f64,
    pub outcome: Outcome,
    /// A deployed tree's handover. A diagnostic, outside the row's digest (serde skips it), so
    /// a row hashes as it did before it was kept.
    #[serde(skip)]
    pub switch: Option<Switch>,
}

/// Where a deployed tree handed over in one episode, and what it expected from there on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Switch {
    pub policy: String,
    pub step: u32,
    /// The tree node (`None`: the history had left the tree).
    pub node: Option<u32>,
    /// The leaf rule's expected cost from the handover on (`None` for a rollout handoff).
    pub predicted: Option<f64>,
    /// The cost of the steps before the handover.
    pub spent: f64,
}

/// One row: every episode in index order, and the tally over them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalOutput {
    pub row: String,
    pub episodes: Vec<EpisodeResult>,
    pub tally: Tally,
    pub transitions: u64,
}

/// Episodes per parallel job: large enough to amortise, small enough to balance two cores.
const CHUNK: u32 = 64;

/// A row's controller on discrete states, with every step logged.
struct Play<'a, C, R> {
    ctl: &'a mut C,
    rec: &'a mut R,
    topic: &'a Topic,
    episode: u32,
    theta: f64,
    /// The cost before each step (entry t: steps 0..t), in step order.
    spent: Vec<f64>,
}

impl<M: Model, C: Controller, R: Recorder> Driver<M> for Play<'_, C, R> {
    fn act(&mut self, _model: &M, s: u32, _x: &M::State, _rng: &mut Stream) -> u32 {
        self.ctl.act(s)
    }
    fn after(&mut self, step: &Step<'_, M::State>) {
        self.ctl.observe(step.action, step.outcome);
        self.rec.record_with(self.topic, || step.record(self.episode, self.theta));
        let before = self.spent.last().copied().unwrap_or(0.0);
        self.spent.push(before + step.transition.cost);
    }
}

/// The topics of one row.
struct RowTopics {
    episode: Topic,
    transition: Topic,
}

/// Episode `k` of one row, its repeated transitions answered from `taken` (θ_k's transitions).
fn run_episode<M: Model, C: Controller>(
    model: &M,
    ctl: &mut C,
    topics: &RowTopics,
    job: &EvalJob<'_>,
    (k, taken): (u32, &mut Taken<M::State>),
    rec: &mut impl Recorder,
) -> EpisodeResult {
    let (row, spec, seed) = (topics.episode.name.as_str(), job.spec, job.seed);
    let mut theta_rng = Stream::derive(seed, "eval", "theta", u64::from(k));
    let theta = grid::sample(&spec.theta, &mut theta_rng);
    let mut rng = Stream::derive(seed, "eval", row, u64::from(k));
    let start = model.initial(spec.start, theta, &mut rng);
    ctl.begin();
    let (ending, spent) = {
        let mut play = Play { ctl: &mut *ctl, rec: &mut *rec, topic: &topics.transition, episode: k, theta, spent: vec![0.0] };
        (simulate_with(model, theta, start, spec.step_cap, &mut rng, &mut play, taken), play.spent)
    };
    let handover = ctl.handover();
    let switch = match &handover {
        Some(Handover::Switched { policy, step, node, predicted }) => {
            Some(Switch { policy: policy.clone(), step: *step, node: *node, predicted: *predicted, spent: spent[*step as usize] })
        }
        _ => None,
    };
    rec.record_with(&topics.episode, || {
        let mut record = ending.record(k, theta);
        match handover {
            Some(Handover::Switched { policy, step, node, predicted }) => {
                record.switched_to = Some(policy);
                record.switch_step = Some(step);
                record.switch_node = node;
                record.switch_predicted = predicted;
                record.switch_spent = switch.as_ref().map(|s| s.spent);
            }
            Some(Handover::Replanned { last, changes }) => {
                record.switched_to = Some(last);
                record.policy_changes = Some(changes);
            }
            None => {}
        }
        record
    });
    rec.boundary();
    EpisodeResult { theta, steps: ending.steps, cost: ending.cost, outcome: ending.outcome, switch }
}

/// The settings every row of one evaluation shares.
#[derive(Clone, Copy)]
pub struct EvalJob<'a> {
    pub spec: &'a EvalSpec,
    /// Edges of the per-θ bins.
    pub bins: &'a [f64],
    pub seed: u64,
    /// Called with the episodes done after each chunk.
    pub tick: crate::learn::Tick<'a>,
}

/// Episodes `range` of every row in `rows` (the range's start a multiple of 64, as a work
/// unit's is), in parallel jobs of 64 episode indices. A job runs episode k of each row in row
/// order, then episode k + 1: the rows of one index share θ_k's transitions. `controller(r)`
/// builds a fresh controller for row r (controllers hold per-episode state; `begin` resets it).
/// Results come back per row in index order; records are merged in job order, each job's
/// episode by episode and, within one, row by row.
pub fn evaluate_rows<M: Model, C: Controller, F: Fn(usize) -> C + Sync>(
    model: &M,
    rows: &[String],
    controller: F,
    job: &EvalJob<'_>,
    range: std::ops::Range<u32>,
    rec: &mut (dyn Recorder + Send),
) -> Vec<Vec<EpisodeResult>> {
    let (eval, tick) = (job, job.tick);
    let topics: Vec<RowTopics> = rows
        .iter()
        .map(|row| RowTopics { episode: Topic::episode(Stage::Eval, row), transition: Topic::transition(Stage::Eval, row) })
        .collect();
    let jobs = (range.end - range.start).div_ceil(CHUNK);
    let ordered = Ordered::new(rec, jobs as usize);
    let chunks: Vec<Vec<Vec<EpisodeResult>>> = (0..jobs)
        .into_par_iter()
        .map(|job| {
            let mut controllers: Vec<C> = (0..rows.len()).map(&controller).collect();
            let mut lane = ordered.lane(job as usize);
            let (start, end) = (range.start + job * CHUNK, (range.start + (job + 1) * CHUNK).min(range.end));
            let mut results: Vec<Vec<EpisodeResult>> = rows.iter().map(|_| Vec::with_capacity((end - start) as usize)).collect();
            for k in start..end {
                let mut taken = Taken::new();
                for ((ctl, topics), row) in controllers.iter_mut().zip(&topics).zip(&mut results) {
                    row.push(run_episode(model, ctl, topics, eval, (k, &mut taken), &mut lane));
                }
            }
            tick(u64::from(end - start) * rows.len() as u64);
            results
        })
        .collect();
    drop(ordered);
    let mut by_row: Vec<Vec<EpisodeResult>> = rows.iter().map(|_| Vec::with_capacity((range.end - range.start) as usize)).collect();
    for chunk in chunks {
        for (row, episodes) in by_row.iter_mut().zip(chunk) {
            row.extend(episodes);
        }
    }
    by_row
}

impl EvalOutput {
    /// Row `row` from every one of its episodes, in index order.
    pub fn of(row: &str, episodes: Vec<EpisodeResult>, bins: &[f64]) -> EvalOutput {
        let tally = Tally::new(&episodes, bins);
        let transitions = episodes.iter().map(|e| u64::from(e.steps)).sum();
        EvalOutput { row: row.to_string(), episodes, tally, transitions }
    }
}
