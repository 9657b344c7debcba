//! Crash safety: runs killed with SIGKILL at seeded random moments leave a `.part` file that
//! keeps every flushed message (so every flushed episode), readable by tenon, by the Python
//! `mcap` package (when `TENON_PYTHON` names an interpreter that has it, as in `.ci/run`), by
//! `tenon recover` and by `tenon replay`; and `tenon run --resume` continues each of them to the
//! bytes of the uninterrupted run.

use super::common::{root, tenon_bin};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tenon::log::{Logged, read_run, read_run_partial};

/// (scenario, kills): tiger and chain finish in about a second, so many kills cover every
/// stage; the peg's physics makes its run long enough for a few kills deep inside stages.
const PLAN: [(&str, u64); 3] = [("tiger", 16), ("chain", 8), ("peg_in_hole", 4)];

fn run_args<'a>(scenario: &'a str, out: &'a str, trace: &'a str) -> Vec<String> {
    let file = root().join("scenarios").join(format!("{scenario}.toml"));
    ["run", file.to_str().unwrap(), "--profile", "ci", "--log", "episodes", "--out", out, "--flush-trace", trace]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// A complete run of `scenario` and how long it took.
fn reference(scenario: &str, dir: &Path) -> (Vec<Logged>, Duration) {
    let out = dir.join("reference");
    let trace = dir.join("reference.trace");
    let start = Instant::now();
    let status = Command::new(tenon_bin())
        .args(run_args(scenario, out.to_str().unwrap(), trace.to_str().unwrap()))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    (read_run(&out.join("run.mcap")).unwrap().sequence, start.elapsed())
}

/// Messages on disk at the last flush the killed process reported (complete lines only).
fn last_flush(trace: &Path) -> u64 {
    let text = std::fs::read_to_string(trace).unwrap_or_default();
    let complete = if text.ends_with('\n') { &text[..] } else { text.rsplit_once('\n').map_or("", |(a, _)| a) };
    complete.lines().last().map_or(0, |l| l.parse().unwrap())
}

/// `tenon run --resume out` after a kill: the run directory ends byte-identical to the
/// uninterrupted run's; (units read back, units computed) as it reported them. A kill before the
/// run wrote anything leaves nothing to resume: (0, 0).
fn resume_matches(scenario: &str, out: &Path, reference: &Path, i: u64) -> (u64, u64) {
    if !out.join("units/run.json").exists() {
        return (0, 0);
    }
    let run = Command::new(tenon_bin()).args(["run", "--resume", out.to_str().unwrap()]).output().unwrap();
    assert!(run.status.success(), "{scenario} kill {i}: resume: {}", String::from_utf8_lossy(&run.stderr));
    for file in ["run.mcap", "digests.json", "table1.md"] {
        let (got, want) = (std::fs::read(out.join(file)).unwrap(), std::fs::read(reference.join(file)).unwrap());
        assert!(got == want, "{scenario} kill {i}: the resumed run's {file} differs from the uninterrupted run's");
    }
    assert!(!out.join("units").exists(), "{scenario} kill {i}: the finished run keeps no units");
    let text = String::from_utf8_lossy(&run.stdout);
    let line = text.lines().find(|l| l.contains("read back from")).expect("a resumed run says what it kept");
    let words: Vec<&str> = line.split_whitespace().collect();
    (words[0].parse().unwrap(), words[words.len() - 2].trim_end_matches(',').parse().unwrap())
}

fn python_count(file: &Path) -> Option<u64> {
    let python = std::env::var_os("TENON_PYTHON")?;
    let out = Command::new(python).arg(root().join("tools/count_partial.py")).arg(file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    Some(String::from_utf8(out.stdout).unwrap().split_whitespace().next().unwrap().parse().unwrap())
}

#[test]
fn killed_runs_keep_every_flushed_episode() {
    let dir = std::env::temp_dir().join(format!("tenon-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (mut kills, mut flushed_episodes, mut finished_first, mut python_checked, mut replayed) = (0, 0u64, 0, 0, 0);
    let (mut resumed, mut units_kept, mut units_redone) = (0, 0, 0);
    for (scenario, count) in PLAN {
        let sdir = dir.join(scenario);
        std::fs::create_dir_all(&sdir).unwrap();
        let (full, took) = reference(scenario, &sdir);
        // Seeded moments over the first 80 % of the reference's time (later runs start faster, warm
        // caches); attempts that finish first do not count, up to three times the planned kills.
        let mut landed = 0;
        for i in 0..3 * count {
            if landed == count {
                break;
            }
            let mut rng = tenon::rng::Stream::derive(2026, "test", &format!("kill/{scenario}"), i);
            let delay = took.mul_f64(rng.uniform_in(0.02, 0.8));
            let out = sdir.join(format!("kill-{i}"));
            let trace = sdir.join(format!("kill-{i}.trace"));
            let mut child = Command::new(tenon_bin())
                .args(run_args(scenario, out.to_str().unwrap(), trace.to_str().unwrap()))
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(delay);
            child.kill().unwrap(); // SIGKILL on Unix: no destructor, no flush, no rename
            child.wait().unwrap();
            if out.join("run.mcap").exists() {
                finished_first += 1;
                continue;
            }
            kills += 1;
            landed += 1;
            let part = out.join("run.mcap.part");
            let mut resume = || {
                let (kept, redone) = resume_matches(scenario, &out, &sdir.join("reference"), i);
                resumed += u32::from(kept + redone > 0);
                (units_kept, units_redone) = (units_kept + kept, units_redone + redone);
            };
            if !part.exists() {
                resume();
                continue; // killed before the file was created
            }
            let log = read_run_partial(&part).unwrap_or_else(|e| panic!("{scenario} kill {i}: {e}"));
            // Complete but not renamed: killed between the footer and the rename.
            let readable = log.sequence.len();
            assert!(log.truncated.is_some() || readable == full.len(), "{scenario} kill {i}: complete yet short");
            assert!(readable <= full.len());
            for (k, (got, want)) in log.sequence.iter().zip(&full).enumerate() {
                assert_eq!(
                    (&got.topic, &got.value),
                    (&want.topic, &want.value),
                    "{scenario} kill {i}: message {k} differs from the complete run"
                );
            }
            let flushed = last_flush(&trace) as usize;
            assert!(readable >= flushed, "{scenario} kill {i}: {flushed} messages were flushed, only {readable} are readable");
            // So every flushed message, episodes included, is readable and equal to the complete
            // run's. Count the flushed episodes to show the kills landed where there were some.
            flushed_episodes += full[..flushed].iter().filter(|m| m.topic.kind == tenon::record::Kind::Episode).count() as u64;
            if let Some(n) = python_count(&part) {
                assert_eq!(n, readable as u64, "{scenario} kill {i}: the Python reader disagrees");
                python_checked += 1;
            }
            let recovered = out.join("recovered.mcap");
            let status =
                Command::new(tenon_bin()).args(["recover", part.to_str().unwrap(), "-o", recovered.to_str().unwrap()]).output().unwrap();
            assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
            let again = read_run(&recovered).unwrap();
            assert_eq!(again.sequence.len(), readable);
            if scenario != "peg_in_hole" {
                // The partial file and the file recovered from it mean the same: every record they
                // hold is verified, and the run is incomplete (exit 4), unless the kill came after
                // the footer (complete, exit 0). Missing records are never a divergence.
                let partial = log.truncated.is_some();
                for (file, says) in
                    [(&part, "the file is partial: it stops at byte"), (&recovered, "the file is partial: it was recovered from")]
                {
                    let out = Command::new(tenon_bin()).args(["replay", file.to_str().unwrap()]).output().unwrap();
                    let text = String::from_utf8_lossy(&out.stdout);
                    let want = if partial { 4 } else { 0 };
                    assert_eq!(out.status.code(), Some(want), "{scenario} kill {i}: replay of {}: {text}", file.display());
                    assert!(!partial || (text.contains(says) && text.contains("bit-exact")), "{text}");
                }
                replayed += 1;
            }
            resume();
        }
    }
    println!(
        "kills: {kills} (plus {finished_first} runs that finished first); flushed episodes kept: {flushed_episodes}; Python reader checked {python_checked}; partial files replayed bit-exact: {replayed}; resumed byte-identical: {resumed} ({units_kept} work units kept, {units_redone} redone)"
    );
    assert!(resumed >= kills / 2 && units_kept > 0, "resume was checked {resumed} times, keeping {units_kept} units");
    // Not vacuous: had no kill landed after an episode was flushed (or had the recorder stopped
    // flushing before the end), `readable >= flushed` would hold with flushed = 0 every time.
    assert!(flushed_episodes > 0, "no kill landed after an episode was flushed: nothing about episodes was checked");
    assert!(kills >= 20, "only {kills} kills landed inside a run");
    let _ = std::fs::remove_dir_all(&dir);
}
