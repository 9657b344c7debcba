//! The determinism contract at the process boundary: the same scenario and seed give the same
//! `digests.json` run to run, for 1 or 2 threads, and whatever the log level.

use super::common::{root, tenon_bin};
use std::path::Path;
use std::process::Command;

fn run_cli(scenario: &str, out: &Path, extra: &[&str]) -> String {
    let status = Command::new(tenon_bin())
        .arg("run")
        .arg(root().join("scenarios").join(format!("{scenario}.toml")))
        .args(["--profile", "ci", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("tenon runs");
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    std::fs::read_to_string(out.join("digests.json")).expect("digests.json written")
}

fn check_scenario(name: &str) {
    let dir = std::env::temp_dir().join(format!("tenon-determinism-{name}-{}", std::process::id()));
    let a = run_cli(name, &dir.join("A"), &[]);
    for (label, extra) in [
        ("second run", &[][..]),
        ("--threads 1", &["--threads", "1"][..]),
        ("--threads 2", &["--threads", "2"][..]),
        ("--log full", &["--log", "full"][..]),
        ("--log summary", &["--log", "summary"][..]),
        ("--log off", &["--log", "off"][..]),
    ] {
        let b = run_cli(name, &dir.join(label.replace(' ', "_")), extra);
        assert_eq!(a, b, "{name}: {label} changed digests.json");
    }
    assert!(a.contains("\"run\""), "digests.json has the run digest");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tiger_digests_are_identical_across_runs_threads_and_log_levels() {
    check_scenario("tiger");
}

#[test]
fn chain_digests_are_identical_across_runs_threads_and_log_levels() {
    check_scenario("chain");
}

#[test]
fn peg_in_hole_digests_are_identical_across_runs_threads_and_log_levels() {
    check_scenario("peg_in_hole");
}

/// Inside one process too: the library gives the same digests with 1 and 2 rayon threads.
#[test]
fn in_process_thread_count_does_not_matter() {
    let s = super::common::scenario("chain", Some("ci"));
    let digests = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| super::common::run(&s).digests)
    };
    assert_eq!(digests(1), digests(2));
}
