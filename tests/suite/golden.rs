//! Golden files: the `ci` profile of every scenario against `golden/<scenario>.ci.json`
//! (rounded summary + exact digests). `UPDATE_GOLDEN=1 cargo test --release golden` rewrites
//! them; CI never does.

use super::common::{root, run, scenario};
use tenon::report::{check_golden, golden_summary};

fn check(name: &str) {
    let s = scenario(name, Some("ci"));
    let out = run(&s);
    let path = root().join("golden").join(format!("{name}.ci.json"));
    if let Err(e) = check_golden(&path, &golden_summary(&s, "ci", &out)) {
        panic!("{e}");
    }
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
