//! `tenon render`, and Figure 1 for `tenon run`: the peg's trajectory over the workpiece for a
//! few θ, under the built-in force-feedback controller, a policy from a run file, or (in a run)
//! any Table 1 row.

use crate::error::{Error, Result};
use crate::eval::{OnDiscrete, OnState, trajectory};
use crate::grid::ThetaGrid;
use crate::log::read_run;
use crate::model::peg_in_hole::force_feedback;
use crate::model::{Describe, Model, Outcome, PegInHole, PegState};
use crate::pipeline::{RunOutput, controller_for};
use crate::report::{Panel, figure1_svg, write_figure};
use crate::rng::Stream;
use crate::scenario::{Initial, Scenario};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct RenderArgs {
    /// Scenario file; default: the run's own scenario (with --run), else the embedded one.
    scenario: Option<PathBuf>,
    /// A run.mcap, or the run directory holding it, whose stationary policies can be drawn.
    #[arg(long)]
    run: Option<PathBuf>,
    /// `force-feedback` (built in) or the name of a stationary policy in the run.
    #[arg(long, default_value = "force-feedback")]
    policy: String,
    /// θ values in millimetres, comma-separated.
    #[arg(long, default_value = "-1.5,0,1.5", allow_hyphen_values = true)]
    theta_mm: String,
    /// Where figure1.svg and figure1.png go; default: the run's directory, else runs/render.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also print every step of each episode: the action taken, the tip pose, the wrench and the
    /// state's bins — what a policy saw where it loops.
    #[arg(long)]
    trace: bool,
}

/// One drawn episode.
pub struct Drawn {
    pub row: String,
    pub theta: f64,
    pub states: Vec<PegState>,
    pub outcome: Outcome,
    pub handover: Option<crate::learn::Handover>,
}

fn peg_model(scenario: &Scenario) -> Result<PegInHole> {
    PegInHole::of(scenario).ok_or_else(|| Error::Usage(format!("render draws the peg-in-hole model; `{}` is another model", scenario.name)))
}

pub fn render(args: RenderArgs) -> Result<()> {
    let run_file = args.run.as_deref().map(super::run_mcap);
    let log = run_file.as_deref().map(read_run).transpose()?;
    let scenario = match (&args.scenario, &log) {
        (Some(path), _) => crate::load_scenario(path, None)?,
        (None, Some(log)) => log.scenario()?,
        (None, None) => super::load(None, None, &[])?,
    };
    let model = peg_model(&scenario)?;
    let policy = match (args.policy.as_str(), &log) {
        ("force-feedback", _) => None,
        (name, Some(log)) => Some(log.policy(name)?),
        (name, None) => return Err(Error::Usage(format!("--policy {name}: give --run RUN.mcap to draw a learned policy"))),
    };
    let thetas: Vec<f64> = args
        .theta_mm
        .split(',')
        .map(|t| {
            t.trim().parse::<f64>().map(|mm| mm * 1e-3).map_err(|_| Error::Usage(format!("--theta-mm: expected numbers, found `{t}`")))
        })
        .collect::<Result<_>>()?;
    // The one controller both the episode and its trace read: a stationary policy acts on the
    // discrete state, the built-in force feedback on the continuous one.
    let act = |x: &PegState| match &policy {
        Some(p) => p.act(model.discretize(x)),
        None => force_feedback(x),
    };
    let start = model.initial(Initial::Start, 0.0, &mut Stream::derive(scenario.seed, "render", "start", 0));
    let mut drawn = Vec::new();
    for (k, theta) in thetas.iter().enumerate() {
        let mut rng = Stream::derive(scenario.seed, "render", &args.policy, k as u64);
        let cap = scenario.evaluation.step_cap;
        let (states, outcome) = trajectory(&model, *theta, &start, cap, &mut rng, &mut OnState(&act));
        if args.trace {
            print!("{}", trace_table(&model, *theta, &states, outcome, act));
        }
        drawn.push(Drawn { row: args.policy.clone(), theta: *theta, states, outcome, handover: None });
    }
    let dir =
        args.out.or_else(|| run_file.as_ref().and_then(|r| r.parent().map(PathBuf::from))).unwrap_or_else(|| PathBuf::from("runs/render"));
    write_figure1(&model, &drawn, &dir, thetas.len())
}

