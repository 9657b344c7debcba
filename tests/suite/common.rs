//! Helpers shared by the test modules.

use std::path::{Path, PathBuf};
use std::process::Command;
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

/// Runs the `tenon` binary: (exit code, or -1 for a signal; stdout; stderr).
pub fn tenon(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(tenon_bin()).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

/// `tenon run SCENARIO --profile ci --log LEVEL --out OUT`, which must succeed.
pub fn run_ci(scenario: &Path, out: &Path, level: &str) {
    let (code, _, err) = tenon(&["run", scenario.to_str().unwrap(), "--profile", "ci", "--log", level, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}
