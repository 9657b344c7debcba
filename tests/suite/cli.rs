//! The commands at the process boundary: check, run, tree, report, and the run file they share.

use super::common::{root, run_ci, tenon};
use serde_json::Value;
use std::path::PathBuf;

/// One logged tiger run shared by the tests below.
fn tiger_run() -> PathBuf {
    static RUN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("tenon-cli-{}", std::process::id()));
        let scenario = root().join("scenarios/tiger.toml");
        let (code, _, err) = tenon(&["run", scenario.to_str().unwrap(), "--profile", "ci", "--out", dir.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        dir
    })
    .clone()
}

/// A directory of its own holding only the shared tiger run's `run.mcap`: `tenon report` writes
/// beside its input, so a test that reports on the shared directory races every test reading it
/// (one run's `report.html` was overwritten with another's `--tree-nodes` bound mid-test).
fn private_run_copy(name: &str) -> PathBuf {
    let copy = std::env::temp_dir().join(format!("tenon-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&copy).unwrap();
    std::fs::copy(tiger_run().join("run.mcap"), copy.join("run.mcap")).unwrap();
    copy
}

#[test]
fn check_prints_a_resolved_scenario_that_reparses_to_the_same_digest() {
    let path = root().join("scenarios/chain.toml");
    let (code, out, _) = tenon(&["check", path.to_str().unwrap(), "--profile", "ci"]);
    assert_eq!(code, 0);
    let digest = out.lines().last().unwrap().trim_start_matches("# digest: ").to_string();
    let scenario = tenon::load_scenario(&path, Some("ci")).unwrap();
    assert_eq!(digest, scenario.digest());
    let reparsed = tenon::load_scenario_str(&out, "check output", None).unwrap();
    assert_eq!(reparsed, scenario);
    assert!(!out.contains("[profiles"), "the resolved scenario has no profiles");
}

#[test]
fn run_writes_the_run_directory_without_part_files() {
    let dir = tiger_run();
    for file in ["run.mcap", "digests.json", "table1.md", "timings.md"] {
        assert!(dir.join(file).is_file(), "{file}");
    }
    let leftovers: Vec<_> =
        std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().ends_with(".part")).collect();
    assert!(leftovers.is_empty());
}

#[test]
fn log_counts_match_the_runs_own_summary_and_every_channel_has_a_schema() {
    use tenon::record::{RunSummaryRecord, Stage, Topic};
    let log = tenon::log::read_run(&tiger_run().join("run.mcap")).unwrap();
    let summary: Vec<RunSummaryRecord> = log.records(&Topic::run_summary()).unwrap();
    let counts = &summary[0].message_counts;
    assert_eq!(counts.len(), log.topics().count());
    for topic in log.topics() {
        assert_eq!(counts[&topic.path()], log.logged(topic).count() as u64, "{}", topic.path());
    }
    assert_eq!(counts["/tree/tree-d3/node"], log.logged(&Topic::node("tree-d3")).count() as u64);
    assert_eq!(log.logged(&Topic::episode(Stage::Eval, "tree-d3")).count(), 5000);
    assert_eq!(log.metadata["profile"], "ci");
    // Every channel's schema is derived from its record struct and names the draft Foxglove reads.
    for topic in log.topics() {
        let schema: serde_json::Value = serde_json::from_str(&tenon::log::schema_for(topic.kind)).unwrap();
        assert_eq!(schema["$schema"], "https://json-schema.org/draft/2020-12/schema", "{}", topic.path());
        assert!(schema["properties"].as_object().is_some_and(|p| !p.is_empty()), "{} has a real schema", topic.path());
    }
}

#[test]
fn tree_json_shows_visits_q_and_a_posterior_that_sums_to_one() {
    let run = tiger_run().join("run.mcap");
    let (code, out, err) = tenon(&["tree", run.to_str().unwrap(), "--tree", "tree-d3", "--format", "json", "--depth", "2"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let nodes = v["nodes"].as_array().unwrap();
    assert_eq!(nodes[0]["n"], 100_000, "the root saw every simulation");
    assert_eq!(nodes[0]["greedy"], "listen");
    assert!(nodes.iter().any(|n| n["depth"] == 2));
    for node in nodes {
        let total: f64 = node["posterior"].as_array().unwrap().iter().map(|c| c["p"].as_f64().unwrap()).sum();
        assert!((total - 1.0).abs() < 1e-12, "posterior sums to 1: {total}");
        assert_eq!(node["actions"].as_array().unwrap().len(), 3);
    }
    // After hearing the tiger on the left, the posterior leans left (cell 0) and the leaf opens
    // the right door: open-right and listen-then-open tie there, and the first policy of M wins.
    let (code, out, _) =
        tenon(&["tree", run.to_str().unwrap(), "--tree", "tree-d3", "--path", "listen,heard-left", "--depth", "0", "--format", "json"]);
    assert_eq!(code, 0);
    let node = &serde_json::from_str::<Value>(&out).unwrap()["nodes"][0];
    let p_left = node["posterior"][0]["p"].as_f64().unwrap();
    assert!((p_left - 0.85).abs() < 0.02, "Bayes: 0.85, got {p_left}");
    assert_eq!(node["leaf"]["policy"], "open-right");
    // Both tiger cells have mass there, and J's episodes pass through this state in each.
    assert!(node["leaf"]["visits"].as_f64().unwrap() > 0.0, "{node}");
    // Every member's J is shown, in the set's order, and the pick is the least of them.
    let members = node["leaf"]["members"].as_array().unwrap();
    let values: Vec<f64> = members.iter().map(|m| m["value"].as_f64().unwrap()).collect();
    let least = values.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(node["leaf"]["value"].as_f64().unwrap(), least, "{node}");
    let picked = members.iter().find(|m| m["policy"] == "open-right").unwrap();
    assert_eq!(picked["value"], node["leaf"]["value"], "{node}");
    assert_eq!(picked["visits"], node["leaf"]["visits"], "{node}");
    let (code, text, _) = tenon(&["tree", run.to_str().unwrap(), "--tree", "tree-d3", "--path", "listen,heard-left", "--depth", "0"]);
    assert_eq!(code, 0);
    assert!(text.contains("J by member: ") && text.contains("open-right "), "{text}");
}

#[test]
fn tree_dot_is_a_graph_and_bad_paths_are_usage_errors() {
    let run = tiger_run().join("run.mcap");
    let (code, out, _) = tenon(&["tree", run.to_str().unwrap(), "--format", "dot", "--depth", "2", "--top", "2"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("digraph") && out.contains("->") && out.trim_end().ends_with('}'));
    let (code, _, err) = tenon(&["tree", run.to_str().unwrap(), "--path", "listen,heard-middle"]);
    assert_eq!(code, 2);
    assert!(err.contains("expected one of [heard-left, heard-right], found `heard-middle`"), "{err}");
    let (code, _, err) = tenon(&["tree", run.to_str().unwrap(), "--tree", "nope"]);
    assert_eq!(code, 2);
    assert!(err.contains("no tree `nope`"), "{err}");
}

/// A tree no row reads is not searched: the run says so, its digests hold no `tree/` entry for
/// it, and `tenon tree` names it as left out rather than missing.
#[test]
fn a_tree_no_row_reads_is_left_out_and_tenon_tree_says_so() {
    let dir = std::env::temp_dir().join(format!("tenon-cli-unread-{}", std::process::id()));
    let scenario = root().join("scenarios/tiger.toml");
    let rows = r#"evaluation.policies=["robust", "tree-d3"]"#;
    let (code, out, err) = tenon(&["run", scenario.to_str().unwrap(), "--profile", "ci", "--set", rows, "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("not searched, as no row of the evaluation or of Figure 1 reads them: bamcp-d3, tree-d3-pooled"), "{out}");
    let digests = std::fs::read_to_string(dir.join("digests.json")).unwrap();
    assert!(
        digests.contains("\"tree/tree-d3\"") && !digests.contains("tree/bamcp-d3") && !digests.contains("tree/tree-d3-pooled"),
        "{digests}"
    );
    let (code, _, err) = tenon(&["tree", dir.to_str().unwrap(), "--tree", "bamcp-d3"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("tree `bamcp-d3` is in the scenario but the run did not search it") && err.contains("(searched: tree-d3)"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_reproduces_table1_from_the_log() {
    let written = std::fs::read_to_string(tiger_run().join("table1.md")).unwrap();
    let dir = private_run_copy("report-md");
    let (code, out, _) = tenon(&["report", dir.join("run.mcap").to_str().unwrap()]);
    assert_eq!(code, 0);
    assert_eq!(out, written, "the report from the log equals the run's own table");
    assert!(out.contains("| tree-d3 | 5000 |"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `report.html` holds Table 1 and every tree, each cut to `--tree-nodes` nodes grown from the
/// root (every embedded node's parent is embedded), says what it left out, and loads nothing
/// from the network. The browser half of this is `tools/check_report.py`, run by `.ci/run`.
#[test]
fn report_html_embeds_table1_and_every_tree_cut_to_the_bound() {
    let dir = private_run_copy("report-html");
    let (code, _, err) = tenon(&["report", dir.to_str().unwrap(), "--tree-nodes", "5"]);
    assert_eq!(code, 0, "{err}");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("<td>tree-d3</td><td class=\"num\">5000</td>"), "Table 1 as HTML");
    let data = html.split("<script type=\"application/json\" id=\"tree-data\">").nth(1).and_then(|r| r.split("</script>").next()).unwrap();
    let trees: serde_json::Value = serde_json::from_str(data).unwrap();
    let trees = trees.as_array().unwrap();
    assert_eq!(trees.len(), 3, "tiger's three trees");
    for tree in trees {
        let nodes = tree["nodes"].as_array().unwrap();
        let total = tree["total"].as_u64().unwrap();
        assert_eq!(nodes.len() as u64, total.min(5), "{}", tree["name"]);
        let ids: Vec<u64> = nodes.iter().map(|n| n["id"].as_u64().unwrap()).collect();
        assert_eq!(nodes[0]["parent"], serde_json::Value::Null, "the root first");
        assert!(nodes.iter().skip(1).all(|n| ids.contains(&n["parent"].as_u64().unwrap())), "every parent embedded");
        let p: f64 = nodes[0]["p"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
        assert!((p - 1.0).abs() < 1e-5, "the root's posterior sums to 1: {p}");
        assert!(html.contains(&format!("the 5 most visited of {total} nodes")), "the page says what it left out");
    }
    let external = html.matches("http").count() - html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count();
    assert_eq!(external, 0, "nothing from the network");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_that_is_not_a_run_is_a_clear_error() {
    let path = std::env::temp_dir().join(format!("tenon-not-mcap-{}.mcap", std::process::id()));
    std::fs::write(&path, b"hello").unwrap();
    let (code, _, err) = tenon(&["tree", path.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("at byte 0: expected the MCAP magic bytes"), "{err}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn render_draws_figure1_for_three_thetas_and_refuses_other_models() {
    let dir = std::env::temp_dir().join(format!("tenon-render-{}", std::process::id()));
    let peg = root().join("scenarios/peg_in_hole.toml");
    let (code, out, err) = tenon(&["render", peg.to_str().unwrap(), "--theta-mm", "-1.5,0,1.5", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.matches("goal after").count(), 3, "{out}");
    let svg = std::fs::read_to_string(dir.join("figure1.svg")).unwrap();
    assert_eq!(svg.matches("<clipPath").count(), 3);
    assert!(svg.contains("stroke-dasharray"), "the θ = 0 hole is dotted");
    let png = std::fs::read(dir.join("figure1.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let tiger = root().join("scenarios/tiger.toml");
    let (code, _, err) = tenon(&["render", tiger.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("render draws the peg-in-hole model"), "{err}");
    // A run directory stands for its run.mcap, as for every other command that reads a run: the
    // scenario comes from the tiger run's log, and is refused for its model.
    let run = dir.join("tiger-run");
    run_ci(&tiger, &run, "summary");
    let (code, _, err) = tenon(&["render", "--run", run.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("render draws the peg-in-hole model"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_trace_prints_every_step_with_its_bins_and_action() {
    // The built-in force feedback at θ = −1 mm: first touch at step 2 (0.79 N, torque 3.50 mN·m,
    // past the +3 mN·m edge: the side shows), four steps left, then down the hole.
    let dir = std::env::temp_dir().join(format!("tenon-render-trace-{}", std::process::id()));
    let peg = root().join("scenarios/peg_in_hole.toml");
    let (code, out, err) = tenon(&["render", peg.to_str().unwrap(), "--theta-mm=-1.0", "--trace", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("θ = -1.00 mm, goal after 16 steps\n"), "{out}");
    let rows: Vec<&str> = out.lines().filter(|l| l.starts_with("  ")).collect();
    assert_eq!(rows.len(), 17, "s0 and one row per step: {out}");
    assert_eq!(
        rows[0].split_whitespace().collect::<Vec<_>>(),
        ["0", "0.250", "1.206", "0.00", "-0.000", "-0.000", "-0.00", "5", "5", "5", "1", "0", "2", "33402", "down"]
    );
    assert_eq!(
        rows[2].split_whitespace().collect::<Vec<_>>(),
        ["2", "0.250", "-0.007", "0.10", "-0.067", "0.787", "3.50", "5", "5", "5", "1", "1", "3", "33408", "left"]
    );
    assert!(rows[16].ends_with("23602  -"), "the last state takes no action: {}", rows[16]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_a_command_quietly_by_sigpipe_not_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    // The pipe's reader is gone before the child starts, so its first print meets a closed pipe
    // (as `tenon check … | head` does after head exits).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let path = root().join("scenarios/peg_in_hole.toml");
    let out = std::process::Command::new(super::common::tenon_bin())
        .args(["check", path.to_str().unwrap()])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{err}");
}

#[test]
fn a_run_directory_has_one_writer_and_is_replaced_only_with_force() {
    let dir = std::env::temp_dir().join(format!("tenon-cli-rundir-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let tiger = root().join("scenarios/tiger.toml");
    let run = |log: &str, force: bool| {
        let mut args = vec!["run", tiger.to_str().unwrap(), "--profile", "ci", "--log", log, "--out", dir.to_str().unwrap()];
        args.extend(force.then_some("--force"));
        tenon(&args)
    };
    // While another process holds the directory's lock, a run is refused and writes nothing.
    std::fs::create_dir_all(&dir).unwrap();
    let lock = std::fs::File::create(dir.join(tenon::report::LOCK_FILE)).unwrap();
    lock.lock().unwrap();
    let (code, _, err) = run("summary", true);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another tenon run is writing this directory"), "{err}");
    assert!(!dir.join("run.mcap.part").exists() && !dir.join("run.mcap").exists());
    drop(lock);

    let (code, _, err) = run("summary", false);
    assert_eq!(code, 0, "{err}");
    let digests = std::fs::read(dir.join("digests.json")).unwrap();
    // A finished run is not replaced without a word...
    let (code, _, err) = run("summary", false);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&format!("--out {}: the directory holds a finished run; pass --force", dir.display())), "{err}");
    assert_eq!(std::fs::read(dir.join("digests.json")).unwrap(), digests);
    // ...and with --force nothing of the old run stays: not a figure another scenario drew, not
    // the old run.mcap under --log off.
    std::fs::write(dir.join("figure1.svg"), "<svg/>").unwrap();
    let (code, _, err) = run("off", true);
    assert_eq!(code, 0, "{err}");
    assert!(!dir.join("figure1.svg").exists(), "the earlier run's figure is gone");
    assert!(!dir.join("run.mcap").exists(), "--log off leaves no run.mcap of an earlier run");
    assert_eq!(std::fs::read(dir.join("digests.json")).unwrap(), digests, "same scenario, same digests");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn thread_counts_outside_1_to_256_are_usage_errors() {
    let run = tiger_run().join("run.mcap");
    let tiger = root().join("scenarios/tiger.toml");
    for threads in ["0", "10000"] {
        let (code, _, err) = tenon(&["replay", run.to_str().unwrap(), "--threads", threads]);
        assert_eq!(code, 2, "replay --threads {threads}: {err}");
        assert!(err.contains("--threads: expected a number from 1 to 256"), "{err}");
        let out = std::env::temp_dir().join(format!("tenon-cli-threads-{threads}-{}", std::process::id()));
        let (code, _, err) =
            tenon(&["run", tiger.to_str().unwrap(), "--profile", "ci", "--threads", threads, "--out", out.to_str().unwrap()]);
        assert_eq!(code, 2, "run --threads {threads}: {err}");
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// `--set` is the edited file: the same resolved scenario, digest and run bytes. The overrides
/// change a key the ci profile also sets (the later wins), a top-level key, and a float given
/// as an integer.
#[test]
fn an_override_runs_exactly_as_the_file_edited_the_same_way() {
    let path = root().join("scenarios/tiger.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let edited = text
        .replacen("seed = 20181212", "seed = 7", 1)
        .replacen("trees.tree-d3.simulations = 100000", "trees.tree-d3.simulations = 3000", 1)
        .replacen("uct_c = 60.0", "uct_c = 45.0", 1);
    assert_ne!(edited, text);
    let dir = std::env::temp_dir().join(format!("tenon-set-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let edited_path = dir.join("tiger.toml");
    std::fs::write(&edited_path, edited).unwrap();
    let sets = ["--set", "seed=7", "--set", "trees.tree-d3.simulations=3000", "--set", "trees.tree-d3.uct_c=45"];
    let (code, by_set, err) = tenon(&[&["check", path.to_str().unwrap(), "--profile", "ci"][..], &sets[..]].concat());
    assert_eq!(code, 0, "{err}");
    let (code, by_file, err) = tenon(&["check", edited_path.to_str().unwrap(), "--profile", "ci"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(by_set, by_file, "check prints the same resolved scenario and digest");
    assert!(by_set.contains("seed = 7") && by_set.contains("simulations = 3000"));
    let (a, b) = (dir.join("a"), dir.join("b"));
    let (code, _, err) =
        tenon(&[&["run", path.to_str().unwrap(), "--profile", "ci", "--out", a.to_str().unwrap()][..], &sets[..]].concat());
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = tenon(&["run", edited_path.to_str().unwrap(), "--profile", "ci", "--out", b.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for file in ["run.mcap", "digests.json", "table1.md"] {
        assert_eq!(std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap(), "{file}");
    }
    // The sweep's summary: the shared ci run and the overridden one, side by side under the three
    // settings in which they differ, each row's success as its own table1.md has it.
    let (code, table, err) = tenon(&["compare", tiger_run().to_str().unwrap(), a.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines[2], "| `seed` | 20181212 | 7 |", "{table}");
    assert_eq!(lines[3], "| `trees.tree-d3.simulations` | 100000 | 3000 |", "{table}");
    assert_eq!(lines[4], "| `trees.tree-d3.uct_c` | 60.0 | 45.0 |", "{table}");
    assert!(lines[5].starts_with("| run digest | "), "{table}");
    let success = |run: &std::path::Path, row: &str| {
        let md = std::fs::read_to_string(run.join("table1.md")).unwrap();
        let line = md.lines().find(|l| l.starts_with(&format!("| {row} | "))).unwrap().to_string();
        line.split(" | ").nth(2).unwrap().split(' ').next().unwrap().to_string()
    };
    let tree = lines.iter().find(|l| l.starts_with("| tree-d3 | ")).unwrap_or_else(|| panic!("{table}"));
    let cells: Vec<&str> = tree.split(" | ").collect();
    assert!(cells[1].starts_with(&format!("{} % ·", success(&tiger_run(), "tree-d3"))), "{tree}");
    assert!(cells[2].starts_with(&format!("{} % ·", success(&a, "tree-d3"))), "{tree}");
    let (code, _, err) = tenon(&["compare", a.to_str().unwrap()]);
    assert_eq!(code, 2, "one run is not a comparison: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tenon publish` writes a finished run's golden file; `tenon run --expect` on it matches a
/// rerun bit for bit (exit 0), names the stage whose digest differs (at once, and again at the
/// end with exit 3, the run directory still complete), and refuses another resolved scenario before running, naming the keys that
/// differ (exit 2, nothing made).
#[test]
fn a_published_run_is_reproduced_checked_and_refused_for_another_scenario() {
    let tmp = |name: &str| std::env::temp_dir().join(format!("tenon-{name}-{}", std::process::id()));
    let (golden, tampered, rerun, other) = (tmp("published.json"), tmp("tampered.json"), tmp("expect-rerun"), tmp("expect-other"));
    let (code, _, err) = tenon(&["publish", tiger_run().to_str().unwrap(), "--out", golden.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&golden).unwrap()).unwrap();
    let digests: Value = serde_json::from_str(&std::fs::read_to_string(tiger_run().join("digests.json")).unwrap()).unwrap();
    assert_eq!(json["source"], "tenon run scenarios/tiger.toml --profile ci");
    assert_eq!(json["digests"], digests, "the published digests are the run's");
    assert!(json["summary"]["tree-d3"]["success_pct"].is_number(), "{json}");

    let scenario = root().join("scenarios/tiger.toml");
    let expect = |file: &PathBuf, out: &PathBuf, extra: &[&str]| {
        let mut args = vec!["run", scenario.to_str().unwrap(), "--profile", "ci", "--force", "--out", out.to_str().unwrap()];
        args.extend(extra);
        args.extend(["--expect", file.to_str().unwrap()]);
        tenon(&args)
    };
    let (code, out, err) = expect(&golden, &rerun, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("matches the published run") && out.contains("bit for bit"), "{out}");
    assert!(!err.contains("cannot match"), "{err}");

    let mut changed = json.clone();
    changed["digests"]["tree/tree-d3"] = Value::String("0".repeat(64));
    std::fs::write(&tampered, serde_json::to_string(&changed).unwrap()).unwrap();
    let (code, _, err) = expect(&tampered, &rerun, &[]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("in 1 of") && err.contains(&format!("tree/tree-d3: published {}", "0".repeat(64))), "{err}");
    // Said once, the moment the tree's digest is known, before the evaluation and the verdict.
    let early = format!("tenon: tree/tree-d3 differs from the published run {} (published {}", tampered.display(), "0".repeat(64));
    let told = err.find(&early).unwrap_or_else(|| panic!("no early word: {err}"));
    assert!(told < err.find("in 1 of").unwrap() && err.matches("this run cannot match it").count() == 1, "{err}");
    assert!(rerun.join("digests.json").is_file(), "the run that differs is kept whole for `tenon diff`");

    let (code, _, err) = expect(&golden, &other, &["--set", "seed=7"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("published from scenario digest") && err.contains("1 key(s) differ: seed = ") && err.contains(", 7 here"),
        "{err}"
    );
    assert!(!other.exists(), "refused before the run directory was made");
    // A key the published scenario leaves at its default is named as such, not as missing.
    let best = tmp("best.toml");
    let text = std::fs::read_to_string(&scenario).unwrap().replacen("[trees.tree-d3]\n", "[trees.tree-d3]\nbackup = \"best\"\n", 1);
    std::fs::write(&best, text).unwrap();
    let args = ["run", best.to_str().unwrap(), "--profile", "ci", "--out", other.to_str().unwrap(), "--expect", golden.to_str().unwrap()];
    let (code, _, err) = tenon(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("1 key(s) differ: trees.tree-d3.backup = (default) published, \"best\" here"), "{err}");
    let _ = std::fs::remove_file(&best);
    // A golden file without the scenario (published before it was kept) still refuses, unnamed.
    let mut legacy = json.clone();
    legacy.as_object_mut().unwrap().remove("scenario_toml").expect("publish keeps the resolved scenario");
    std::fs::write(&tampered, serde_json::to_string(&legacy).unwrap()).unwrap();
    let (code, _, err) = expect(&tampered, &other, &["--set", "seed=7"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another scenario file, profile, seed or --set"), "{err}");
    for path in [&golden, &tampered] {
        let _ = std::fs::remove_file(path);
    }
    let _ = std::fs::remove_dir_all(&rerun);
}

/// handovers.md: `tenon report` rebuilds the run's own file from the logged episodes, and the
/// most used handover node, opened with `tenon tree --node`, is the node whose leaf rule picks the
/// policy the file names at the J it predicted (two code paths: deployment and the tree view).
#[test]
fn handovers_md_is_rebuilt_from_the_log_and_its_nodes_open_in_tenon_tree() {
    let dir = tiger_run();
    let written = std::fs::read_to_string(dir.join("handovers.md")).expect("tiger's deployed trees hand over");
    let copy = private_run_copy("handovers");
    let (code, _, err) = tenon(&["report", copy.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(copy.join("handovers.md")).unwrap(), written, "rebuilt from the log");
    let section = written.split("## tree-d3\n").nth(1).expect("a section for tree-d3");
    let line = section.lines().find(|l| l.starts_with("| node ")).expect("a node line");
    let cells: Vec<&str> = line.split('|').map(str::trim).collect();
    let (node, to, predicted) = (cells[1].trim_start_matches("node "), cells[4], cells[5].parse::<f64>().unwrap());
    let (code, out, err) =
        tenon(&["tree", dir.join("run.mcap").to_str().unwrap(), "--tree", "tree-d3", "--node", node, "--depth", "0", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let view = &serde_json::from_str::<Value>(&out).unwrap()["nodes"][0];
    assert_eq!(view["id"].to_string(), node);
    assert_eq!(view["leaf"]["policy"], to, "{line}");
    assert!((view["leaf"]["value"].as_f64().unwrap() - predicted).abs() <= 0.05, "{line} vs {view}");
    let (code, _, err) = tenon(&["tree", dir.join("run.mcap").to_str().unwrap(), "--tree", "tree-d3", "--node", "99999999"]);
    assert_eq!(code, 2);
    assert!(err.contains("--node 99999999: tree `tree-d3` has nodes 0 to"), "{err}");
    let _ = std::fs::remove_dir_all(&copy);
}