/// Figure 1 of a finished run: the scenario's `evaluation.figure1` rows × θ, under the run's own
/// controllers. Does nothing for other models or without a `figure1` section.
pub fn run_figure1(scenario: &Scenario, out: &RunOutput, dir: &Path) -> Result<()> {
    let (Ok(model), Some(spec)) = (peg_model(scenario), &scenario.evaluation.figure1) else { return Ok(()) };
    let grid = ThetaGrid::of(&scenario.theta);
    let start = model.initial(scenario.evaluation.start, 0.0, &mut Stream::derive(scenario.seed, "figure1", "start", 0));
    let mut drawn = Vec::new();
    for row in &spec.policies {
        for (k, theta) in spec.theta.iter().enumerate() {
            let mut driver = OnDiscrete(controller_for(out, &grid, row));
            driver.0.begin();
            let mut rng = Stream::derive(scenario.seed, "figure1", row, k as u64);
            let (states, outcome) = trajectory(&model, *theta, &start, scenario.evaluation.step_cap, &mut rng, &mut driver);
            drawn.push(Drawn { row: row.clone(), theta: *theta, states, outcome, handover: driver.0.handover() });
        }
    }
    write_figure1(&model, &drawn, dir, spec.theta.len())
}

/// One episode step by step: each state, its bins and the action the policy takes there.
fn trace_table(model: &PegInHole, theta: f64, states: &[PegState], outcome: Outcome, act: impl Fn(&PegState) -> u32) -> String {
    let names = model.actions();
    let mut out = format!(
        "θ = {:+.2} mm, {} after {} steps\nstep  tip x mm  tip y mm  angle °    fx N    fy N   τ mN·m  bins x y φ fx fy τ  state  action\n",
        theta * 1e3,
        outcome.name(),
        states.len() - 1
    );
    for (t, x) in states.iter().enumerate() {
        let s = model.discretize(x);
        let bins = model.grid().decode(s).iter().map(|b| b.to_string()).collect::<Vec<_>>().join(" ");
        let action = if t + 1 < states.len() { names[act(x) as usize] } else { "-" };
        out.push_str(&format!(
            "{t:>4}  {:>8.3}  {:>8.3}  {:>7.2}  {:>6.3}  {:>6.3}  {:>7.2}  {bins:>18}  {s:>5}  {action}\n",
            x.peg[0] * 1e3,
            x.peg[1] * 1e3,
            x.peg[2].to_degrees(),
            x.wrench[0],
            x.wrench[1],
            x.wrench[2] * 1e3,
        ));
    }
    out
}

fn write_figure1(model: &PegInHole, drawn: &[Drawn], dir: &Path, columns: usize) -> Result<()> {
    let nominal = nominal_walls(model);
    let panels: Vec<Panel> = drawn
        .iter()
        .map(|d| {
            let switch = match &d.handover {
                Some(crate::learn::Handover::Switched { policy, step, .. }) => format!(", → {policy} at step {step}"),
                Some(crate::learn::Handover::Replanned { last, changes }) => format!(", last {last} after {changes} changes"),
                None => String::new(),
            };
            println!(
                "figure 1: {} at θ = {:+.2} mm: {} after {} steps{switch}",
                d.row,
                d.theta * 1e3,
                d.outcome.name(),
                d.states.len() - 1
            );
            Panel {
                title: format!("{}: θ = {:+.2} mm, {} after {} steps{switch}", d.row, d.theta * 1e3, d.outcome.name(), d.states.len() - 1),
                workpiece: model.workpiece(d.theta).to_vec(),
                nominal: nominal.clone(),
                pegs: d.states.iter().map(|x| model.peg_outline(x)).collect(),
                tips: d.states.iter().map(|x| [x.peg[0], x.peg[1]]).collect(),
            }
        })
        .collect();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_figure(dir, "figure1", &figure1_svg(&panels, columns))?;
    println!("wrote {} and figure1.png", dir.join("figure1.svg").display());
    Ok(())
}

/// The θ = 0 hole's chamfers, walls and floor.
fn nominal_walls(model: &PegInHole) -> Vec<[[f64; 2]; 2]> {
    let [left, right, floor] = model.workpiece(0.0);
    // Right block: (a, −h), (a + b, −h), (a + b, 0), (a + ch, 0), (a, −ch); left is its mirror.
    let wall =
        |block: &Vec<[f64; 2]>, top: usize, corner: usize| [[block[top], block[corner]], [block[corner], [block[corner][0], floor[2][1]]]];
    let mut lines = Vec::new();
    lines.extend(wall(&right, 3, 4));
    lines.extend(wall(&left, 1, 0));
    lines.push([floor[2], floor[3]]);
    lines
}
