//! `tenon check FILE`: validate and print the resolved scenario and its digest.

use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct CheckArgs {
    /// The scenario file.
    scenario: PathBuf,
    /// Resolve this profile (ci, quick, paper) before printing.
    #[arg(long)]
    profile: Option<String>,
}

pub fn check(args: CheckArgs) -> crate::Result<()> {
    let scenario = super::load(Some(&args.scenario), args.profile.as_deref())?;
    print!("{}", scenario.to_toml());
    println!("\n# digest: {}", scenario.digest());
    Ok(())
}
