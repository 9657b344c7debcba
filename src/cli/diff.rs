//! `tenon diff A.mcap B.mcap`: what changed between two runs, as text or JSON.

use super::tree::Format;
use crate::audit::{KeyChange, RunDiff, diff_runs};
use crate::error::{Error, Result};
use crate::log::read_run;
use clap::Args;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct DiffArgs {
    /// The first run (run.mcap or its directory).
    a: PathBuf,
    /// The second run.
    b: PathBuf,
    /// text or json.
    #[arg(long, value_enum, default_value = "text")]
    format: Format,
}

pub fn diff(args: DiffArgs) -> Result<()> {
    let (a, b) = (read_run(&super::run_mcap(&args.a))?, read_run(&super::run_mcap(&args.b))?);
    let d = diff_runs(&a, &b)?;
    match args.format {
        Format::Json => {
            let mut v = serde_json::to_value(&d).expect("diff serialises");
            v["identical"] = d.identical().into();
            println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        }
        Format::Text => print!("{}", text(&d)),
        Format::Dot => return Err(Error::Usage("--format: diff prints text or json".into())),
    }
    Ok(())
}

fn opt(v: &Option<String>) -> &str {
    v.as_deref().unwrap_or("(none)")
}

fn text(d: &RunDiff) -> String {
    if d.identical() {
        return "identical: same scenario, same digest for every stage, same records\n".into();
    }
    let mut s = String::new();
    let _ =
        writeln!(s, "scenario: {}", if d.scenario.is_empty() { "same".to_string() } else { format!("{} keys differ", d.scenario.len()) });
    for k in &d.scenario {
        let _ = writeln!(s, "  {:<40} {} -> {}", k.key, KeyChange::show(&k.a), KeyChange::show(&k.b));
    }
    let same = d.digests.iter().filter(|r| r.same()).count();
    let _ = writeln!(s, "stage digests: {same} same, {} different", d.digests.len() - same);
    for r in d.digests.iter().filter(|r| !r.same()) {
        let short = |v: &Option<String>| v.as_deref().map_or("(absent)".to_string(), |h| h[..12.min(h.len())].to_string());
        let _ = writeln!(s, "  {:<28} {} -> {}", r.stage, short(&r.a), short(&r.b));
    }
    match &d.first_divergent {
        Some(f) => {
            let at = if f.t.is_null() { format!("episode {}", f.episode) } else { format!("episode {}, t {}", f.episode, f.t) };
            let _ = writeln!(s, "first divergent {}: {} #{} ({at}): {}: {} -> {}", f.kind, f.topic, f.index, f.field, f.a, f.b);
        }
        None => {
            let _ = writeln!(s, "transitions/episodes: the logged ones are identical");
        }
    }
    unchanged(&mut s, "trees", d.trees.iter().filter(|t| t.unchanged()).map(|t| t.tree.as_str()));
    for t in d.trees.iter().filter(|t| !t.unchanged()) {
        let _ = writeln!(
            s,
            "tree {}: nodes {} -> {} ({} in both), root N {} -> {}",
            t.tree, t.nodes_a, t.nodes_b, t.common, t.root_visits[0], t.root_visits[1]
        );
        for c in &t.greedy_changed {
            let _ = writeln!(s, "  greedy at {}: {} -> {}", c.path, opt(&c.a), opt(&c.b));
        }
        for c in &t.leaf_changed {
            let _ = writeln!(s, "  leaf picks at {}: {} -> {}", c.path, opt(&c.a), opt(&c.b));
        }
        if let Some(c) = &t.largest_visit_change {
            let _ = writeln!(s, "  largest visit change: {} at {}: n {} -> {}", c.action, c.path, c.a, c.b);
        }
        if let Some(c) = &t.largest_q_change {
            let _ = writeln!(s, "  largest Q change: {} at {}: {:.4} -> {:.4}", c.action, c.path, c.a, c.b);
        }
    }
    unchanged(&mut s, "evaluation", d.evals.iter().filter(|e| e.unchanged()).map(|e| e.policy.as_str()));
    for e in d.evals.iter().filter(|e| !e.unchanged()) {
        let _ = writeln!(
            s,
            "eval {}: success {:.2}% -> {:.2}% ({:+.2} pp), mean steps {:.2} -> {:.2} ({:+.2}), episodes {} -> {}",
            e.policy,
            e.success_pct[0],
            e.success_pct[1],
            e.success_pct[1] - e.success_pct[0],
            e.mean_steps[0],
            e.mean_steps[1],
            e.mean_steps[1] - e.mean_steps[0],
            e.episodes[0],
            e.episodes[1]
        );
        for b in e.bins.iter().take(5) {
            let _ = writeln!(
                s,
                "  θ [{}, {}): success {:.1}% -> {:.1}%, steps {:.2} -> {:.2}",
                b.low, b.high, b.success_pct[0], b.success_pct[1], b.mean_steps[0], b.mean_steps[1]
            );
        }
        if e.bins.len() > 5 {
            let _ = writeln!(s, "  … {} more θ bins changed", e.bins.len() - 5);
        }
    }
    for n in &d.notes {
        let _ = writeln!(s, "note: {n}");
    }
    s
}

/// One line naming every unchanged tree or row, if there are any.
fn unchanged<'a>(s: &mut String, what: &str, names: impl Iterator<Item = &'a str>) {
    let names: Vec<&str> = names.collect();
    if !names.is_empty() {
        let _ = writeln!(s, "{what} unchanged: {}", names.join(", "));
    }
}
