//! `tenon run`: the whole experiment, into a run directory.

use super::progress::Bars;
use crate::audit::stage_digest_rows;
use crate::error::Result;
use crate::log::{McapRecorder, RunMetadata, read_run};
use crate::pipeline::{Progress, UnitPlan};
use crate::record::{NullRecorder, Recorder};
use crate::report::{RunDir, golden_digests, table_rows, table1, timings_md, write_run_dir};
use crate::scenario::declared_profiles;
use clap::Args;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Args)]
pub struct RunArgs {
    /// Scenario file; default: the embedded scenario.
    scenario: Option<PathBuf>,
    /// Budget profile (ci, quick, paper); default: `quick` if the file has it.
    #[arg(long)]
    profile: Option<String>,
    /// Override one value after the profile, e.g. `--set trees.p4-M1.uct_c=2000 --set seed=7`
    /// (KEY a dotted path as in a profile, VALUE a TOML value; repeatable, later ones win). The
    /// resolved scenario, its digest and the log's metadata include it.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Run directory; default: runs/<scenario>-<profile>-<seed>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (results are identical for any value); default: all cores.
    #[arg(long)]
    threads: Option<usize>,
    /// How much goes into run.mcap: full, episodes, summary, or off (no file).
    #[arg(long, default_value = "episodes", value_parser = super::parse_log)]
    log: super::LogChoice,
    /// Take the policies and J tables from this earlier run (a run directory or run.mcap) and run
    /// only the trees and the evaluation; the scenario may differ from that run's only in
    /// [trees], [replanners] and [evaluation]. Digests equal those of a full run.
    #[arg(long)]
    reuse: Option<PathBuf>,
    /// With --reuse: the first stage to run. `tree` reuses the policies and J tables; `jtable`
    /// reuses only the policies, so [jtables] and [policy_sets] may differ too (not with
    /// jtables.fallback = "q", which needs the learners' Q tables)
    #[arg(long, requires = "reuse", value_parser = ["jtable", "tree"])]
    from: Option<String>,
    /// A published run (`tenon publish`, e.g. golden/peg_in_hole.paper.json) this run must equal
    /// bit for bit: refused before it starts if the resolved scenario is not the published one;
    /// the first stage digest that differs is said on stderr as soon as it is known; after the
    /// run, every stage digest is compared (exit 3 naming the stages that differ).
    #[arg(long, value_name = "GOLDEN.json")]
    expect: Option<PathBuf>,
    /// Replace the run already in `--out` (its files are removed first). Without it, a directory
    /// that holds a finished or killed run is refused.
    #[arg(long)]
    force: bool,
    /// Continue the killed run in DIR: the work units it finished (DIR/units/) are kept, the
    /// others run, and the run directory is written as an uninterrupted run would have written it
    /// (the scenario, profile and log level are the killed run's).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenario", "profile", "overrides", "out", "reuse", "force", "stage", "merge", "log"])]
    resume: Option<PathBuf>,
    /// With --shard: run only this stage's share of work units (learn, jtable, tree or eval) into
    /// --out's units/, reading every earlier stage from its units. Nothing else is written.
    #[arg(long, requires_all = ["shard", "out"], conflicts_with_all = ["reuse", "expect", "force"])]
    stage: Option<String>,
    /// With --stage: this process's share, K/N (K counted from 0): the units whose index is K
    /// modulo N.
    #[arg(long, requires = "stage", value_parser = crate::pipeline::Shard::parse)]
    shard: Option<crate::pipeline::Shard>,
    /// Merge the shards of every stage up to STAGE in --out (every unit must be on file and of
    /// this run). `--merge eval` writes the run directory, byte for byte what one `tenon run` in
    /// one process writes.
    #[arg(long, value_name = "STAGE", requires = "out", conflicts_with_all = ["reuse", "force", "stage"])]
    merge: Option<String>,
    /// Test hook: after every log flush, append the number of messages on disk to this file.
    #[arg(long, hide = true)]
    flush_trace: Option<PathBuf>,
}

