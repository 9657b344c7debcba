//! replay, spot checks and diff on real run files.

use super::common::{root, run_ci, tenon};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tenon::log::{Item, scan};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tenon-audit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A tiger `ci` run logged at `summary` in a fresh `temp(name)`: (its directory, its run.mcap,
/// the file read back).
fn tiger_summary_run(name: &str) -> (PathBuf, PathBuf, tenon::log::RunLog) {
    let dir = temp(name);
    run_ci(&root().join("scenarios/tiger.toml"), &dir, "summary");
    let file = dir.join("run.mcap");
    let log = tenon::log::read_run(&file).unwrap();
    (dir, file, log)
}

/// How [`rewrite`] changes a run file on the way: channel topics, message texts (by file
/// position and original topic), the `tenon.run` metadata, and the order of the messages
/// (output position → input position).
struct Edits<'a> {
    topic: &'a dyn Fn(&str) -> String,
    message: &'a dyn Fn(usize, &str, &str) -> String,
    metadata: &'a dyn Fn(&mut BTreeMap<String, String>),
    order: &'a dyn Fn(usize) -> usize,
}

impl Edits<'_> {
    const NONE: Edits<'static> =
        Edits { topic: &|t| t.to_string(), message: &|_, _, text| text.to_string(), metadata: &|_| {}, order: &|k| k };
}

/// A copy of `input`, record for record, with `edits` applied. Schemas and channels go first,
/// so that messages can be written in any order.
fn rewrite(input: &Path, output: &Path, edits: &Edits<'_>) {
    let bytes = std::fs::read(input).unwrap();
    let scanned = scan(&bytes).unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(output).unwrap());
    let mut w = mcap::WriteOptions::new().library(scanned.library.clone()).compression(None).create(file).unwrap();
    let (mut schemas, mut channels, mut topics, mut messages) = (BTreeMap::new(), BTreeMap::new(), BTreeMap::new(), Vec::new());
    for item in &scanned.items {
        match item {
            Item::Schema { id, name, encoding, data, .. } => {
                schemas.insert(*id, w.add_schema(name, encoding, data).unwrap());
            }
            Item::Channel { id, schema_id, topic, message_encoding, .. } => {
                let new = (edits.topic)(topic);
                channels.insert(*id, w.add_channel(schemas[schema_id], &new, message_encoding, &BTreeMap::new()).unwrap());
                topics.insert(*id, topic.clone());
            }
            Item::Message { .. } => messages.push(item),
            Item::Metadata { .. } => {}
        }
    }
    for k in 0..messages.len() {
        let Item::Message { channel_id, sequence, log_time, data, .. } = messages[(edits.order)(k)] else { unreachable!() };
        let header = mcap::records::MessageHeader {
            channel_id: channels[channel_id],
            sequence: *sequence,
            log_time: *log_time,
            publish_time: *log_time,
        };
        let text = (edits.message)(k, &topics[channel_id], std::str::from_utf8(data).unwrap());
        w.write_to_known_channel(&header, text.as_bytes()).unwrap();
    }
    for item in &scanned.items {
        if let Item::Metadata { name, fields, .. } = item {
            let mut fields = fields.clone();
            (edits.metadata)(&mut fields);
            w.write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: fields }).unwrap();
        }
    }
    w.finish().unwrap();
}

/// A copy of `input` with the message at file position `target` replaced by `edit` of its text.
fn tamper(input: &Path, output: &Path, target: usize, edit: impl Fn(&str) -> String) {
    let message = |k: usize, _: &str, text: &str| if k == target { edit(text) } else { text.to_string() };
    rewrite(input, output, &Edits { message: &message, ..Edits::NONE });
}

