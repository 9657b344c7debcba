//! `tenon recover`: a valid run file from a killed run's `.part`.

use crate::error::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct RecoverArgs {
    /// The partial file (`run.mcap.part`) of a killed run.
    part: PathBuf,
    /// Where to write the recovered file.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn recover(args: RecoverArgs) -> Result<()> {
    let report = crate::log::recover(&args.part, &args.output)?;
    match &report.truncated {
        Some((offset, reason)) => println!(
            "{}: kept {} messages on {} channels; the input stops at byte {offset}: {reason}",
            args.output.display(),
            report.messages,
            report.channels
        ),
        None => println!(
            "{}: the input was complete; copied {} messages on {} channels",
            args.output.display(),
            report.messages,
            report.channels
        ),
    }
    Ok(())
}
