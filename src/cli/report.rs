//! `tenon report RUN`: Table 1 and Figure 2 from a run file, without recomputing anything.

use crate::error::Result;
use crate::log::read_run;
use crate::report::{TableRow, figure2_png, figure2_series, figure2_svg, learner_of, table1, write_atomic, write_atomic_bytes};
use crate::scenario::Names;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReportArgs {
    /// A run.mcap, or the run directory holding it.
    run: PathBuf,
}

pub fn report(args: ReportArgs) -> Result<()> {
    let file = super::run_mcap(&args.run);
    let log = read_run(&file)?;
    let scenario = log.scenario()?;
    let names = Names::of(&scenario);
    let policies: Vec<_> = scenario.policy_names().into_iter().filter_map(|name| log.policy(name).ok()).collect();
    let sources = policies.iter().map(|p| (p.name.as_str(), &p.source)).collect();
    let mut rows = Vec::new();
    for row in &scenario.evaluation.policies {
        rows.push(TableRow { name: row.clone(), learner: learner_of(&names, &sources, row), tally: log.tally(row)? });
    }
    let md = table1(&scenario, &rows);
    let dir = file.parent().unwrap_or(std::path::Path::new("."));
    write_atomic(&dir.join("table1.md"), &md)?;
    if rows.iter().any(|r| r.tally.bins.len() > 1) {
        let series = figure2_series(&scenario, rows.iter().map(|r| (r.name.as_str(), &r.tally)));
        write_atomic(&dir.join("figure2.svg"), &figure2_svg(&series, scenario.evaluation.step_cap))?;
        write_atomic_bytes(&dir.join("figure2.png"), &figure2_png(&series, scenario.evaluation.step_cap))?;
    }
    print!("{md}");
    Ok(())
}