#[test]
fn replay_is_bit_exact_and_names_the_first_divergent_record() {
    let dir = temp("replay");
    run_ci(&root().join("scenarios/chain.toml"), &dir, "episodes");
    let file = dir.join("run.mcap");
    let (code, out, err) = tenon(&["replay", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let log = tenon::log::read_run(&file).unwrap();
    use tenon::record::{DigestRecord, Stage, Topic};
    let records = log.sequence.len() - 1; // the closing /run/summary is the writer's, not the pipeline's
    let digests: Vec<DigestRecord> = log.records(&Topic::digest()).unwrap();
    let stages = digests.len();
    assert!(out.contains(&format!("bit-exact: {records} of {records} logged records reproduced; {stages} stage digests matched")), "{out}");
    // One stage at a time, from the logged policies, J tables and trees.
    // (`plan` is the tree stage's name in log format 1, still accepted.)
    for (arg, stage) in [("learn", Stage::Learn), ("tree", Stage::Tree), ("plan", Stage::Tree), ("eval", Stage::Eval)] {
        let (code, out, err) = tenon(&["replay", file.to_str().unwrap(), "--stage", arg]);
        assert_eq!(code, 0, "{arg}: {out}{err}");
        let n = log.sequence.iter().filter(|m| m.topic.stage == Some(stage)).count();
        let own_digests = digests.iter().filter(|d| Stage::of_digest(&d.stage) == Some(stage)).count();
        assert!(out.contains(&format!("bit-exact: {}", n + own_digests)), "{arg}: {out}");
    }

    // One learning episode's cost changed in the file: replay must stop exactly there.
    let target = log.sequence.iter().position(|m| m.topic == Topic::episode(Stage::Learn, "robust")).unwrap() + 3;
    let tampered = dir.join("tampered.mcap");
    tamper(&file, &tampered, target, |text| {
        let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
        v["cost"] = (v["cost"].as_f64().unwrap() + 0.5).into();
        v.to_string()
    });
    let (code, out, _) = tenon(&["replay", tampered.to_str().unwrap()]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains(&format!("DIVERGED at record {target} of {records} (the first {target} match)")), "{out}");
    assert!(out.contains("stage    learn") && out.contains("channel  /learn/robust/episode (message 3 of that channel)"), "{out}");
    assert!(out.contains("field    cost") && out.contains("reproduce: tenon run"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spot_checks_re_simulate_peg_transitions_from_their_logged_inputs() {
    let dir = temp("spot");
    run_ci(&root().join("scenarios/peg_in_hole.toml"), &dir, "full");
    let file = dir.join("run.mcap");
    let (code, out, err) = tenon(&["replay", file.to_str().unwrap(), "--spot", "100"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("bit-exact: next state, discrete outcome and cost equal in all 100"), "{out}");
    // A transition whose logged state was altered is caught.
    let log = tenon::log::read_run(&file).unwrap();
    let topic = tenon::record::Topic::transition(tenon::record::Stage::Eval, "robust");
    let target = log.sequence.iter().position(|m| m.topic == topic && m.value["t"] == 0).unwrap();
    let tampered = dir.join("tampered.mcap");
    tamper(&file, &tampered, target, |text| {
        let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
        v["state"]["peg"][0] = (v["state"]["peg"][0].as_f64().unwrap() + 1e-6).into();
        v.to_string()
    });
    let (code, out, _) = tenon(&["replay", tampered.to_str().unwrap(), "--spot", "20000"]);
    assert_eq!(code, 3, "{out}");
    assert!(out.contains("differs: /eval/robust/transition"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn diff_says_identical_or_what_moved() {
    let dir = temp("diff");
    let tiger = root().join("scenarios/tiger.toml");
    run_ci(&tiger, &dir.join("a"), "episodes");
    run_ci(&tiger, &dir.join("b"), "episodes");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let (code, out, _) = tenon(&["diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!((code, out.as_str()), (0, "identical: same scenario, same digest for every stage, same records\n"));

    // More simulations for one tree: only that tree, its evaluation rows and the run digest move.
    let text = std::fs::read_to_string(&tiger).unwrap().replace("trees.tree-d3.simulations = 100000", "trees.tree-d3.simulations = 60000");
    let more = dir.join("more.toml");
    std::fs::write(&more, text).unwrap();
    run_ci(&more, &dir.join("c"), "episodes");
    let (code, out, _) = tenon(&["diff", a.to_str().unwrap(), dir.join("c").to_str().unwrap(), "--format", "json"]);
    assert_eq!(code, 0);
    let d: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(d["identical"], false);
    let keys: Vec<&str> = d["scenario"].as_array().unwrap().iter().map(|k| k["key"].as_str().unwrap()).collect();
    assert_eq!(keys, ["trees.tree-d3.simulations"]);
    let changed: Vec<&str> =
        d["digests"].as_array().unwrap().iter().filter(|r| r["a"] != r["b"]).map(|r| r["stage"].as_str().unwrap()).collect();
    assert!(
        changed.contains(&"tree/tree-d3") && changed.contains(&"run") && !changed.iter().any(|s| s.starts_with("learn/")),
        "{changed:?}"
    );
    let tree = d["trees"].as_array().unwrap().iter().find(|t| t["tree"] == "tree-d3").unwrap();
    assert_ne!(tree["root_visits"][0], tree["root_visits"][1]);
    let untouched = d["trees"].as_array().unwrap().iter().find(|t| t["tree"] == "bamcp-d3").unwrap();
    assert_eq!(untouched["root_visits"][0], untouched["root_visits"][1]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reuse_runs_only_trees_and_evaluation_with_the_digests_of_a_full_run() {
    let dir = temp("reuse");
    let tiger = root().join("scenarios/tiger.toml");
    let (a, b, c, d) = (dir.join("a"), dir.join("b"), dir.join("c"), dir.join("d"));
    run_ci(&tiger, &a, "episodes");
    let digests = |run: &Path| std::fs::read_to_string(run.join("digests.json")).unwrap();

    // Same scenario on a's policies and J tables: record for record the same run.
    let (code, out, err) =
        tenon(&["run", tiger.to_str().unwrap(), "--profile", "ci", "--out", b.to_str().unwrap(), "--reuse", a.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("policies and J tables reused from"), "{out}");
    assert_eq!(digests(&a), digests(&b));
    let (code, out, _) = tenon(&["diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!((code, out.as_str()), (0, "identical: same scenario, same digest for every stage, same records\n"));
    let (code, out, _) = tenon(&["replay", b.to_str().unwrap()]);
    assert!(code == 0 && out.contains("bit-exact"), "{out}");
    let timings = std::fs::read_to_string(b.join("timings.md")).unwrap();
    assert!(!timings.contains("| learn |") && timings.contains("| tree |"), "{timings}");

    // A search setting changed: the same digests as a full run of the changed scenario.
    let text = std::fs::read_to_string(&tiger).unwrap();
    let fewer = dir.join("fewer.toml");
    std::fs::write(&fewer, text.replace("trees.tree-d3.simulations = 100000", "trees.tree-d3.simulations = 30000")).unwrap();
    run_ci(&fewer, &c, "summary");
    let (code, _, err) = tenon(&[
        "run",
        fewer.to_str().unwrap(),
        "--profile",
        "ci",
        "--log",
        "summary",
        "--out",
        d.to_str().unwrap(),
        "--reuse",
        a.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(digests(&c), digests(&d));
    assert_ne!(digests(&a), digests(&d));

    // Anything upstream of the trees changed: refused, naming the key, and no run directory.
    let learner = dir.join("learner.toml");
    std::fs::write(&learner, text.replace("learners.robust.episodes = 5000", "learners.robust.episodes = 4000")).unwrap();
    let e = dir.join("e");
    let (code, _, err) =
        tenon(&["run", learner.to_str().unwrap(), "--profile", "ci", "--out", e.to_str().unwrap(), "--reuse", a.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("learners.robust.episodes 5000 -> 4000") && err.contains("only [trees], [replanners] and [evaluation] may differ"),
        "{err}"
    );
    assert!(!e.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--reuse RUN --from jtable` takes only the policies: the J tables are estimated again, so
/// J-table settings may differ from RUN's, and the digests are those of a full run.
#[test]
fn reuse_from_the_jtables_reruns_them_with_the_digests_of_a_full_run() {
    let dir = temp("reuse-from-jtable");
    let tiger = root().join("scenarios/tiger.toml");
    let (a, b, c, d) = (dir.join("a"), dir.join("b"), dir.join("c"), dir.join("d"));
    run_ci(&tiger, &a, "episodes");
    let digests = |run: &Path| std::fs::read_to_string(run.join("digests.json")).unwrap();
    // tiger's ci profile into `out`, with `extra` arguments.
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["run", tiger.to_str().unwrap(), "--profile", "ci", "--out", out.to_str().unwrap()];
        args.extend(extra);
        tenon(&args)
    };
    let reuse = |out: &Path, extra: &[&str]| run(out, &[&["--reuse", a.to_str().unwrap(), "--from", "jtable"], extra].concat());
    let (code, out, err) = reuse(&b, &[]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("policies reused from") && out.contains("(learn stage not run)"), "{out}");
    assert_eq!(digests(&a), digests(&b));
    let (code, out, _) = tenon(&["diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!((code, out.as_str()), (0, "identical: same scenario, same digest for every stage, same records\n"));
    let timings = std::fs::read_to_string(b.join("timings.md")).unwrap();
    assert!(!timings.contains("| learn |") && timings.contains("| jtable |"), "{timings}");

    // Fewer J episodes: the digests of a full run with the same setting, not a's.
    let fewer = "jtables.episodes_per_cell=10000";
    let (code, _, err) = run(&c, &["--set", fewer]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = reuse(&d, &["--set", fewer]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(digests(&c), digests(&d));
    assert_ne!(digests(&a), digests(&d));

    // The same change without --from jtable, a learner change, and the q fallback: refused.
    let e = dir.join("e");
    let (code, _, err) = run(&e, &["--reuse", a.to_str().unwrap(), "--set", fewer]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("jtables.episodes_per_cell") && err.contains("only [trees], [replanners] and [evaluation] may differ"), "{err}");
    let (code, _, err) = reuse(&e, &["--set", "learners.robust.episodes=4000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("upstream of the J tables") && err.contains("only [jtables], [policy_sets], [trees]"), "{err}");
    let (code, _, err) = reuse(&e, &["--set", "jtables.fallback=\"q\""]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--from jtable: jtables.fallback = \"q\" reads the learners' Q tables"), "{err}");
    assert!(!e.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// With `jtables.refine` the J tables are refined along the trees, so a tree setting is upstream
/// of them: reusing the tables is refused, and `--from jtable` refines them again.
#[test]
fn reuse_of_refined_tables_refuses_a_tree_change_unless_it_reruns_them() {
    let dir = temp("reuse-refined");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/tiger.toml")).unwrap();
    let scenario = dir.join("tiger-refined.toml");
    std::fs::write(&scenario, text.replacen("[trees.tree-d3]", "[jtables.refine]\nrounds = 1\nepisodes = 20\n\n[trees.tree-d3]", 1))
        .unwrap();
    let a = dir.join("a");
    run_ci(&scenario, &a, "summary");
    let change = ["--set", "trees.tree-d3.simulations=5000"];
    let run = |out: &str, extra: &[&str]| {
        let out = dir.join(out);
        let mut args =
            vec!["run", scenario.to_str().unwrap(), "--profile", "ci", "--out", out.to_str().unwrap(), "--reuse", a.to_str().unwrap()];
        args.extend(extra);
        tenon(&args)
    };
    let (code, _, err) = run("b", &change);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("trees.tree-d3.simulations") && err.contains("with jtables.refine, not [trees]"), "{err}");
    let (code, _, err) = run("c", &[&change[..], &["--from", "jtable"]].concat());
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run("d", &[]);
    assert_eq!(code, 0, "{err}");
    let digests = |run: &str| std::fs::read_to_string(dir.join(run).join("digests.json")).unwrap();
    assert_eq!(digests("a"), digests("d"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn node_records_that_do_not_fit_are_located_errors_not_panics() {
    let (dir, file, log) = tiger_summary_run("nodes");
    let topic = tenon::record::Topic::node("tree-d3");
    let target = log.sequence.iter().enumerate().filter(|(_, m)| m.topic == topic).nth(5).unwrap().0;
    for (label, edit) in [("parent", r#""parent":4000000000"#), ("id", r#""id":3"#)] {
        let bad = dir.join(format!("{label}.mcap"));
        tamper(&file, &bad, target, |text| {
            let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
            let (key, value) = edit.split_once(':').unwrap();
            v[key.trim_matches('"')] = serde_json::from_str(value).unwrap();
            v.to_string()
        });
        let (code, _, err) = tenon(&["tree", bad.to_str().unwrap(), "--tree", "tree-d3"]);
        assert_eq!(code, 2, "{label}: {err}");
        assert!(err.contains("/tree/tree-d3/node: node record 5:"), "{label}: {err}");
        let (code, _, err) = tenon(&["diff", file.to_str().unwrap(), bad.to_str().unwrap()]);
        assert!(code == 0 || code == 2 || code == 3, "{label}: diff must not panic: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A copy of `input` as log format 1 wrote it: `format_version` 1, the tree stage's topics under
/// `/plan/`, and a replanner's policy changes in `switch_step`.
fn as_format_1(input: &Path, output: &Path, replanners: &[&str]) {
    let message = |_: usize, topic: &str, text: &str| {
        if replanners.iter().any(|r| topic == format!("/eval/{r}/episode")) {
            text.replace("\"policy_changes\"", "\"switch_step\"")
        } else {
            text.to_string()
        }
    };
    let metadata = |fields: &mut BTreeMap<String, String>| {
        fields.insert("format_version".into(), "1".into());
        fields.remove("digest_version");
    };
    let topic = |t: &str| t.strip_prefix("/tree/").map_or(t.to_string(), |rest| format!("/plan/{rest}"));
    rewrite(input, output, &Edits { topic: &topic, message: &message, metadata: &metadata, ..Edits::NONE });
}

#[test]
fn a_format_1_log_still_reads_and_replays_bit_exact() {
    let dir = temp("format1");
    run_ci(&root().join("scenarios/tiger.toml"), &dir, "episodes");
    let old = dir.join("old.mcap");
    as_format_1(&dir.join("run.mcap"), &old, &["replan-M"]);
    let raw = std::fs::read(&old).unwrap();
    assert!(raw.windows(6).any(|w| w == b"/plan/") && raw.windows(13).any(|w| w == b"\"switch_step\""), "the copy is format 1");
    let (code, out, err) = tenon(&["replay", old.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("bit-exact"), "{out}");
    let (code, out, err) = tenon(&["tree", old.to_str().unwrap(), "--tree", "tree-d3"]);
    assert!(code == 0 && out.starts_with("tree tree-d3"), "{out}{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_run_leaves_the_earlier_run_alone() {
    let dir = temp("keep");
    let tiger = root().join("scenarios/tiger.toml");
    run_ci(&tiger, &dir, "summary");
    let digests = std::fs::read(dir.join("digests.json")).unwrap();
    let out = dir.to_str().unwrap();
    // A bad thread count is refused before --force clears anything...
    let (code, _, err) = tenon(&["run", tiger.to_str().unwrap(), "--profile", "ci", "--out", out, "--force", "--threads", "0"]);
    assert_eq!(code, 2, "{err}");
    // ...and a run may not replace the run it reuses.
    let (code, _, err) = tenon(&["run", tiger.to_str().unwrap(), "--profile", "ci", "--out", out, "--force", "--reuse", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("which the new run would replace"), "{err}");
    assert_eq!(std::fs::read(dir.join("digests.json")).unwrap(), digests);
    assert!(dir.join("run.mcap").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn records_out_of_order_twice_or_about_unknown_names_are_refused_by_every_reader() {
    let (dir, file, log) = tiger_summary_run("order");
    let at = |topic: &str| log.sequence.iter().position(|m| m.topic.path() == topic).unwrap_or_else(|| panic!("{topic}"));
    let first_policy = log.sequence.iter().position(|m| m.topic.kind == tenon::record::Kind::Policy).unwrap();
    let (jtable_row, tally) = (at("/jtable/open-left"), at("/eval/tree-d3/summary"));
    let swap = |a: usize, b: usize| {
        move |k: usize| {
            if k == a {
                b
            } else if k == b {
                a
            } else {
                k
            }
        }
    };
    let (moved, twice) = (swap(first_policy, jtable_row), move |k: usize| if k == tally + 1 { tally } else { k });
    type Order<'a> = &'a dyn Fn(usize) -> usize;
    let cases: [(&str, usize, Order<'_>); 3] = [
        // A J-table row swapped with the first policy: every record still there, in another
        // order; the second policy is the first record out of place.
        ("moved", first_policy + 1, &moved),
        // A row's tally twice, the second where its digest was.
        ("twice", tally + 1, &twice),
        // A tally about a row the scenario does not evaluate (its topic renamed).
        ("unknown", tally, &|k| k),
    ];
    for (label, position, order) in cases {
        let bad = dir.join(format!("{label}.mcap"));
        let topic =
            |t: &str| if label == "unknown" && t == "/eval/tree-d3/summary" { "/eval/nobody/summary".to_string() } else { t.to_string() };
        rewrite(&file, &bad, &Edits { topic: &topic, order, ..Edits::NONE });
        let offset = tenon::log::read_run(&bad).unwrap().sequence[position].offset;
        let path = bad.to_str().unwrap();
        let reuse = dir.join(format!("{label}-reuse"));
        let tiger = root().join("scenarios/tiger.toml");
        let commands: [Vec<&str>; 5] = [
            vec!["report", path],
            vec!["tree", path, "--tree", "tree-d3"],
            vec!["diff", file.to_str().unwrap(), path],
            vec!["replay", path],
            vec!["run", tiger.to_str().unwrap(), "--profile", "ci", "--reuse", path, "--out", reuse.to_str().unwrap()],
        ];
        for args in commands {
            let (code, _, err) = tenon(&args);
            assert_eq!(code, 2, "{label}: tenon {args:?}: {err}");
            assert!(err.contains(&format!("{path}: at byte {offset}:")), "{label}: tenon {args:?} names the record: {err}");
        }
        assert!(!reuse.join("run.mcap").exists(), "{label}: a refused reuse writes no run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
