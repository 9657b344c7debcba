//! Golden files: `golden/<scenario>.<profile>.json` holds a readable, rounded summary of every
//! evaluated row plus the exact digest of every stage. Tests compare; only `UPDATE_GOLDEN=1`
//! rewrites, and a mismatch leaves a `.new` file beside the golden for review.

use crate::error::{Error, Result};
use crate::pipeline::RunOutput;
use crate::scenario::Scenario;
use serde_json::{Value, json};
use std::path::Path;

/// Set to `1` to rewrite goldens deliberately (never in CI).
pub const GOLDEN_ENV: &str = "UPDATE_GOLDEN";

fn round(x: f64, places: i32) -> f64 {
    let f = 10f64.powi(places);
    (x * f).round() / f
}

/// The golden content of a run: source, rounded table, digests.
pub fn golden_summary(scenario: &Scenario, profile: &str, out: &RunOutput) -> Value {
    let rows: serde_json::Map<String, Value> = out
        .evals
        .iter()
        .map(|e| {
            let t = &e.tally;
            (
                e.row.clone(),
                json!({
                    "episodes": t.episodes,
                    "success_pct": round(t.percent(t.success), 2),
                    "outside_pct": round(t.percent(t.outside), 2),
                    "over_pct": round(t.percent(t.over), 2),
                    "mean_steps_success": round(t.mean_steps_success, 2),
                    "mean_cost": round(t.mean_cost, 3),
                }),
            )
        })
        .collect();
    json!({
        "source": format!("tenon run scenarios/{}.toml --profile {profile}", scenario.name),
        "format_version": crate::codec::FORMAT_VERSION,
        "summary": rows,
        "digests": out.digests,
    })
}

/// Compares `value` with the golden at `path`; with `UPDATE_GOLDEN=1` rewrites it instead.
pub fn check_golden(path: &Path, value: &Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value).expect("json") + "\n";
    if std::env::var(GOLDEN_ENV).is_ok_and(|v| v == "1") {
        return super::write_atomic(path, &text);
    }
    let golden = std::fs::read_to_string(path).unwrap_or_default();
    if golden == text {
        return Ok(());
    }
    let new = path.with_extension("json.new");
    if std::env::var("CI").is_err() {
        let _ = std::fs::write(&new, &text);
    }
    Err(Error::Divergence(format!(
        "{} differs from this run (new version in {}); if the change is intended, rerun with {GOLDEN_ENV}=1 and say why in the commit",
        path.display(),
        new.display()
    )))
}