pub fn run(args: RunArgs) -> Result<()> {
    let (scenario, profile_name, level) = match &args.resume {
        Some(dir) => {
            let config = super::shard::read_config(dir)?;
            let label = format!("{}: scenario_toml", super::shard::units_dir(dir).join("run.json").display());
            let scenario = crate::load_scenario_str(&config.scenario_toml, &label, None)?;
            let level = match config.level.as_deref() {
                None => None,
                Some(name) => Some(
                    crate::record::Level::from_name(name)
                        .ok_or_else(|| crate::Error::Usage(format!("{label}: unknown log level `{name}`")))?,
                ),
            };
            (scenario, config.profile, level)
        }
        None => {
            let text = super::scenario_text(args.scenario.as_deref())?;
            let profile =
                args.profile.clone().or_else(|| declared_profiles(&text).contains(&"quick".to_string()).then(|| "quick".to_string()));
            let scenario = super::load(args.scenario.as_deref(), profile.as_deref(), &args.overrides)?;
            (scenario, profile.unwrap_or_else(|| "base".into()), args.log.0)
        }
    };
    let dir = match (&args.resume, &args.out) {
        (Some(dir), _) | (None, Some(dir)) => dir.clone(),
        (None, None) => PathBuf::from(format!("runs/{}-{}-{}", scenario.name, profile_name, scenario.seed)),
    };
    let merge = match args.merge.as_deref() {
        Some(name) => Some(super::shard::unit_stage("--merge", name)?),
        None => None,
    };
    if let (Some(stage), Some(shard)) = (&args.stage, args.shard) {
        let stage = super::shard::unit_stage("--stage", stage)?;
        let (pool, _) = super::thread_pool(args.threads)?;
        return pool.install(|| super::shard::run_shard(&scenario, &profile_name, level, &dir, stage, shard));
    }
    if let Some(stage) = merge
        && stage != crate::record::Stage::Eval
    {
        let (pool, _) = super::thread_pool(args.threads)?;
        return pool.install(|| super::shard::merge_until(&scenario, &profile_name, level, &dir, stage));
    }
    let reused = match &args.reuse {
        Some(path) => {
            let file = super::run_mcap(path);
            let log = read_run(&file)?;
            let first = args.from.as_deref().and_then(crate::record::Stage::from_name).unwrap_or(crate::record::Stage::Tree);
            let upstream = crate::audit::upstream(&log, &file.display().to_string(), &scenario, first)?;
            let digest = log.digests().remove("run").unwrap_or_else(|| "?".into());
            Some((upstream, format!("{} (run digest {digest})", file.display())))
        }
        None => None,
    };
    let expected = match &args.expect {
        Some(path) => Some((path, published_digests(path, &scenario)?)),
        None => None,
    };
    // Everything that can refuse the run is checked before the claim, which may clear `dir`.
    let (pool, threads) = super::thread_pool(args.threads)?;
    if let Some(source) = &args.reuse
        && same_dir(&super::run_mcap(source), &dir)
    {
        return Err(crate::Error::Usage(format!(
            "--reuse {}: the run to reuse is in --out {}, which the new run would replace; choose another --out",
            source.display(),
            dir.display()
        )));
    }
    // Held until the run directory is complete: no second writer, no mix of two runs' files. A
    // resumed or merged run keeps the units it continues from.
    let continuing = args.resume.is_some() || merge.is_some();
    let claim = if continuing { RunDir::claim_to_continue(&dir)? } else { RunDir::claim(&dir, args.force)? };
    super::shard::write_config(&dir, &scenario, &profile_name, level)?;
    let units = UnitPlan::files(&super::shard::units_dir(&dir), &scenario.digest(), level);
    let units = if merge.is_some() { units.merge_only() } else { units };
    let mcap_path = dir.join("run.mcap");
    let mut mcap = match level {
        Some(level) => {
            let meta = RunMetadata {
                scenario_toml: scenario.to_toml(),
                scenario_digest: scenario.digest(),
                seed: scenario.seed,
                profile: profile_name.clone(),
                level,
                reused_from: reused.as_ref().map(|(_, source)| source.clone()),
            };
            let mut recorder = McapRecorder::create(&mcap_path, &meta)?;
            if let Some(trace) = &args.flush_trace {
                recorder.trace_flushes(trace)?;
            }
            Some(recorder)
        }
        None => None,
    };
    let clock = std::time::Instant::now();
    let bars = Bars::new();
    let bars = Watch {
        bars: &bars,
        expected: expected.as_ref().map(|(path, published)| (path.as_path(), published)),
        told: AtomicBool::new(false),
    };
    let out = pool.install(|| {
        let rec: &mut (dyn Recorder + Send) = match &mut mcap {
            Some(m) => m,
            None => &mut NullRecorder,
        };
        crate::run_scenario_units(&scenario, reused.map(|(upstream, _)| upstream), &units, rec, &bars)
    })?;
    if let Some(m) = mcap {
        m.finish()?;
    }
    let mut out = out;
    out.timings.push(crate::pipeline::StageTiming {
        stage: crate::pipeline::TOTAL_ROW.into(),
        wall_s: clock.elapsed().as_secs_f64(),
        transitions: out.timings.iter().map(|t| t.transitions).sum(),
        physics_steps: out.timings.iter().map(|t| t.physics_steps).sum(),
        hold_caps: out.timings.iter().map(|t| t.hold_caps).sum(),
        remembered: out.timings.iter().map(|t| t.remembered).sum(),
        alone_steps: out.timings.iter().map(|t| t.alone_steps).sum(),
        cpu_s: crate::pipeline::process_cpu_seconds(),
        // Each stage restarts the peak, so the run's is the largest of theirs and the log's.
        peak_memory_bytes: out.timings.iter().map(|t| t.peak_memory_bytes).max().unwrap_or(0).max(crate::pipeline::peak_memory_bytes()),
    });
    let peak = out.timings.last().map_or(0, |t| t.peak_memory_bytes);
    write_run_dir(&dir, &scenario, &out, threads, peak)?;
    super::render::run_figure1(&scenario, &out, &dir)?;
    claim.finish_units()?;
    let (read, computed) = units.counts();
    if continuing {
        println!("{read} work unit(s) read back from {}, {computed} computed", super::shard::units_dir(&dir).display());
    }
    println!("{} ({} profile, seed {}) -> {}", scenario.name, profile_name, scenario.seed, dir.display());
    if let Some(source) = &args.reuse {
        match args.from.as_deref() {
            Some("jtable") => println!("policies reused from {} (learn stage not run)", source.display()),
            _ => println!("policies and J tables reused from {} (learn and J-table stages not run)", source.display()),
        }
    }
    let unread: Vec<&str> = out.names.unread_trees().collect();
    if !unread.is_empty() {
        println!("not searched, as no row of the evaluation or of Figure 1 reads them: {}", unread.join(", "));
    }
    println!();
    println!("{}", table1(&scenario, &table_rows(&out)));
    println!("{}", timings_md(&out.timings, threads, peak));
    println!("run digest {}", out.digests["run"]);
    match expected {
        Some((path, published)) => compare_published(path, &published, &out.digests),
        None => Ok(()),
    }
}

