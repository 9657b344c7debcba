//! `tenon run --stage S --shard K/N`, `--merge S` and `--resume DIR`: the run directory's work
//! units (`units/`) and the run they belong to (`units/run.json`), for schedulers that run one
//! stage's shards on many machines and for runs continued after a kill.

use crate::error::{Error, Result};
use crate::pipeline::{Discard, Shard, UnitPlan};
use crate::record::{Level, NullRecorder, Stage};
use crate::report::{UNITS_DIR, write_atomic};
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a run directory's units belong to: enough to continue the run with `--resume`.
#[derive(Debug, Serialize, Deserialize)]
pub struct UnitsConfig {
    /// The resolved scenario (`tenon check` prints the same text).
    pub scenario_toml: String,
    pub scenario_digest: String,
    pub profile: String,
    /// The log level every unit keeps its records at (`None`: `--log off`).
    pub level: Option<String>,
}

pub fn units_dir(dir: &Path) -> PathBuf {
    dir.join(UNITS_DIR)
}

fn config_path(dir: &Path) -> PathBuf {
    units_dir(dir).join("run.json")
}

/// Writes `units/run.json` for this run, or checks that the one there is this run's (the same
/// resolved scenario, profile and log level): shards of another run must not mix.
pub fn write_config(dir: &Path, scenario: &Scenario, profile: &str, level: Option<Level>) -> Result<()> {
    let config = UnitsConfig {
        scenario_toml: scenario.to_toml(),
        scenario_digest: scenario.digest(),
        profile: profile.to_string(),
        level: level.map(|l| l.name().to_string()),
    };
    let path = config_path(dir);
    if path.exists() {
        let there = read_config(dir)?;
        let same = (&there.scenario_digest, &there.profile, &there.level) == (&config.scenario_digest, &config.profile, &config.level);
        if !same {
            return Err(Error::Usage(format!(
                "{}: the units there belong to another run (scenario digest {}, profile {}, log {}); this one is {}, profile {}, log {}: choose another --out",
                path.display(),
                there.scenario_digest,
                there.profile,
                there.level.as_deref().unwrap_or("off"),
                config.scenario_digest,
                config.profile,
                config.level.as_deref().unwrap_or("off")
            )));
        }
        return Ok(());
    }
    std::fs::create_dir_all(units_dir(dir)).map_err(|e| Error::io(units_dir(dir), e))?;
    write_atomic(&path, &(serde_json::to_string_pretty(&config).expect("a config serialises") + "\n"))
}

/// The run whose units `dir` holds.
pub fn read_config(dir: &Path) -> Result<UnitsConfig> {
    let path = config_path(dir);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            Error::Usage(format!("--resume {}: no {} there: the directory holds no run to continue", dir.display(), path.display()))
        } else {
            Error::io(&path, e)
        }
    })?;
    serde_json::from_str(&text).map_err(|e| Error::RunFile {
        file: path.display().to_string(),
        offset: 0,
        expected: "the JSON of a run's units (scenario_toml, scenario_digest, profile, level)".into(),
        found: e.to_string(),
    })
}

/// The stage named on the command line, refusing `policy` (a few table look-ups, run wherever it
/// is needed, with no units to share out).
pub fn unit_stage(flag: &str, name: &str) -> Result<Stage> {
    match Stage::from_name(name) {
        Some(Stage::Policy) | None => {
            Err(Error::Usage(format!("{flag} {name}: expected one of learn, jtable, tree, eval (the stages with work units)")))
        }
        Some(stage) => Ok(stage),
    }
}

/// One shard of one stage: its units computed into `dir/units/<stage>/`, every earlier stage read
/// back from its units (so they must all be there: their merge ran).
pub fn run_shard(scenario: &Scenario, profile: &str, level: Option<Level>, dir: &Path, stage: Stage, shard: Shard) -> Result<()> {
    write_config(dir, scenario, profile, level)?;
    crate::pipeline::units::check_sharding(&units_dir(dir), stage, shard)?;
    let plan = UnitPlan::files(&units_dir(dir), &scenario.digest(), level).shard(stage, shard);
    let clock = std::time::Instant::now();
    crate::run_scenario_units(scenario, None, &plan, &mut Discard(level), &crate::pipeline::Quiet)?;
    let (read, computed) = plan.counts();
    let times = plan.times();
    let mine: Vec<String> = times.get(&stage).into_iter().flat_map(|t| &t.done).map(|(i, s)| format!("{i} ({s:.1} s)")).collect();
    println!(
        "shard {shard} of stage {}: {} unit(s) on file in {} [{}]; {computed} computed, {read} read back; {:.1} s",
        stage.name(),
        mine.len(),
        units_dir(dir).join(stage.name()).display(),
        mine.join(", "),
        clock.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `--merge STAGE` before the last stage: checks that every unit of every stage up to `stage` is
/// on file and of this run (naming any missing, foreign or duplicated unit), and prints and keeps
/// (`units/<stage>.merged`) the stage digests, which the next stage's shards build on.
pub fn merge_until(scenario: &Scenario, profile: &str, level: Option<Level>, dir: &Path, stage: Stage) -> Result<()> {
    write_config(dir, scenario, profile, level)?;
    let plan = UnitPlan::files(&units_dir(dir), &scenario.digest(), level).merge_only().until(stage);
    let out = crate::run_scenario_units(scenario, None, &plan, &mut NullRecorder, &crate::pipeline::Quiet)?;
    let digests: std::collections::BTreeMap<&String, &String> =
        out.digests.iter().filter(|(name, _)| Stage::of_digest(name).is_some_and(|s| s <= stage)).collect();
    let marker = units_dir(dir).join(format!("{}.merged", stage.name()));
    write_atomic(&marker, &(serde_json::to_string_pretty(&digests).expect("digests serialise") + "\n"))?;
    let (read, _) = plan.counts();
    println!("merged stages up to {}: {read} unit(s), every one on file and of this run -> {}", stage.name(), marker.display());
    for (name, digest) in digests {
        println!("  {name} {digest}");
    }
    Ok(())
}
