//! Table 1 of the paper, for any set of evaluated rows.

use crate::eval::{Tally, wilson};
use crate::pipeline::StageTiming;
use std::fmt::Write;

fn rate(t: &Tally, k: u32) -> String {
    let (lo, hi) = wilson(k, t.episodes);
    format!("{:.2} [{:.2}, {:.2}]", t.percent(k), 100.0 * lo, 100.0 * hi)
}

/// One row per policy: success %, outside %, over % (each with its 95 % Wilson interval), mean
/// steps of the successes, mean cost ± standard error.
pub fn table1(rows: &[(String, Tally)], step_cap: u32) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| policy | episodes | success % [95% CI] | outside % [95% CI] | {step_cap}-step-over % [95% CI] | mean steps (successes) | mean cost ± se |"
    );
    let _ = writeln!(md, "| --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (name, t) in rows {
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {:.2} | {:.3} ± {:.3} |",
            t.episodes,
            rate(t, t.success),
            rate(t, t.outside),
            rate(t, t.over),
            t.mean_steps_success,
            t.mean_cost,
            t.cost_se
        );
    }
    md
}

/// Wall time, transitions, transitions/s and physics steps per transition of every stage.
pub fn timings_md(timings: &[StageTiming], threads: usize) -> String {
    let mut md = format!(
        "Threads: {threads}\n\n| stage | wall s | transitions | transitions/s | physics steps / transition |\n| --- | ---: | ---: | ---: | ---: |\n"
    );
    for t in timings {
        let rate = if t.wall_s > 0.0 { t.transitions as f64 / t.wall_s } else { 0.0 };
        let steps = if t.transitions > 0 { t.physics_steps as f64 / t.transitions as f64 } else { 0.0 };
        let _ = writeln!(md, "| {} | {:.3} | {} | {:.0} | {:.1} |", t.stage, t.wall_s, t.transitions, rate, steps);
    }
    md
}
