//! Helpers shared by the test modules.

use std::path::{Path, PathBuf};
use tenon::Scenario;
use tenon::pipeline::{Quiet, RunOutput};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn scenario(name: &str, profile: Option<&str>) -> Scenario {
    tenon::load_scenario(&root().join("scenarios").join(format!("{name}.toml")), profile).expect("scenario loads")
}

/// Runs a scenario in-process with logging off.
pub fn run(scenario: &Scenario) -> RunOutput {
    tenon::run_scenario(scenario, &mut tenon::record::NullRecorder, &Quiet)
}

/// The path of the built `tenon` binary.
pub fn tenon_bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_tenon"))
}
