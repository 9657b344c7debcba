//! `tenon publish RUN`: a finished run's rounded Table 1 and exact stage digests as a golden
//! JSON file (`golden/<scenario>.<profile>.json`), the file `tenon run --expect` checks a rerun
//! against, with the resolved scenario it ran. Read from the log; nothing is recomputed.

use crate::error::{Error, Result};
use crate::log::read_run;
use crate::report::{golden_of, write_atomic};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct PublishArgs {
    /// A finished run: its run directory or run.mcap.
    run: PathBuf,
    /// Where to write the JSON; default: stdout.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn publish(args: PublishArgs) -> Result<()> {
    let file = super::run_mcap(&args.run);
    let log = read_run(&file)?;
    let scenario = log.scenario()?;
    let digests = log.digests();
    if !digests.contains_key("run") {
        return Err(Error::Usage(format!("{}: no `run` digest: only a finished run can be published", file.display())));
    }
    if let Some(source) = log.metadata.get("reused_from") {
        return Err(Error::Usage(format!(
            "{}: reused {source}; a published run must run every stage itself (rerun without --reuse)",
            file.display()
        )));
    }
    let profile = log.metadata.get("profile").cloned().unwrap_or_else(|| "base".into());
    let tallies = scenario.evaluation.policies.iter().map(|row| log.tally(row)).collect::<Result<Vec<_>>>()?;
    let rows: Vec<(&str, &crate::eval::Tally)> = scenario.evaluation.policies.iter().map(String::as_str).zip(&tallies).collect();
    let mut golden = golden_of(&scenario, &profile, &rows, &digests);
    // The resolved scenario itself, so that `--expect` can name the keys a rerun changed.
    golden["scenario_toml"] = serde_json::Value::String(scenario.to_toml());
    let json = serde_json::to_string_pretty(&golden).expect("golden JSON serialises") + "\n";
    match &args.out {
        Some(path) => {
            write_atomic(path, &json)?;
            eprintln!("wrote {} (run digest {})", path.display(), digests["run"]);
        }
        None => print!("{json}"),
    }
    Ok(())
}
