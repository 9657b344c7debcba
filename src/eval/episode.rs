//! The simulation standard, the same for every row of Table 1:
//! - episode k draws θ from the evaluation's θ stream (seed, "eval", "theta", k), shared by every
//!   row, then the start state; transition noise comes from (seed, "eval", row, k);
//! - a step: discretise the state, ask the controller, take one transition, add its cost, tell
//!   the controller the discrete outcome; the terminal check comes right after the transition;
//! - the episode ends at GOAL (success), OUTSIDE (left S), or after `step_cap` transitions
//!   without either (over); `steps` counts transitions taken.

use super::tally::Tally;
use crate::grid;
use crate::learn::Controller;
use crate::model::{Model, Outcome, observe};
use crate::record::{EpisodeRecord, Level, Ordered, Record, Recorder, TransitionRecord};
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

fn run_episode<M: Model, C: Controller>(
    model: &M,
    ctl: &mut C,
    row: &str,
    spec: &EvalSpec,
    seed: u64,
    k: u32,
    rec: &mut impl Recorder,
) -> EpisodeResult {
    let mut theta_rng = Stream::derive(seed, "eval", "theta", u64::from(k));
    let theta = grid::sample(&spec.theta, &mut theta_rng);
    let mut rng = Stream::derive(seed, "eval", row, u64::from(k));
    let mut x = model.initial(spec.start, theta, &mut rng);
    ctl.begin();
    let (mut cost, mut steps, mut outcome) = (0.0, 0, Outcome::Running);
    for t in 0..spec.step_cap {
        let s = model.discretize(&x);
        let u = ctl.act(s);
        let tr = model.step(theta, &x, u, &mut rng);
        let o = observe(model, &tr);
        ctl.observe(u, o);
        cost += tr.cost;
        steps = t + 1;
        outcome = tr.outcome;
        if rec.wants(Level::Full) {
            let state = serde_json::to_value(&tr.next).unwrap_or_default();
            rec.push(
                &format!("/eval/{row}/transition"),
                Record::Transition(TransitionRecord { episode: k, t, theta, s, action: u, next: o, cost: tr.cost, state }),
            );
        }
        if tr.outcome != Outcome::Running {
            break;
        }
        x = tr.next;
    }
    if rec.wants(Level::Episodes) {
        let switch = ctl.switched();
        rec.push(
            &format!("/eval/{row}/episode"),
            Record::Episode(EpisodeRecord {
                episode: k,
                theta,
                steps,
                cost,
                outcome: outcome.name().to_string(),
                switched_to: switch.as_ref().map(|s| s.0.clone()),
                switch_step: switch.map(|s| s.1),
            }),
        );
    }
    rec.boundary();
    EpisodeResult { theta, steps, cost, outcome }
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

/// Evaluates one row. `controller` builds a fresh controller per job (controllers hold
/// per-episode state; `begin` resets it). Jobs are index ranges; results and records are merged
/// in index order.
pub fn evaluate<M: Model, C: Controller, F: Fn() -> C + Sync>(
    model: &M,
    row: &str,
    controller: F,
    job: &EvalJob<'_>,
    rec: &mut (dyn Recorder + Send),
) -> EvalOutput {
    let EvalJob { spec, bins, seed, tick } = *job;
    let jobs = spec.episodes.div_ceil(CHUNK);
    let ordered = Ordered::new(rec, jobs as usize);
    let chunks: Vec<Vec<EpisodeResult>> = (0..jobs)
        .into_par_iter()
        .map(|job| {
            let mut ctl = controller();
            let mut lane = ordered.lane(job as usize);
            let end = ((job + 1) * CHUNK).min(spec.episodes);
            let results = (job * CHUNK..end).map(|k| run_episode(model, &mut ctl, row, spec, seed, k, &mut lane)).collect();
            tick(u64::from(end - job * CHUNK));
            results
        })
        .collect();
    drop(ordered);
    let episodes: Vec<EpisodeResult> = chunks.into_iter().flatten().collect();
    let tally = Tally::new(&episodes, bins);
    let transitions = episodes.iter().map(|e| u64::from(e.steps)).sum();
    EvalOutput { row: row.to_string(), episodes, tally, transitions }
}
