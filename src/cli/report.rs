//! `tenon report RUN`: Table 1 from a run file, without recomputing anything.

use crate::error::Result;
use crate::log::read_run;
use crate::report::{table1, write_atomic};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReportArgs {
    /// A run.mcap, or the run directory holding it.
    run: PathBuf,
}

pub fn report(args: ReportArgs) -> Result<()> {
    let file = if args.run.is_dir() { args.run.join("run.mcap") } else { args.run.clone() };
    let log = read_run(&file)?;
    let scenario = log.scenario()?;
    let mut rows = Vec::new();
    for row in &scenario.evaluation.policies {
        rows.push((row.clone(), log.tally(row)?));
    }
    let md = table1(&rows, scenario.evaluation.step_cap);
    let target = file.parent().unwrap_or(std::path::Path::new(".")).join("table1.md");
    write_atomic(&target, &md)?;
    print!("{md}");
    Ok(())
}
