//! `tenon units DIR`: the work units a running, killed or sharded run has finished so far, and
//! the critical path on 1, 8 and 64 machines over them (the table a finished run's timings.md
//! ends with; a finished run deletes its units).

use crate::error::{Error, Result};
use crate::pipeline::units::times_on_file;
use crate::report::critical_path_md;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct UnitsArgs {
    /// A run directory whose `units/` holds work units (`tenon run` writes them as they finish).
    dir: PathBuf,
}

pub fn units(args: UnitsArgs) -> Result<()> {
    let units = super::shard::units_dir(&args.dir);
    if !units.is_dir() {
        return Err(Error::Usage(format!(
            "{}: no work units here (a run deletes them when it completes: its timings.md has this table)",
            units.display()
        )));
    }
    let times = times_on_file(&units)?;
    if times.is_empty() {
        return Err(Error::Usage(format!("{}: no unit has finished yet", units.display())));
    }
    print!("{}", critical_path_md(&times).trim_start());
    Ok(())
}
