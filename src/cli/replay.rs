//! `tenon replay RUN.mcap`: re-run from the logged scenario and seed; exit 0 iff every logged
//! record is reproduced bit for bit, else exit 3 with the first divergent record.

use super::progress::Bars;
use crate::audit::{replay as replay_run, replay_stage, spot_check};
use crate::error::{Error, Result};
use crate::log::read_run_partial;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ReplayArgs {
    /// A run.mcap (or a killed run's run.mcap.part), or the run directory holding it.
    run: PathBuf,
    /// Instead of a full replay: re-simulate N logged transitions (chosen by a seeded stream),
    /// each on its own from its logged input. Needs a `--log full` run of a noise-free model.
    #[arg(long)]
    spot: Option<usize>,
    /// Replay one stage from its logged inputs (the log's policies, J tables and trees stand in
    /// for the stages before it): learn, tree or eval.
    #[arg(long, value_parser = super::parse_stage)]
    stage: Option<crate::record::Stage>,
    /// Seed of the spot-check sample.
    #[arg(long, default_value_t = 0)]
    spot_seed: u64,
    /// Worker threads (the result is the same for any value); default: all cores.
    #[arg(long)]
    threads: Option<usize>,
}

fn run_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        let done = path.join("run.mcap");
        if done.exists() { done } else { path.join("run.mcap.part") }
    } else {
        path.to_path_buf()
    }
}

pub fn replay(args: ReplayArgs) -> Result<()> {
    let file = run_file(&args.run);
    let log = read_run_partial(&file)?;
    if let Some(n) = args.spot {
        let report = spot_check(&log, n, args.spot_seed)?;
        println!(
            "spot check of {}: {} of {} logged transitions re-simulated from their logged inputs",
            file.display(),
            report.checked,
            report.candidates
        );
        if report.mismatches.is_empty() {
            println!("bit-exact: next state, discrete outcome and cost equal in all {}", report.checked);
            return Ok(());
        }
        for m in &report.mismatches {
            println!("  differs: {m}");
        }
        return Err(Error::Divergence(format!("{} of {} spot-checked transitions differ", report.mismatches.len(), report.checked)));
    }
    let (pool, _) = super::thread_pool(args.threads)?;
    let bars = Bars::new();
    let report = match args.stage {
        Some(stage) => pool.install(|| replay_stage(&log, stage, &bars))?,
        None => pool.install(|| replay_run(&log, &bars))?,
    };
    let level = log.metadata.get("level").cloned().unwrap_or_default();
    let what = args.stage.map_or(String::new(), |s| format!(" (stage {} from its logged inputs)", s.name()));
    println!("replay of {}{what} ({} level, seed {})", file.display(), level, log.metadata.get("seed").map_or("?", String::as_str));
    if let Some(why) = &report.incomplete {
        println!("the file is partial: {why}");
    }
    let Some(d) = &report.divergence else {
        println!(
            "bit-exact: {} of {} logged records reproduced; {} stage digests matched{}",
            report.matched,
            report.logged,
            report.digests_matched.len(),
            if report.incomplete.is_some() { " (everything the partial file holds)" } else { "" }
        );
        return match &report.incomplete {
            Some(why) => Err(Error::Incomplete(format!("verified, but incomplete: {} holds part of a run ({why})", file.display()))),
            None => Ok(()),
        };
    };
    println!("DIVERGED at record {} of {} (the first {} match)", d.index, report.logged, report.matched);
    println!("  stage    {}", d.stage);
    println!("  channel  {} (message {} of that channel)", d.topic, d.topic_index);
    if let Some(offset) = d.offset {
        println!("  offset   byte {offset}");
    }
    println!("  field    {}", d.field);
    println!("  logged   {}", d.logged);
    println!("  replayed {}", d.replayed);
    let dir = file.parent().unwrap_or(Path::new("."));
    let scenario_out = dir.join("replay-scenario.toml");
    std::fs::write(&scenario_out, log.metadata.get("scenario_toml").cloned().unwrap_or_default())
        .map_err(|e| Error::io(&scenario_out, e))?;
    let again = dir.join("replay");
    println!("reproduce: tenon run {} --log {level} --out {}", scenario_out.display(), again.display());
    println!("  then:    tenon diff {} {}", file.display(), again.join("run.mcap").display());
    Err(Error::Divergence(format!("replay diverged from {} at record {} ({} {})", file.display(), d.index, d.topic, d.field)))
}
