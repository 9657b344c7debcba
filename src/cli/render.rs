//! `tenon render`: Figure 1 — the peg's trajectory over the workpiece for a few θ, under the
//! built-in force-feedback controller or a policy from a run file.

use crate::error::{Error, Result};
use crate::eval::trajectory;
use crate::log::read_run;
use crate::model::peg_in_hole::force_feedback;
use crate::model::{Model, PegInHole};
use crate::report::{Panel, figure1_png, figure1_svg, write_atomic, write_atomic_bytes};
use crate::rng::Stream;
use crate::scenario::{Initial, ModelSpec};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct RenderArgs {
    /// Scenario file; default: the run's own scenario (with --run), else the embedded one.
    scenario: Option<PathBuf>,
    /// A run.mcap whose policies can be drawn.
    #[arg(long)]
    run: Option<PathBuf>,
    /// `force-feedback` (built in) or the name of a policy in the run.
    #[arg(long, default_value = "force-feedback")]
    policy: String,
    /// θ values in millimetres, comma-separated.
    #[arg(long, default_value = "-1.5,0,1.5", allow_hyphen_values = true)]
    theta_mm: String,
    /// Where figure1.svg and figure1.png go; default: the run's directory, else runs/render.
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn render(args: RenderArgs) -> Result<()> {
    let log = args.run.as_ref().map(|r| read_run(r)).transpose()?;
    let scenario = match (&args.scenario, &log) {
        (Some(path), _) => crate::load_scenario(path, None)?,
        (None, Some(log)) => log.scenario()?,
        (None, None) => super::load(None, None)?,
    };
    let ModelSpec::PegInHole(params) = &scenario.model else {
        return Err(Error::Usage(format!("render draws the peg-in-hole model; `{}` is another model", scenario.name)));
    };
    let model = PegInHole::new(params, scenario.state_grid.as_ref().expect("checked"), &scenario.costs);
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
    let start = model.initial(Initial::Start, 0.0, &mut Stream::derive(scenario.seed, "render", "start", 0));
    let nominal = nominal_walls(&model);
    let mut panels = Vec::new();
    for (k, theta) in thetas.iter().enumerate() {
        let mut rng = Stream::derive(scenario.seed, "render", &args.policy, k as u64);
        let (states, outcome) = trajectory(&model, *theta, &start, scenario.evaluation.step_cap, &mut rng, |x| match &policy {
            Some(p) => p.act(model.discretize(x)),
            None => force_feedback(x),
        });
        let steps = states.len() - 1;
        panels.push(Panel {
            title: format!("{}: θ = {:+.2} mm, {} after {steps} steps", args.policy, theta * 1e3, outcome.name()),
            workpiece: model.workpiece(*theta).to_vec(),
            nominal: nominal.clone(),
            pegs: states.iter().map(|x| model.peg_outline(x)).collect(),
            tips: states.iter().map(|x| [x.peg[0], x.peg[1]]).collect(),
        });
        println!("θ = {:+.2} mm: {} after {steps} steps", theta * 1e3, outcome.name());
    }
    let dir =
        args.out.or_else(|| args.run.as_ref().and_then(|r| r.parent().map(PathBuf::from))).unwrap_or_else(|| PathBuf::from("runs/render"));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    write_atomic(&dir.join("figure1.svg"), &figure1_svg(&panels))?;
    write_atomic_bytes(&dir.join("figure1.png"), &figure1_png(&panels))?;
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
