//! Spot checks: re-simulate logged transitions, each on its own from its logged input (the
//! previous transition's continuous state, θ and the action), and compare the next state,
//! the discrete outcome and the cost bit for bit. A fast check of a big file, for models whose
//! transitions draw no noise (the peg: physics is a pure function of θ, state and action).

use super::first_difference::first_difference;
use crate::error::{Error, Result};
use crate::log::RunLog;
use crate::model::{Model, WithModel, observe};
use crate::record::{Kind, Topic, TransitionRecord};
use crate::rng::Stream;
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// What a spot check found.
#[derive(Clone, Debug, PartialEq)]
pub struct SpotReport {
    /// Logged transitions that have a logged input (t ≥ 1).
    pub candidates: usize,
    pub checked: usize,
    /// One line per transition that did not re-simulate to the logged result.
    pub mismatches: Vec<String>,
}

/// Re-simulates `n` distinct transitions (all of them if there are fewer) chosen by the stream
/// (seed, "replay", "spot", 0).
pub fn spot_check(log: &RunLog, n: usize, seed: u64) -> Result<SpotReport> {
    let scenario = log.scenario()?;
    crate::model::with_model(&scenario, Spot { log, n, seed })
}

struct Spot<'a> {
    log: &'a RunLog,
    n: usize,
    seed: u64,
}

impl WithModel for Spot<'_> {
    type Output = Result<SpotReport>;
    fn call<M: Model>(self, model: &M) -> Result<SpotReport> {
        if model.draws_noise() {
            return Err(Error::Usage(
                "--spot: this model's transitions draw noise from the episode's stream, so a transition cannot be re-simulated from its logged input alone; run a full `tenon replay`".into(),
            ));
        }
        // Every transition with its input (the same episode's previous transition): t ≥ 1.
        let mut candidates: Vec<(&Topic, usize)> = Vec::new();
        let mut logged: BTreeMap<&Topic, Vec<TransitionRecord>> = BTreeMap::new();
        for topic in self.log.topics().filter(|t| t.kind == Kind::Transition) {
            let records: Vec<TransitionRecord> = self.log.records(topic)?;
            for i in 1..records.len() {
                let (r, p) = (&records[i], &records[i - 1]);
                if r.t >= 1 && r.episode == p.episode && p.t + 1 == r.t {
                    candidates.push((topic, i));
                }
            }
            logged.insert(topic, records);
        }
        if candidates.is_empty() {
            return Err(Error::Usage("--spot: the run has no transition records (they are logged at --log full)".into()));
        }
        let mut rng = Stream::derive(self.seed, "replay", "spot", 0);
        let mut report = SpotReport { candidates: candidates.len(), checked: 0, mismatches: Vec::new() };
        // N distinct transitions: the first N of a seeded partial Fisher-Yates shuffle.
        for k in 0..self.n.min(candidates.len()) {
            let pick = k + rng.below((candidates.len() - k) as u32) as usize;
            candidates.swap(k, pick);
            let (topic, i) = candidates[k];
            let (record, input) = (&logged[topic][i], &logged[topic][i - 1]);
            let x: M::State = serde_json::from_value(input.state.clone())
                .map_err(|e| Error::Usage(format!("{} record {}: bad `state`: {e}", topic.path(), i - 1)))?;
            let tr = model.step(record.theta, &x, record.action, &mut Stream::derive(0, "replay", "unused", 0));
            let replayed = json!({
                "s": model.discretize(&x), "next": observe(model, &tr), "cost": tr.cost,
                "state": serde_json::to_value(&tr.next).expect("states serialise"),
            });
            let was: Value = json!({ "s": record.s, "next": record.next, "cost": record.cost, "state": record.state });
            if let Some((field, was, now)) = first_difference(&was, &replayed) {
                report.mismatches.push(format!(
                    "{} #{i} (episode {}, t {}): {field}: logged {was}, re-simulated {now}",
                    topic.path(),
                    record.episode,
                    record.t
                ));
            }
            report.checked += 1;
        }
        Ok(report)
    }
}
