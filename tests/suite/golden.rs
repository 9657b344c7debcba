//! Golden snapshots: the `ci` profile of every scenario against `golden/<scenario>.ci.snap`, an
//! insta JSON snapshot of the rounded summary and the exact digest of every stage. A mismatch
//! fails and (outside CI) leaves `golden/<scenario>.ci.snap.new` for `cargo insta review`;
//! with `CI` set insta never writes a snapshot.

use super::common::{root, run, scenario};
use tenon::report::golden_summary;

fn check(name: &str) {
    let s = scenario(name, Some("ci"));
    let out = run(&s);
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(root().join("golden"));
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.set_description(format!("tenon run scenarios/{name}.toml --profile ci"));
    settings.bind(|| insta::assert_json_snapshot!(format!("{name}.ci"), golden_summary(&s, "ci", &out)));
}

#[test]
fn golden_tiger_ci() {
    check("tiger");
}

#[test]
fn golden_chain_ci() {
    check("chain");
}

#[test]
fn golden_peg_in_hole_ci() {
    check("peg_in_hole");
}
