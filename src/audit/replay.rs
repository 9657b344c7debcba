//! Replay: re-run a logged run from the scenario and seed in its own metadata, at its log level,
//! and compare every record the pipeline pushes with the logged one at the same position. The
//! log's order is the pipeline's push order, so position i of the replay must equal message i
//! of the file.

use super::first_difference::first_difference;
use crate::error::{Error, Result};
use crate::log::{Logged, REUSED_FROM, RunLog};
use crate::pipeline::Progress;
use crate::record::{Kind, Level, Message, Recorder, Stage, Topic};
use serde_json::Value;

/// The first record where the replay and the log disagree.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Position in the file's message order.
    pub index: usize,
    /// Byte offset of the logged message (`None` if the replay produced more than the log has).
    pub offset: Option<u64>,
    pub stage: String,
    pub topic: String,
    /// Position among the messages of `topic`.
    pub topic_index: usize,
    pub field: String,
    pub logged: Value,
    pub replayed: Value,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Messages in the file (its own closing summary excluded).
    pub logged: usize,
    /// Messages compared and equal before the first divergence (or all of them).
    pub matched: usize,
    /// Stage digests (`/digest` records) that matched.
    pub digests_matched: Vec<String>,
    pub divergence: Option<Divergence>,
    /// For a file that holds only part of a run: why; the replay checked everything it holds.
    pub incomplete: Option<String>,
}

/// The name of the stage that writes `message` (a digest's stage is the one it digests; the
/// scenario's and the run's own digests and summary belong to `run`).
fn stage_name(topic: &Topic, value: &Value) -> &'static str {
    let stage = match topic.kind {
        Kind::Digest => value.get("stage").and_then(Value::as_str).and_then(Stage::of_digest),
        _ => topic.stage,
    };
    stage.map_or("run", Stage::name)
}

/// Whether `logged` was written by `stage`.
pub(super) fn written_by(logged: &Logged, stage: Stage) -> bool {
    stage_name(&logged.topic, &logged.value) == stage.name()
}

/// The recorder of a replay: compares each pushed record with the log's next message.
struct Comparer<'a> {
    expected: Vec<&'a Logged>,
    level: Level,
    next: usize,
    per_topic: std::collections::BTreeMap<Topic, usize>,
    complete: bool,
    divergence: Option<Divergence>,
    digests_matched: Vec<String>,
}

impl<'a> Comparer<'a> {
    /// Compares against `expected` (a selection of `log`'s messages, in file order).
    fn new(expected: Vec<&'a Logged>, level: Level, log: &RunLog) -> Comparer<'a> {
        let complete = log.incomplete().is_none();
        Comparer { expected, level, next: 0, per_topic: Default::default(), complete, divergence: None, digests_matched: Vec::new() }
    }
}

impl Recorder for Comparer<'_> {
    fn wants(&self, level: Level) -> bool {
        level <= self.level
    }

    fn push(&mut self, message: Message) {
        let index = self.next;
        self.next += 1;
        let topic = &message.topic;
        let topic_index = {
            let n = self.per_topic.entry(topic.clone()).or_insert(0);
            *n += 1;
            *n - 1
        };
        if self.divergence.is_some() {
            return;
        }
        let replayed: Value = serde_json::from_slice(&message.json).expect("records are JSON");
        let Some(logged) = self.expected.get(index) else {
            if self.complete {
                self.divergence = Some(Divergence {
                    index,
                    offset: None,
                    stage: stage_name(topic, &replayed).into(),
                    topic: topic.path(),
                    topic_index,
                    field: "(record)".into(),
                    logged: Value::String("nothing: the log ends here".into()),
                    replayed,
                });
            }
            return;
        };
        let found = if logged.topic != *topic {
            Some(("(channel)".to_string(), Value::String(logged.topic.path()), Value::String(topic.path())))
        } else {
            first_difference(&logged.value, &replayed)
        };
        match found {
            Some((field, was, now)) => {
                self.divergence = Some(Divergence {
                    index,
                    offset: Some(logged.offset),
                    stage: stage_name(&logged.topic, &logged.value).into(),
                    topic: logged.topic.path(),
                    topic_index,
                    field,
                    logged: was,
                    replayed: now,
                })
            }
            None if topic.kind == Kind::Digest => {
                self.digests_matched.push(replayed["stage"].as_str().unwrap_or_default().to_string());
            }
            None => {}
        }
    }
}

