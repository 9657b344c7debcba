//! Stage shards: `tenon run --stage S --shard K/N` for every stage, each followed by
//! `--merge S`, ends with a run directory byte-identical to one `tenon run` in one process; a
//! missing, duplicated, foreign or cut unit is an error naming it (exit 2), never another run.

use super::common::{root, tenon};
use std::path::{Path, PathBuf};

const STAGES: [&str; 4] = ["learn", "jtable", "tree", "eval"];

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tenon-shards-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn scenario(name: &str) -> String {
    root().join(format!("scenarios/{name}.toml")).to_str().unwrap().to_string()
}

/// `tenon run SCENARIO --profile ci --out OUT` plus `extra`: (exit code, stdout, stderr), for
/// `name` in scenarios/ or a scenario file's path.
fn run(name: &str, out: &Path, extra: &[&str]) -> (i32, String, String) {
    let scenario = if name.ends_with(".toml") { name.to_string() } else { scenario(name) };
    let mut args = vec!["run", scenario.as_str(), "--profile", "ci", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    tenon(&args)
}

fn ok(result: (i32, String, String)) -> String {
    assert_eq!(result.0, 0, "{}", result.2);
    result.1
}

/// Every stage as `n` shards run last to first (one thread each), then its merge.
fn sharded(name: &str, out: &Path, n: u32) {
    for stage in STAGES {
        for k in (0..n).rev() {
            ok(run(name, out, &["--stage", stage, "--shard", &format!("{k}/{n}"), "--threads", "1"]));
        }
        let merged = ok(run(name, out, &["--merge", stage]));
        assert!(merged.contains("run digest") || merged.contains("merged stages up to"), "{merged}");
    }
}

#[test]
fn sharded_stages_merge_to_the_bytes_of_one_process() {
    for name in ["tiger", "chain"] {
        let one = temp(&format!("{name}-one"));
        ok(run(name, &one, &["--threads", "2"]));
        let many = temp(&format!("{name}-many"));
        sharded(name, &many, 3);
        for file in ["run.mcap", "digests.json", "table1.md"] {
            assert!(std::fs::read(one.join(file)).unwrap() == std::fs::read(many.join(file)).unwrap(), "{name}: {file} differs");
        }
        assert!(!many.join("units").exists(), "{name}: the merged run keeps no units");
        for dir in [one, many] {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

/// The J tables' refinement rounds read every earlier unit of their stage, so no J shard owns
/// them: the shards leave them, `--merge jtable` computes them (its unit files say so, and the
/// critical path counts them in full), and the run still merges to the bytes of one process.
#[test]
fn a_refined_j_stage_shards_its_estimates_and_merges_its_rounds() {
    let dir = temp("refined");
    std::fs::create_dir_all(&dir).unwrap();
    let refined = dir.join("chain-refined.toml");
    let text = std::fs::read_to_string(scenario("chain")).unwrap();
    std::fs::write(
        &refined,
        format!("{text}\n[jtables.refine]\nrounds = 2\nepisodes = 25\nfollow = \"visits\"\npilot_simulations = 3000\n"),
    )
    .unwrap();
    let refined = refined.to_str().unwrap();
    let (one, many) = (dir.join("one"), dir.join("many"));
    ok(run(refined, &one, &["--threads", "2"]));
    let headers = |out: &Path| -> Vec<String> {
        let mut files: Vec<_> = std::fs::read_dir(out.join("units/jtable")).unwrap().map(|e| e.unwrap().path()).collect();
        files.sort();
        files.iter().map(|f| String::from_utf8_lossy(&std::fs::read(f).unwrap()).lines().nth(1).unwrap().to_string()).collect()
    };
    for stage in STAGES {
        for k in 0..3 {
            ok(run(refined, &many, &["--stage", stage, "--shard", &format!("{k}/3"), "--threads", "1"]));
        }
        if stage == "jtable" {
            let estimates = headers(&many);
            assert!(estimates.iter().all(|h| h.contains("/3\"") && !h.contains("\"merge\"")), "{estimates:?}");
            ok(run(refined, &many, &["--merge", stage]));
            let all = headers(&many);
            let merged: Vec<_> = all.iter().filter(|h| h.contains("\"shard\":\"merge\"")).collect();
            assert_eq!(merged.len() + estimates.len(), all.len(), "{all:?}");
            assert!(!merged.is_empty(), "the merge computed the refinement's units");
            let units = ok(tenon(&["units", many.to_str().unwrap()]));
            assert!(units.contains(&format!("| jtable | {} |", all.len())), "{units}");
        } else {
            ok(run(refined, &many, &["--merge", stage]));
        }
    }
    for file in ["run.mcap", "digests.json", "table1.md"] {
        assert!(std::fs::read(one.join(file)).unwrap() == std::fs::read(many.join(file)).unwrap(), "refined chain: {file} differs");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_missing_duplicated_foreign_or_cut_unit_is_named() {
    let out = temp("errors");
    ok(run("tiger", &out, &["--stage", "learn", "--shard", "0/1"]));
    ok(run("tiger", &out, &["--merge", "learn"]));
    ok(run("tiger", &out, &["--stage", "jtable", "--shard", "0/2"]));
    // `tenon units` counts what is on file: the one learner, half of the six J-table units.
    let units = ok(tenon(&["units", out.to_str().unwrap()]));
    assert!(units.contains("| learn | 1 |") && units.contains("| jtable | 3 of 6 |"), "{units}");
    // Shard 1/2 has not run: the merge and the next stage's shards name the first unit it owes.
    for extra in [&["--merge", "jtable"][..], &["--stage", "tree", "--shard", "0/1"]] {
        let (code, _, err) = run("tiger", &out, extra);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("units/jtable/00001.unit: missing") && err.contains("shard 1/2 of stage jtable has not finished it"), "{err}");
    }
    let (code, _, err) = run("tiger", &out, &["--stage", "jtable", "--shard", "1/3"]);
    assert_eq!(code, 2);
    assert!(err.contains("units/jtable/00000.unit: written by shard 0/2 but this is shard 1/3") && err.contains("duplicate"), "{err}");
    let (code, _, err) = run("tiger", &out, &["--stage", "jtable", "--shard", "1/2", "--set", "seed=9"]);
    assert_eq!(code, 2);
    assert!(err.contains("units/run.json: the units there belong to another run (scenario digest"), "{err}");
    let (code, _, err) = run("tiger", &out, &["--stage", "jtable", "--shard", "1/2", "--log", "full"]);
    assert_eq!(code, 2);
    assert!(err.contains("log full"), "{err}");
    ok(run("tiger", &out, &["--stage", "jtable", "--shard", "1/2"]));
    let unit = out.join("units/jtable/00003.unit");
    let bytes = std::fs::read(&unit).unwrap();
    std::fs::write(&unit, &bytes[..bytes.len() - 3]).unwrap();
    for (code, _, err) in [run("tiger", &out, &["--merge", "jtable"]), tenon(&["units", out.to_str().unwrap()])] {
        assert_eq!(code, 2);
        assert!(
            err.contains("units/jtable/00003.unit: at byte") && err.contains("expected the end marker TENONEND (the unit was cut short)"),
            "{err}"
        );
    }
    let (code, _, err) = run("tiger", &out, &["--stage", "policy", "--shard", "0/2"]);
    assert_eq!(code, 2);
    assert!(err.contains("--stage policy: expected one of learn, jtable, tree, eval"), "{err}");
    let (code, _, err) = run("tiger", &out, &[]);
    assert_eq!(code, 2, "a plain run does not overwrite units");
    assert!(err.contains("the work units of an unfinished run"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
    let (code, _, err) = tenon(&["units", out.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("units: no work units here"), "{err}");
}
