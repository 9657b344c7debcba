//! Broken scenarios exit 2 with a message naming the file, line, column and field.

use super::common::{root, tenon_bin};
use std::process::Command;

/// Writes `tiger.toml` with one edit and runs `tenon check` on it; returns stderr.
fn check_broken(label: &str, from: &str, to: &str) -> String {
    check_broken_in("tiger", label, from, to)
}

/// Writes `scenarios/<scenario>.toml` with one edit and runs `tenon check` on it; returns stderr.
fn check_broken_in(scenario: &str, label: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(root().join(format!("scenarios/{scenario}.toml"))).unwrap();
    assert!(text.contains(from), "{label}: the edit must apply");
    refused(label, "check", text.replacen(from, to, 1).as_bytes())
}

/// Writes `bytes` as a scenario file and runs `tenon <command> --profile ci` on it; asserts exit
/// 2 with nothing on stdout and returns stderr.
fn refused(label: &str, command: &str, bytes: &[u8]) -> String {
    let path = std::env::temp_dir().join(format!("tenon-broken-{label}-{command}-{}.toml", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    let out = Command::new(tenon_bin()).args([command, "--profile", "ci"]).arg(&path).output().unwrap();
    let _ = std::fs::remove_file(&path);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{label}: exit code: {err}");
    assert!(out.stdout.is_empty(), "{label}: nothing on stdout");
    err
}

fn assert_names(stderr: &str, line: u32, field: &str, expected: &str) {
    assert!(stderr.contains(&format!(".toml:{line}:")), "line {line} in: {stderr}");
    assert!(stderr.contains(&format!("field `{field}`")), "field {field} in: {stderr}");
    assert!(stderr.contains(expected), "`{expected}` in: {stderr}");
}

#[test]
fn misspelled_key() {
    let e = check_broken("typo", "episodes = 40000", "episdes = 40000");
    assert_names(&e, 29, "learners.robust.episdes", "expected one of `belief`");
}

#[test]
fn negative_episode_count() {
    let e = check_broken("negative", "episodes = 40000", "episodes = -5");
    assert_names(&e, 29, "learners.robust.episodes", "expected u32, found invalid value: integer `-5`");
}

#[test]
fn policy_set_naming_an_unknown_policy() {
    let e = check_broken("unknown", "M = [\"open-left\"", "M = [\"open-lfet\"");
    assert_names(&e, 49, "policy_sets.M.0", "found `open-lfet`");
}

#[test]
fn non_increasing_theta_edges() {
    let e = check_broken("edges", "edges = [-0.5, 0.5, 1.5]", "edges = [-0.5, 0.5, 0.5]");
    assert_names(&e, 23, "theta.grid.edges.2", "an edge greater than 0.5");
}

#[test]
fn depth_zero_tree() {
    let e = check_broken("depth", "depth = 3", "depth = 0");
    assert_names(&e, 60, "trees.tree-d3.depth", "a positive count");
}

#[test]
fn theta_grid_that_does_not_cover_the_prior() {
    let e = check_broken("cover", "edges = [-0.5, 0.5, 1.5]", "edges = [-0.5, 0.5]");
    assert_names(&e, 17, "theta.prior", "inside the θ grid");
}

#[test]
fn typo_in_a_profile_points_at_the_profile() {
    let e = check_broken("profile", "learners.robust.episodes = 5000", "learners.robust.episods = 5000");
    assert_names(&e, 96, "profiles.ci.learners.robust.episods", "a key that the base scenario sets");
}

#[test]
fn bad_value_from_a_profile_points_at_the_profile() {
    let e = check_broken("profile-neg", "evaluation.episodes = 5000", "evaluation.episodes = -1");
    assert_names(&e, 101, "profiles.ci.evaluation.episodes", "expected u32");
}

#[test]
fn fixed_policy_with_an_unknown_action() {
    let e = check_broken("action", "[\"listen\", \"open-right\", \"open-left\"]", "[\"listen\", \"open-rihgt\", \"open-left\"]");
    assert_names(&e, 43, "fixed_policies.listen-then-open.actions.1", "an action (listen, open-left, open-right)");
}

#[test]
fn unknown_profile_is_a_usage_error() {
    let out = Command::new(tenon_bin()).args(["check", "--profile", "huge"]).arg(root().join("scenarios/tiger.toml")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no profile `huge` (the file has: ci, paper, quick)"));
}

#[test]
fn a_missing_required_key_is_named() {
    let e = check_broken("missing", "truncated_cost = 0.0\n", "");
    assert_names(&e, 51, "jtables", "expected the required key `truncated_cost`, found no such key");
}

#[test]
fn a_huge_tree_depth_is_refused_before_anything_allocates() {
    // It once asked for 103 GB and aborted.
    let e = check_broken("deep", "depth = 3", "depth = 4294967295");
    assert_names(&e, 60, "trees.tree-d3.depth", "a count from 1 to 100");
}

#[test]
fn not_a_number_anywhere_is_refused_where_it_stands() {
    let e = check_broken_in("peg_in_hole", "nan", "gravity_m_per_s2 = 9.81", "gravity_m_per_s2 = nan");
    assert_names(&e, 22, "model.gravity_m_per_s2", "a finite number");
    let e = check_broken("inf", "listen_accuracy = 0.85", "listen_accuracy = inf");
    assert_names(&e, 10, "model.listen_accuracy", "a finite number");
}

#[test]
fn peg_settings_that_run_for_days_or_diverge_are_refused() {
    // `tenon check` builds s0 by hanging the peg: 1e9 s of physics ran for days, and so did a
    // 0.3 s hang at dt = 1e-9 s (3e8 steps); 1e5 solver iterations made each step 5e4 times dearer.
    for (label, from, to, line, field, says) in [
        ("hang", "hang_s = 0.3", "hang_s = 1e9", 45, "model.hang_s", "at most 10 s"),
        ("dt", "dt_s = 0.001", "dt_s = 0.01", 29, "model.dt_s", "at most 0.0015 s"),
        ("dt-tiny", "dt_s = 0.001", "dt_s = 1e-9", 29, "model.dt_s", "at least 0.00001 s"),
        ("solver", "solver_iterations = 2", "solver_iterations = 100000", 30, "model.solver_iterations", "a count from 1 to 32"),
    ] {
        let e = check_broken_in("peg_in_hole", label, from, to);
        assert_names(&e, line, field, says);
    }
}

#[test]
fn a_workpiece_rounded_to_a_line_is_refused_not_a_panic() {
    // A 5.6e14 m peg made the hole's floor a line: `tenon check` panicked building s0.
    let e = check_broken_in("peg_in_hole", "wide", "peg_width_m = 0.010", "peg_width_m = 562949953421312.0");
    assert_names(&e, 8, "model", "each piece of the workpiece a polygon with area");
    assert!(e.contains("at θ = 0"), "{e}");
}

#[test]
fn rest_steps_zero_is_named_as_rest_steps() {
    let text = std::fs::read_to_string(root().join("scenarios/peg_in_hole.toml")).unwrap();
    let line = text.lines().find(|l| l.starts_with("rest_steps")).expect("the peg scenario sets rest_steps").to_string();
    let e = check_broken_in("peg_in_hole", "rest", &line, "rest_steps = 0");
    assert!(e.contains("field `model.rest_steps`") && e.contains("a positive count"), "{e}");
}

#[test]
fn a_chain_too_long_for_its_q_tables_is_refused() {
    // 1e9 cells overflowed the u32 state count once the check had passed.
    let e = check_broken_in("chain", "long", "length = 4", "length = 1000000000");
    assert_names(&e, 12, "model.length", "a number of cells from 1 to");
}

#[test]
fn a_scenario_name_cannot_leave_the_runs_directory() {
    let e = check_broken("escape", "name = \"tiger\"", "name = \"../../tmp/x\"");
    assert_names(&e, 5, "name", "a name of letters, digits");
}

#[test]
fn bytes_that_are_not_utf8_are_located() {
    let mut bytes = std::fs::read(root().join("scenarios/tiger.toml")).unwrap();
    let at = bytes.windows(14).position(|w| w == b"name = \"tiger\"").unwrap() + 8;
    bytes[at + 1] = 0xff;
    for command in ["check", "run"] {
        let err = refused("utf8", command, &bytes);
        assert_names(&err, 5, "(document)", &format!("byte 0xff at offset {}", at + 1));
    }
}

#[test]
fn a_bad_byte_after_wide_characters_is_at_its_character_column() {
    // `name = "θθ` is 10 characters but 12 bytes: the column counts characters, as SpanIndex does.
    let mut bytes = std::fs::read(root().join("scenarios/tiger.toml")).unwrap();
    let at = bytes.windows(14).position(|w| w == b"name = \"tiger\"").unwrap();
    bytes.splice(at + 8..at + 13, "θθ".bytes().chain([0xff]));
    let err = refused("utf8-wide", "check", &bytes);
    assert_names(&err, 5, "(document)", &format!("byte 0xff at offset {}", at + 12));
    assert!(err.contains(".toml:5:11:"), "column 11, after 10 characters: {err}");
}

#[test]
fn an_exact_domain_takes_theta_as_a_label_not_a_number_to_round() {
    let e = check_broken("tiger03", "points = [0.0, 1.0]", "points = [0.3, 1.0]");
    assert_names(&e, 19, "theta.prior.points.0", "points at 0 (tiger left) or 1 (tiger right)");
    let e = check_broken_in("chain", "lane", "points = [0.0, 1.0, 2.0]", "points = [0.0, 1.0, 1.5]");
    assert_names(&e, 23, "theta.prior.points.2", "points at 0, 1 or 2");
}

#[test]
fn costs_far_beyond_any_run_are_refused() {
    let text = std::fs::read_to_string(root().join("scenarios/tiger.toml")).unwrap();
    let line = text.lines().find(|l| l.starts_with("outside")).expect("tiger sets costs.outside").to_string();
    let e = check_broken("cost", &line, "outside = 1.7e308");
    assert!(e.contains("field `costs.outside`") && e.contains("a cost of at most 1e12 in size"), "{e}");
}

#[test]
fn figure_thetas_and_published_rows_must_make_sense() {
    // Lines found, not pinned: a comment added above them in the scenario moves them.
    let text = std::fs::read_to_string(root().join("scenarios/peg_in_hole.toml")).unwrap();
    let line_of = |start: &str| text.lines().position(|l| l.starts_with(start)).expect("the peg scenario has the line") as u32 + 1;
    let e = check_broken_in("peg_in_hole", "fig", "theta = [-0.0015, 0.0, 0.0015]", "theta = [-0.0015, 0.0, 0.5]");
    assert_names(&e, line_of("theta = [-0.0015, 0.0, 0.0015]"), "evaluation.figure1.theta.2", "a θ inside the θ grid");
    let e = check_broken_in("peg_in_hole", "pct", "outside_pct = 8.9", "outside_pct = -8.9");
    assert_names(&e, line_of("outside_pct = 8.9"), "evaluation.reference.nominal.outside_pct", "a percentage in [0, 100]");
}

#[test]
fn a_peg_grid_whose_state_count_overflows_u32_is_refused() {
    // Two 65,536-edge axes: 10 · 65,537 · 11 · 3 · 65,537 · 5 states, far past u32.
    let many = |scale: f64| (0..65_536).map(|i| format!("{:e}", f64::from(i) * scale)).collect::<Vec<_>>().join(", ");
    let text = std::fs::read_to_string(root().join("scenarios/peg_in_hole.toml"))
        .unwrap()
        .replacen("edges = [-0.0085, -0.0065, -0.0045, -0.0025, -0.0005, 0.0015]", &format!("edges = [{}]", many(1e-7)), 1)
        .replacen("edges = [0.5, 2.5, 4.5, 6.5]", &format!("edges = [{}]", many(1e-4)), 1);
    let err = refused("grid", "check", text.as_bytes());
    assert!(err.contains("field `state_grid.axes`") && err.contains("discrete states (the product of bins per axis)"), "{err}");
    assert!(err.contains("found 7086912308850"), "the count is computed in u64: {err}");
}

#[test]
fn a_profile_that_changes_a_kind_is_blamed_on_the_profile_line() {
    // The base table is valid for its own kind; the profile's new `kind` is what does not fit it.
    let text = std::fs::read_to_string(root().join("scenarios/tiger.toml")).unwrap();
    let line = text.lines().position(|l| l == "[profiles.ci]").expect("tiger has a ci profile") as u32 + 2;
    for (label, set, field, says) in [
        ("model", "model.kind = \"chain\"", "profiles.ci.model.kind", "found unknown field `listen_accuracy`"),
        ("prior", "theta.prior.kind = \"uniform\"", "profiles.ci.theta.prior.kind", "found unknown field `points`"),
        ("leaf", "trees.tree-d3.leaf.kind = \"rollout\"", "profiles.ci.trees.tree-d3.leaf.kind", "the required key `policy`"),
    ] {
        let edited = text.replacen("[profiles.ci]\n", &format!("[profiles.ci]\n{set}\n"), 1);
        let e = refused(&format!("kind-{label}"), "check", edited.as_bytes());
        assert_names(&e, line, field, says);
    }
}

#[test]
fn a_row_evaluated_twice_is_refused() {
    // Two tallies on one topic and one digest for both: the log could not tell them apart.
    let e = check_broken(
        "twice",
        r#"policies = ["open-left", "listen-then-open","#,
        r#"policies = ["open-left", "listen-then-open", "open-left","#,
    );
    assert_names(&e, 89, "evaluation.policies.2", "expected each row once, found `open-left` again");
}

#[test]
fn a_rule_value_that_is_not_an_edge_of_its_axis_is_refused() {
    let e = check_broken_in("peg_in_hole", "rule-edge", "fy_n = 0.5, torque_n_m = 0.003 }", "fy_n = 0.5, torque_n_m = 0.004 }");
    assert_names(&e, 151, "fixed_policies.feel.rules.0.above.torque_n_m", "an edge of axis torque_n_m (-0.015, -0.003, 0.003, 0.015)");
    let e = check_broken_in("peg_in_hole", "rule-axis", "below = { torque_n_m = -0.003 }", "below = { torq_n_m = -0.003 }");
    assert_names(
        &e,
        152,
        "fixed_policies.feel.rules.1.below.torq_n_m",
        "an axis of state_grid (x_m, y_m, angle_rad, fx_n, fy_n, torque_n_m)",
    );
    let e = check_broken_in("peg_in_hole", "rule-action", "{ action = \"left\", above", "{ action = \"leftt\", above");
    assert_names(&e, 151, "fixed_policies.feel.rules.0.action", "found `leftt`");
}

#[test]
fn a_fixed_policy_is_a_list_or_rules_not_both_and_rules_need_a_state_grid() {
    let e = check_broken("rules-tiger", "[fixed_policies.open-left]\n", "[fixed_policies.open-left]\notherwise = \"listen\"\n");
    assert_names(&e, 35, "fixed_policies.open-left", "either `actions` (one per discrete state) or `rules` with `otherwise`");
    let e = check_broken(
        "rules-no-grid",
        "[fixed_policies.open-left]\nactions = [\"open-left\", \"open-left\", \"open-left\"]\n",
        "[fixed_policies.open-left]\notherwise = \"listen\"\n",
    );
    assert_names(&e, 35, "fixed_policies.open-left.rules", "a model with a [state_grid]");
}

#[test]
fn a_batch_of_no_simulations_is_refused() {
    let e = check_broken("batch", "[trees.tree-d3]\npolicy_set = \"M\"\n", "[trees.tree-d3]\npolicy_set = \"M\"\nbatch = 0\n");
    assert_names(&e, 60, "trees.tree-d3.batch", "expected a positive count, found 0");
}

#[test]
fn a_random_prefix_longer_than_the_deepest_tree_allowed_is_refused() {
    let e = check_broken("prefix", "truncated_cost = 0.0\n", "truncated_cost = 0.0\nrandom_prefix = 101\n");
    assert_names(&e, 56, "jtables.random_prefix", "expected at most 100 random actions, found 101");
}

#[test]
fn negative_fallback_visits_are_refused() {
    let e = check_broken("fallback-visits", "truncated_cost = 0.0\n", "truncated_cost = 0.0\nfallback_visits = -1.0\n");
    assert_names(&e, 56, "jtables.fallback_visits", "expected a finite number ≥ 0 of pseudo-visits, found -1");
}

/// `tenon check tiger.toml --profile ci ARGS…`, which must be refused with exit 2 and nothing on
/// stdout; returns stderr.
fn refused_override(args: &[&str]) -> String {
    let path = root().join("scenarios/tiger.toml");
    let out = Command::new(tenon_bin()).args(["check", path.to_str().unwrap(), "--profile", "ci"]).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: exit code: {err}");
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    err
}

#[test]
fn a_bad_override_names_itself_the_field_and_what_was_expected() {
    // Not KEY=VALUE, or a VALUE that is no TOML value (a string needs quotes).
    let e = refused_override(&["--set", "seed"]);
    assert!(e.contains("--set seed: expected KEY=VALUE") && e.contains("no `=`"), "{e}");
    let e = refused_override(&["--set", "trees.tree-d3.condition=pooled"]);
    assert!(e.contains("--set trees.tree-d3.condition=pooled: expected KEY=VALUE") && e.contains("TOML value"), "{e}");
    // A key the base does not set, as in a profile.
    let e = refused_override(&["--set", "learners.robust.episods=5"]);
    assert!(
        e.contains("--set learners.robust.episods=5: field `learners.robust.episods`: expected a key that the base scenario sets"),
        "{e}"
    );
    // A wrong type, and a value the validation refuses: both name the override, not a file line.
    let e = refused_override(&["--set", "learners.robust.episodes=\"many\""]);
    assert!(e.contains("--set learners.robust.episodes=\"many\": field `learners.robust.episodes`: expected integer, found string"), "{e}");
    let e = refused_override(&["--set", "trees.tree-d3.dirichlet_e=0"]);
    assert!(e.contains("--set trees.tree-d3.dirichlet_e=0: field `trees.tree-d3.dirichlet_e`"), "{e}");
    assert!(e.contains("tiger.toml: --set "), "the file, then the override instead of a line and column: {e}");
    // The later of two overrides is the one a failure names.
    let e = refused_override(&["--set", "trees.tree-d3.dirichlet_e=0.5", "--set", "trees.tree-d3.dirichlet_e=-1.0"]);
    assert!(e.contains("--set trees.tree-d3.dirichlet_e=-1.0: field"), "{e}");
}

#[test]
fn refinement_rounds_must_be_counted_and_need_the_plain_mean() {
    let refine = |body: &str| format!("fallback = \"cap\"\n\n[jtables.refine]\n{body}\n\n[trees.tree-d3]");
    let e = check_broken("refine-rounds", "fallback = \"cap\"\n\n[trees.tree-d3]", &refine("rounds = 101\nepisodes = 10"));
    assert_names(&e, 59, "jtables.refine.rounds", "expected a count from 0 to 100, found 101");
    let e = check_broken("refine-typo", "fallback = \"cap\"\n\n[trees.tree-d3]", &refine("rounds = 1\nepisode = 10"));
    assert_names(&e, 60, "jtables.refine.episode", "expected one of `rounds`, `episodes`, `follow`");
    let e = check_broken(
        "refine-pseudo-visits",
        "fallback = \"cap\"\n\n[trees.tree-d3]",
        &format!("fallback_visits = 0.5\n{}", refine("rounds = 1\nepisodes = 10")),
    );
    assert_names(&e, 56, "jtables.fallback_visits", "expected 0 when jtables.refine is set, found 0.5");
    // A pilot must be a tree whose leaf reads J: a typo, and the rollout tree, are both refused.
    let e =
        check_broken("refine-pilot", "fallback = \"cap\"\n\n[trees.tree-d3]", &refine("rounds = 1\nepisodes = 10\npilots = [\"tree-d4\"]"));
    assert_names(
        &e,
        61,
        "jtables.refine.pilots.0",
        "expected the name of a tree with a Bayesian leaf (tree-d3, tree-d3-pooled), found `tree-d4`",
    );
}

#[test]
fn an_unknown_last_solve_names_the_two_that_exist() {
    let e = check_broken_in("peg_in_hole", "last-solve", "tolerance = 0.001 }", "tolerance = 0.001, last_solve = \"pessimistic\" }");
    assert_names(&e, 119, "learners.nominal.method", "expected `optimistic` or `tried`, found unknown variant `pessimistic`");
}
