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
    /// Override one value after the profile, e.g. `--set trees.p4-M1.uct_c=2000` (KEY a dotted
    /// path as in a profile, VALUE a TOML value; repeatable, later ones win).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

pub fn check(args: CheckArgs) -> crate::Result<()> {
    let scenario = super::load(Some(&args.scenario), args.profile.as_deref(), &args.overrides)?;
    print!("{}", scenario.to_toml());
    println!("\n# digest: {}", scenario.digest());
    Ok(())
}
