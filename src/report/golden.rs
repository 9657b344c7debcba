//! The content of a golden snapshot: a readable, rounded summary of every evaluated row plus the
//! exact digest of every stage. The golden test keeps it as an insta snapshot in
//! `golden/<scenario>.<profile>.snap` (insta's review flow, and CI never writes one).

use crate::pipeline::RunOutput;
use crate::scenario::Scenario;
use serde_json::{Value, json};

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
