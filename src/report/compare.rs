//! Several runs' Table 1 rows side by side, headed by the settings in which the runs differ:
//! the summary of a sweep (`tenon compare`). Formatting only; the runs' tallies come from their
//! logs.

use crate::eval::Tally;
use std::fmt::Write;

/// One run of the comparison.
pub struct Column {
    /// How the run is named on the command line.
    pub label: String,
    pub run_digest: Option<String>,
    /// Its value of every setting that differs among the runs (`None`: the run does not set it),
    /// in the order of [`Comparison::keys`].
    pub settings: Vec<Option<String>>,
    /// Its evaluated rows by name, in its scenario's order.
    pub rows: Vec<(String, Tally)>,
}

pub struct Comparison {
    /// The scenario keys (dotted paths) whose values differ among the runs.
    pub keys: Vec<String>,
    pub columns: Vec<Column>,
}

/// "97.20 % · 0.30 % out · 20.7 steps": success, outside and mean steps of successes.
fn cell(t: &Tally) -> String {
    format!("{:.2} % · {:.2} % out · {:.1} steps", t.percent(t.success), t.percent(t.outside), t.mean_steps_success)
}

/// The markdown table: a column per run; first the differing settings and the run digests, then
/// one line per evaluated row (the first run's order, then rows only later runs have); "—"
/// where a run has no such row or setting.
pub fn comparison_md(c: &Comparison) -> String {
    let mut md = String::new();
    let header: Vec<&str> = c.columns.iter().map(|col| col.label.as_str()).collect();
    let _ = writeln!(md, "| | {} |", header.join(" | "));
    let _ = writeln!(md, "| --- |{}", " ---: |".repeat(c.columns.len()));
    let line = |md: &mut String, name: &str, cells: Vec<String>| {
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    };
    for (k, key) in c.keys.iter().enumerate() {
        line(&mut md, &format!("`{key}`"), c.columns.iter().map(|col| col.settings[k].clone().unwrap_or_else(|| "—".into())).collect());
    }
    line(
        &mut md,
        "run digest",
        c.columns.iter().map(|col| col.run_digest.as_deref().map_or("—".into(), |d| d[..12.min(d.len())].to_string())).collect(),
    );
    let mut names: Vec<&str> = Vec::new();
    for col in &c.columns {
        for (name, _) in &col.rows {
            if !names.contains(&name.as_str()) {
                names.push(name);
            }
        }
    }
    for name in names {
        let cells = c.columns.iter().map(|col| col.rows.iter().find(|(n, _)| n == name).map_or("—".into(), |(_, t)| cell(t))).collect();
        line(&mut md, name, cells);
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tally(episodes: u32, success: u32, outside: u32, steps: f64) -> Tally {
        Tally {
            episodes,
            success,
            outside,
            over: episodes - success - outside,
            mean_steps_success: steps,
            mean_cost: 0.0,
            cost_se: 0.0,
            bins: vec![],
        }
    }

    #[test]
    fn settings_digests_and_rows_line_up_by_run() {
        let c = Comparison {
            keys: vec!["trees.t.uct_c".into()],
            columns: vec![
                Column {
                    label: "a".into(),
                    run_digest: Some("0123456789abcdef".into()),
                    settings: vec![Some("20.0".into())],
                    rows: vec![("robust".into(), tally(1000, 972, 3, 20.7)), ("t".into(), tally(1000, 500, 0, 14.0))],
                },
                Column { label: "b".into(), run_digest: None, settings: vec![None], rows: vec![("t".into(), tally(200, 199, 1, 14.25))] },
            ],
        };
        assert_eq!(
            comparison_md(&c),
            "| | a | b |\n| --- | ---: | ---: |\n\
             | `trees.t.uct_c` | 20.0 | — |\n\
             | run digest | 0123456789ab | — |\n\
             | robust | 97.20 % · 0.30 % out · 20.7 steps | — |\n\
             | t | 50.00 % · 0.00 % out · 14.0 steps | 99.50 % · 0.50 % out · 14.2 steps |\n"
        );
    }
}