/// The stage digests of the published run in `path`; refused (exit 2) if the file is no golden
/// file or was published from another resolved scenario, which could never match.
fn published_digests(path: &std::path::Path, scenario: &crate::Scenario) -> Result<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
    let bad = |what: String| crate::Error::Usage(format!("--expect {}: expected {what}", path.display()));
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("a golden JSON file (tenon publish), found: {e}")))?;
    let digests = golden_digests(&json).map_err(|what| bad(what.to_string()))?;
    if digests["scenario"] != scenario.digest() {
        return Err(bad(format!(
            "this run's resolved scenario; it was published from scenario digest {} ({}), this run's is {}: {}",
            digests["scenario"],
            json.get("source").and_then(|s| s.as_str()).unwrap_or("source not given"),
            scenario.digest(),
            published_changes(path, &json, scenario)?
        )));
    }
    Ok(digests)
}

/// The keys in which `scenario` differs from the one a golden file was published from, as a
/// sentence; a golden file without the scenario (from before `tenon publish` kept it) gets the
/// list of things that could differ.
fn published_changes(path: &std::path::Path, json: &serde_json::Value, scenario: &crate::Scenario) -> Result<String> {
    let Some(text) = json.get("scenario_toml").and_then(|t| t.as_str()) else {
        return Ok("another scenario file, profile, seed or --set".into());
    };
    let published = crate::load_scenario_str(text, &format!("{}: scenario_toml", path.display()), None)?;
    let show = crate::audit::KeyChange::show;
    let changes: Vec<String> = crate::audit::scenario_changes(&published, scenario)
        .iter()
        .map(|c| format!("{} = {} published, {} here", c.key, show(&c.a), show(&c.b)))
        .collect();
    Ok(format!("{} key(s) differ: {}", changes.len(), changes.join("; ")))
}

