//! # tenon
//!
//! Bit-reproducible model-based Bayesian reinforcement learning: robust Q-learning over a θ
//! belief, UCT over discrete histories with a Bayesian leaf that picks the best of several
//! robust policies (Hishinuma & Senda 2018), evaluation, and an MCAP log of all of it.
//!
//! Data flows one way, and the modules are declared in that order:
//! scenario → rng → record → lanes → grid → model → learn → plan → eval → pipeline → log → audit → report → cli.
//!
//! ```no_run
//! let scenario = tenon::load_scenario(std::path::Path::new("scenarios/tiger.toml"), Some("ci")).unwrap();
//! let output = tenon::run_scenario(&scenario, &mut tenon::record::NullRecorder, &tenon::pipeline::Quiet);
//! println!("{}", output.digests["run"]);
//! ```

pub mod audit;
pub mod cli;
pub mod codec;
pub mod error;
pub mod eval;
pub mod grid;
pub mod lanes;
pub mod learn;
pub mod log;
pub mod model;
pub mod pipeline;
pub mod plan;
pub mod record;
pub mod report;
pub mod rng;
pub mod scenario;

pub use error::{Error, Result};
pub use scenario::Scenario;

/// Loads, resolves and validates a scenario file, model checks included.
pub fn load_scenario(path: &std::path::Path, profile: Option<&str>) -> Result<Scenario> {
    scenario::load_file(path, profile, &model::check)
}

/// Loads scenario text (e.g. an embedded default or a logged scenario).
pub fn load_scenario_str(text: &str, label: &str, profile: Option<&str>) -> Result<Scenario> {
    scenario::load_str(text, label, profile, &model::check)
}

/// Like [`load_scenario_str`], then `overrides` (`KEY=VALUE`, as `--set` takes them) over the profile.
pub fn load_scenario_str_with(text: &str, label: &str, profile: Option<&str>, overrides: &[String]) -> Result<Scenario> {
    scenario::load_str_with(text, label, profile, overrides, &model::check)
}

/// Runs every stage of a scenario with its model.
pub fn run_scenario(
    scenario: &Scenario,
    rec: &mut (dyn record::Recorder + Send),
    progress: &dyn pipeline::Progress,
) -> pipeline::RunOutput {
    let units = pipeline::UnitPlan::none();
    model::with_model(scenario, pipeline::RunJob { scenario, upstream: None, units: &units, rec, progress })
        .expect("without unit files no stage can fail")
}

/// Runs a scenario's trees and evaluation on policies and J tables an earlier run produced
/// (see [`audit::upstream`]); the digests equal those of a full run of the same scenario.
pub fn run_scenario_reusing(
    scenario: &Scenario,
    upstream: pipeline::Upstream,
    rec: &mut (dyn record::Recorder + Send),
    progress: &dyn pipeline::Progress,
) -> pipeline::RunOutput {
    let units = pipeline::UnitPlan::none();
    model::with_model(scenario, pipeline::RunJob { scenario, upstream: Some(upstream), units: &units, rec, progress })
        .expect("without unit files no stage can fail")
}

/// Runs a scenario (on an earlier run's upstream, if given) with its stages' work units kept in,
/// taken from, or — for one shard — written to unit files, as `units` says.
pub fn run_scenario_units(
    scenario: &Scenario,
    upstream: Option<pipeline::Upstream>,
    units: &pipeline::UnitPlan,
    rec: &mut (dyn record::Recorder + Send),
    progress: &dyn pipeline::Progress,
) -> Result<pipeline::RunOutput> {
    model::with_model(scenario, pipeline::RunJob { scenario, upstream, units, rec, progress })
}