/// Re-runs `log`'s scenario and compares. The whole pipeline runs even past a divergence (the
/// stages cannot stop midway), so a replay takes as long as the run did.
pub fn replay(log: &RunLog, progress: &dyn Progress) -> Result<ReplayReport> {
    let scenario = log.scenario()?;
    let level = log.level()?;
    let logged_digest = log.metadata.get("scenario_digest").cloned().unwrap_or_default();
    if scenario.digest() != logged_digest {
        return Err(Error::Divergence(format!(
            "the logged scenario text digests to {}, but the run recorded {logged_digest}: this tenon resolves scenarios differently",
            scenario.digest()
        )));
    }
    let expected: Vec<&Logged> = log.sequence.iter().filter(|m| m.topic.kind != Kind::RunSummary).collect();
    let mut comparer = Comparer::new(expected, level, log);
    if log.metadata.contains_key(REUSED_FROM) {
        // A run made with `--reuse` holds its upstream records: replay its trees and
        // evaluation on them, as it was made.
        let upstream = super::upstream(log, "(the run itself)", &scenario, Stage::Tree)?;
        crate::run_scenario_reusing(&scenario, upstream, &mut comparer, progress);
    } else {
        crate::run_scenario(&scenario, &mut comparer, progress);
    }
    Ok(finish(comparer, log))
}

/// Replays one stage from its logged inputs: the policies, J tables and trees the log holds
/// stand in for the stages before it, and only that stage's records are compared. `learn`
/// needs no inputs; `jtables` needs the learners' Q tables (for the `q` fallback), which the log
/// does not hold, so it is refused unless the scenario uses the `cap` or `improper` fallback.
pub fn replay_stage(log: &RunLog, stage: Stage, progress: &dyn Progress) -> Result<ReplayReport> {
    let scenario = log.scenario()?;
    let level = log.level()?;
    if stage == Stage::Jtable && scenario.jtables.fallback == crate::scenario::Fallback::Q {
        return Err(Error::Usage(
            "--stage jtables: the J tables' fallback reads the learners' Q tables, which the log does not hold; replay the whole run"
                .into(),
        ));
    }
    let expected: Vec<&Logged> = log.sequence.iter().filter(|m| written_by(m, stage)).collect();
    let mut comparer = Comparer::new(expected, level, log);
    crate::model::with_model(&scenario, StageJob { log, scenario: &scenario, stage, rec: &mut comparer, progress })?;
    Ok(finish(comparer, log))
}

struct StageJob<'a, 'c> {
    log: &'a RunLog,
    scenario: &'a crate::Scenario,
    stage: Stage,
    rec: &'a mut Comparer<'c>,
    progress: &'a dyn Progress,
}

impl crate::model::WithModel for StageJob<'_, '_> {
    type Output = Result<()>;
    fn call<M: crate::model::Model>(self, model: &M) -> Result<()> {
        let mut out = crate::pipeline::RunOutput::empty(self.scenario);
        let before = Stage::ALL.iter().position(|s| *s == self.stage).expect("a stage");
        let needs = |s: Stage| Stage::ALL[..before].contains(&s);
        if needs(Stage::Policy) {
            out.policies = super::logged_policies(self.log, &out.names)?;
        }
        if needs(Stage::Jtable) {
            out.jtables = super::logged_jtables(self.log, self.scenario, &out.names)?;
        }
        if needs(Stage::Tree) {
            for (id, tree) in out.names.trees() {
                out.trees.insert(id, self.log.tree(self.scenario, model.num_states(), &tree.name)?);
            }
        }
        if self.stage == Stage::Policy {
            return Err(Error::Usage(
                "--stage policies: policies are derived from the learners' Q tables; replay `learn` (or the whole run)".into(),
            ));
        }
        let theta_grid = crate::grid::ThetaGrid::of(&self.scenario.theta);
        let units = crate::pipeline::UnitPlan::none();
        let cx = crate::pipeline::StageContext {
            model,
            scenario: self.scenario,
            theta_grid: &theta_grid,
            progress: self.progress,
            units: &units,
        };
        crate::pipeline::run_stage(&cx, self.stage, &mut out, self.rec)?;
        Ok(())
    }
}

/// Closes a comparison: a log with records the replay never produced diverges there.
fn finish(mut comparer: Comparer<'_>, log: &RunLog) -> ReplayReport {
    let logged = comparer.expected.len();
    if comparer.divergence.is_none() && comparer.next < logged {
        let m = comparer.expected[comparer.next];
        comparer.divergence = Some(Divergence {
            index: comparer.next,
            offset: Some(m.offset),
            stage: stage_name(&m.topic, &m.value).into(),
            topic: m.topic.path(),
            topic_index: comparer.expected[..comparer.next].iter().filter(|e| e.topic == m.topic).count(),
            field: "(record)".into(),
            logged: m.value.clone(),
            replayed: Value::String("nothing: the replay ended here".into()),
        });
    }
    let matched = comparer.divergence.as_ref().map_or(comparer.next.min(logged), |d| d.index);
    ReplayReport {
        logged,
        matched,
        digests_matched: comparer.digests_matched,
        divergence: comparer.divergence,
        incomplete: log.incomplete(),
    }
}
