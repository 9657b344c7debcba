//! Spot checks: re-simulate logged transitions, each on its own from its logged input (the
//! previous transition's continuous state, θ and the action), and compare the next state,
//! the discrete outcome and the cost bit for bit. A fast check of a big file, for models whose
//! transitions draw no noise (the peg: physics is a pure function of θ, state and action).

use super::first_difference::first_difference;
use crate::error::{Error, Result};
use crate::log::RunLog;
use crate::model::{Model, WithModel, observe};
use crate::rng::Stream;
use serde_json::{Value, json};

/// What a spot check found.
#[derive(Clone, Debug, PartialEq)]
pub struct SpotReport {
    /// Logged transitions that have a logged input (t ≥ 1).
    pub candidates: usize,
    pub checked: usize,
    /// One line per transition that did not re-simulate to the logged result.
    pub mismatches: Vec<String>,
}

/// Re-simulates `n` transitions chosen by the stream (seed, "replay", "spot", 0).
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
        // (topic, index of the transition, index of its input) for every t ≥ 1 record.
        let mut candidates: Vec<(&str, usize)> = Vec::new();
        for (topic, records) in &self.log.topics {
            if !topic.ends_with("/transition") {
                continue;
            }
            for i in 1..records.len() {
                let (r, p) = (&records[i], &records[i - 1]);
                if r["t"].as_u64().is_some_and(|t| t >= 1)
                    && r["episode"] == p["episode"]
                    && p["t"].as_u64() == r["t"].as_u64().map(|t| t - 1)
                {
                    candidates.push((topic, i));
                }
            }
        }
        if candidates.is_empty() {
            return Err(Error::Usage("--spot: the run has no transition records (they are logged at --log full)".into()));
        }
        let mut rng = Stream::derive(self.seed, "replay", "spot", 0);
        let mut report = SpotReport { candidates: candidates.len(), checked: 0, mismatches: Vec::new() };
        for _ in 0..self.n.min(candidates.len()) {
            let (topic, i) = candidates[rng.below(candidates.len() as u32) as usize];
            let records = self.log.messages(topic);
            let (record, input) = (&records[i], &records[i - 1]);
            let bad = |what: &str| Error::Usage(format!("{topic} record {i}: bad `{what}`"));
            let x: M::State = serde_json::from_value(input["state"].clone()).map_err(|_| bad("state"))?;
            let theta = record["theta"].as_f64().ok_or_else(|| bad("theta"))?;
            let action = record["action"].as_u64().ok_or_else(|| bad("action"))? as u32;
            let tr = model.step(theta, &x, action, &mut Stream::derive(0, "replay", "unused", 0));
            let replayed = json!({
                "s": model.discretize(&x), "next": observe(model, &tr), "cost": tr.cost,
                "state": serde_json::to_value(&tr.next).expect("states serialise"),
            });
            let logged: Value = json!({ "s": record["s"], "next": record["next"], "cost": record["cost"], "state": record["state"] });
            if let Some((field, was, now)) = first_difference(&logged, &replayed) {
                let (episode, t) = (&record["episode"], &record["t"]);
                report.mismatches.push(format!("{topic} #{i} (episode {episode}, t {t}): {field}: logged {was}, re-simulated {now}"));
            }
            report.checked += 1;
        }
        Ok(report)
    }
}
