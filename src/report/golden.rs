//! The content of a golden file: a readable, rounded summary of every evaluated row plus the
//! exact digest of every stage. The golden test keeps it as an insta snapshot in
//! `golden/<scenario>.<profile>.snap` (insta's review flow, and CI never writes one); a published
//! run is the same content as plain JSON (`tenon publish`), which `tenon run --expect` checks.

use crate::eval::Tally;
use crate::pipeline::RunOutput;
use crate::scenario::Scenario;
use serde_json::{Value, json};
use std::collections::BTreeMap;

fn round(x: f64, places: i32) -> f64 {
    let f = 10f64.powi(places);
    (x * f).round() / f
}

/// The golden content of a finished run: source, rounded table, digests.
pub fn golden_summary(scenario: &Scenario, profile: &str, out: &RunOutput) -> Value {
    let rows: Vec<(&str, &Tally)> = out.evals.iter().map(|e| (e.row.as_str(), &e.tally)).collect();
    golden_of(scenario, profile, &rows, &out.digests)
}

/// The same from its parts (a run read back from its log).
pub fn golden_of(scenario: &Scenario, profile: &str, rows: &[(&str, &Tally)], digests: &BTreeMap<String, String>) -> Value {
    let rows: serde_json::Map<String, Value> = rows
        .iter()
        .map(|(row, t)| {
            (
                row.to_string(),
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
        "digests": digests,
    })
}

/// A golden file's stage digests, or what is wrong with it.
pub fn golden_digests(golden: &Value) -> Result<BTreeMap<String, String>, String> {
    let digests = golden.get("digests").and_then(Value::as_object).ok_or("an object `digests` (stage → blake3)")?;
    let map: Option<BTreeMap<String, String>> = digests.iter().map(|(k, v)| Some((k.clone(), v.as_str()?.to_string()))).collect();
    let map = map.ok_or("`digests` whose values are strings")?;
    for stage in ["scenario", "run"] {
        if !map.contains_key(stage) {
            return Err(format!("`digests` with a `{stage}` entry (a finished run's)"));
        }
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_golden_file_needs_the_scenario_and_run_digests() {
        assert!(golden_digests(&json!({"digests": {"scenario": "s", "run": "r"}})).is_ok());
        assert!(golden_digests(&json!({"digests": {"scenario": "s"}})).unwrap_err().contains("`run`"));
        assert!(golden_digests(&json!({"digests": {"scenario": 1, "run": "r"}})).unwrap_err().contains("strings"));
        assert!(golden_digests(&json!({"summary": {}})).unwrap_err().contains("`digests`"));
    }
}