/// Ok if every stage digest equals the published one; else a divergence naming them.
fn compare_published(
    path: &std::path::Path,
    published: &std::collections::BTreeMap<String, String>,
    got: &std::collections::BTreeMap<String, String>,
) -> Result<()> {
    let differ: Vec<_> = stage_digest_rows(published, got).into_iter().filter(|row| !row.same()).collect();
    if differ.is_empty() {
        println!("matches the published run {} bit for bit ({} stage digests)", path.display(), published.len());
        return Ok(());
    }
    let side = |d: &Option<String>| d.clone().unwrap_or_else(|| "(none)".into());
    let lines: Vec<String> =
        differ.iter().map(|row| format!("  {}: published {}, this run {}", row.stage, side(&row.a), side(&row.b))).collect();
    Err(crate::Error::Divergence(format!(
        "differs from the published run {} in {} of {} stage digests:\n{}",
        path.display(),
        differ.len(),
        published.len(),
        lines.join("\n")
    )))
}

/// The run's progress bars, and with `--expect` the published digests: the first stage digest
/// that differs from its published one is said at once (the run cannot match any more), not
/// only when the run ends, which for the paper profile is most of an hour later.
struct Watch<'a> {
    bars: &'a Bars,
    expected: Option<(&'a std::path::Path, &'a std::collections::BTreeMap<String, String>)>,
    told: AtomicBool,
}

impl Progress for Watch<'_> {
    fn stage(&self, name: &str, total: u64) {
        self.bars.stage(name, total);
    }
    fn advance(&self, n: u64) {
        self.bars.advance(n);
    }
    fn finish_stage(&self) {
        self.bars.finish_stage();
    }
    fn digest(&self, stage: &str, digest: &str) {
        let Some((path, published)) = self.expected else { return };
        let was = published.get(stage).map(String::as_str);
        if was != Some(digest) && !self.told.swap(true, Ordering::Relaxed) {
            let was = was.unwrap_or("(none)");
            self.bars.println(&format!(
                "tenon: {stage} differs from the published run {} (published {was}, this run {digest}): this run cannot match it; \
                 it goes on to the end, which names every stage that differs (Ctrl-C stops it)",
                path.display()
            ));
        }
    }
}

/// Whether the run file `file` sits in directory `dir` (both resolved; a `dir` that does not exist
/// yet holds nothing).
fn same_dir(file: &std::path::Path, dir: &std::path::Path) -> bool {
    let parent = file.parent().map(|p| if p.as_os_str().is_empty() { std::path::Path::new(".") } else { p });
    match (parent.and_then(|p| p.canonicalize().ok()), dir.canonicalize().ok()) {
        (Some(a), Some(b)) => a == b,
        _ => false,
    }
}
