//! `tenon compare RUN RUN…`: the runs' Table 1 rows side by side, headed by the settings in
//! which the runs differ — the summary of a sweep.

use crate::audit::{differing_keys, settings};
use crate::error::Result;
use crate::log::read_run;
use crate::report::{Column, Comparison, comparison_md};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct CompareArgs {
    /// Two or more finished runs (run.mcap files or the run directories holding them).
    #[arg(num_args = 2.., required = true)]
    runs: Vec<PathBuf>,
}

pub fn compare(args: CompareArgs) -> Result<()> {
    let mut runs = Vec::new();
    for path in &args.runs {
        let log = read_run(&super::run_mcap(path))?;
        let scenario = log.scenario()?;
        let rows = scenario.evaluation.policies.iter().map(|name| Ok((name.clone(), log.tally(name)?))).collect::<Result<Vec<_>>>()?;
        runs.push((path.display().to_string(), log.digests().remove("run"), settings(&scenario), rows));
    }
    let keys = differing_keys(&runs.iter().map(|r| &r.2).collect::<Vec<_>>());
    let columns = runs
        .into_iter()
        .map(|(label, run_digest, set, rows)| Column {
            label,
            run_digest,
            settings: keys.iter().map(|k| set.get(k).cloned()).collect(),
            rows,
        })
        .collect();
    print!("{}", comparison_md(&Comparison { keys, columns }));
    Ok(())
}
