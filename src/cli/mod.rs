//! The `tenon` command line: argument parsing, dispatch, exit codes. One subcommand per file;
//! no algorithm code lives here.

mod check;
mod compare;
mod diff;
mod progress;
mod publish;
mod recover;
mod render;
mod replay;
mod report;
mod run;
mod shard;
mod tree;
mod units;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The embedded default scenario (used when `tenon run` is given no file).
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/peg_in_hole.toml");
pub const DEFAULT_SCENARIO_LABEL: &str = "scenarios/peg_in_hole.toml (embedded)";

const EXIT_CODES: &str = "Exit codes:
  0  success
  1  error (file system, log writer)
  2  usage or invalid input (a scenario or run file with a problem; the message names the file, line/offset and field)
  3  divergence (a replay, or a run checked with --expect against a published run, found a difference)
  4  verified, but incomplete (a replay matched every record of a partial or recovered file)";

#[derive(Parser)]
#[command(name = "tenon", version, about = "Bit-reproducible Bayesian RL: robust Q-learning, history MCTS with a Bayesian leaf, evaluation, MCAP logs", after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Learn, build J tables, search the trees, evaluate, and write the run directory.
    Run(run::RunArgs),
    /// Validate a scenario; print the resolved scenario and its digest.
    Check(check::CheckArgs),
    /// Re-run a logged run from its own scenario and seed; exit 0 iff bit-exact, else 3 and the first divergent record.
    Replay(replay::ReplayArgs),
    /// What changed between two runs: scenario, stage digests, first divergent transition, trees, evaluation.
    Diff(diff::DiffArgs),
    /// Show a logged search tree: N, Q per action, posterior over θ cells, the leaf's choice.
    Tree(tree::TreeArgs),
    /// Table 1, Figure 2 and report.html (figures, timings, a tree explorer) from a run file, written beside it.
    Report(report::ReportArgs),
    /// Several runs' Table 1 rows side by side, headed by the settings in which they differ (a sweep's summary).
    Compare(compare::CompareArgs),
    /// Figure 1: the peg's trajectory over the workpiece for a few θ (SVG and PNG).
    Render(render::RenderArgs),
    /// A valid run file from a killed run's `.part` file: every complete record, re-indexed.
    Recover(recover::RecoverArgs),
    /// A finished run's rounded Table 1 and exact digests as a golden JSON file, for `tenon run --expect`.
    Publish(publish::PublishArgs),
    /// The work units a running, killed or sharded run has finished, and the critical path on 1, 8 and 64 machines.
    Units(units::UnitsArgs),
}

/// Parses the command line, runs the command, and maps errors to the exit-code table.
pub fn main() -> ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Check(args) => check::check(args),
        Command::Tree(args) => tree::tree(args),
        Command::Replay(args) => replay::replay(args),
        Command::Diff(args) => diff::diff(args),
        Command::Compare(args) => compare::compare(args),
        Command::Report(args) => report::report(args),
        Command::Render(args) => render::render(args),
        Command::Recover(args) => recover::recover(args),
        Command::Publish(args) => publish::publish(args),
        Command::Units(args) => units::units(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// Rust ignores SIGPIPE, so a print to a closed pipe (`tenon tree RUN | head`) panics. A command
/// line tool should end quietly there, as `cat` does: the signal's default action. A run killed
/// this way leaves its `.part` file, as any kill does.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The run file a RUN argument names: a run directory means its `run.mcap`.
fn run_mcap(path: &std::path::Path) -> std::path::PathBuf {
    if path.is_dir() { path.join("run.mcap") } else { path.to_path_buf() }
}

/// The text of the named scenario file, or of the embedded default.
fn scenario_text(path: Option<&std::path::Path>) -> crate::Result<String> {
    match path {
        Some(p) => crate::scenario::read_text(p),
        None => Ok(DEFAULT_SCENARIO.to_string()),
    }
}

/// Loads the named scenario file, or the embedded default, under `profile` and then the
/// `--set` overrides.
fn load(path: Option<&std::path::Path>, profile: Option<&str>, overrides: &[String]) -> crate::Result<crate::Scenario> {
    let text = scenario_text(path)?;
    let label = path.map_or_else(|| DEFAULT_SCENARIO_LABEL.to_string(), |p| p.display().to_string());
    crate::load_scenario_str_with(&text, &label, profile, overrides)
}

/// The most worker threads a command accepts: far above any useful count on one machine, far
/// below what would exhaust it.
const MAX_THREADS: usize = 256;

/// The worker pool for `--threads` (default: all cores); results are the same for any count.
fn thread_pool(threads: Option<usize>) -> crate::Result<(rayon::ThreadPool, usize)> {
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !(1..=MAX_THREADS).contains(&threads) {
        return Err(crate::Error::Usage(format!("--threads: expected a number from 1 to {MAX_THREADS}, found {threads}")));
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| crate::Error::Usage(e.to_string()))?;
    Ok((pool, threads))
}

/// A `--stage` value: a stage's name (`plan`, `policies` and `jtables` are the names of log
/// format 1).
fn parse_stage(name: &str) -> Result<crate::record::Stage, String> {
    let name = match name {
        "plan" => "tree",
        "policies" => "policy",
        "jtables" => "jtable",
        other => other,
    };
    crate::record::Stage::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = crate::record::Stage::ALL.iter().map(|s| s.name()).collect();
        format!("expected one of {}", names.join(", "))
    })
}

/// A `--log` value: a level, or `off` (no file).
#[derive(Clone, Copy, Debug)]
struct LogChoice(Option<crate::record::Level>);

fn parse_log(name: &str) -> Result<LogChoice, String> {
    match name {
        "off" => Ok(LogChoice(None)),
        other => crate::record::Level::from_name(other)
            .map(|l| LogChoice(Some(l)))
            .ok_or_else(|| "expected full, episodes, summary or off".to_string()),
    }
}
