//! The `Model` trait: what tenon needs from a domain. A model is a pure function: a
//! transition depends on (θ, continuous state, action) and on the random stream it is handed,
//! nothing else. Small exact domains (`tiger`, `chain`) live beside the physics model so the
//! algorithms can be checked against ground truth.

mod chain;
mod free_body;
mod free_space;
pub mod peg_in_hole;
mod simulate;
mod tiger;
pub mod wrist;

pub use chain::Chain;
pub use peg_in_hole::{PegInHole, PegState};
pub use simulate::{Driver, Ending, Step, Taken, simulate, simulate_with};
pub use tiger::Tiger;

use crate::rng::Stream;
use crate::scenario::{Initial, Invalid, ModelSpec, Scenario};
use serde::{Deserialize, Serialize};
use std::fmt::Debug;

/// How a transition ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Still inside S, goal not reached.
    Running,
    /// Reached the goal; the episode ends.
    Goal,
    /// Left S; the episode ends.
    Outside,
}

impl Outcome {
    /// The name used in logs and tables; an episode that ends `Running` hit the step cap: `over`.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Running => "over",
            Outcome::Goal => "goal",
            Outcome::Outside => "outside",
        }
    }

    /// The outcome a log record names ([`Outcome::name`]'s inverse).
    pub fn from_name(name: &str) -> Option<Outcome> {
        [Outcome::Running, Outcome::Goal, Outcome::Outside].into_iter().find(|o| o.name() == name)
    }
}

/// One transition's result. The cost is the model's, set from the scenario's `[costs]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition<S> {
    pub next: S,
    pub outcome: Outcome,
    pub cost: f64,
}

/// What a model is, without running it: actions, discrete states and their names, the mirror
/// map. Object-safe, so commands that only read logs (`tenon tree`, `tenon diff`) and the
/// scenario checks need no generic visitor.
pub trait Describe: Sync {
    /// Action names, indexed by action id.
    fn actions(&self) -> &[&'static str];

    /// Number of non-terminal discrete states. Outcome indices `n` and `n + 1` stand for GOAL
    /// and OUTSIDE (see [`observe`]).
    fn num_states(&self) -> u32;

    /// A readable name of discrete state `s < num_states()`.
    fn state_label(&self, s: u32) -> String;

    /// The mirror image of an action, if the model declares a mirror map.
    fn mirror_action(&self, _action: u32) -> Option<u32> {
        None
    }

    /// The mirror image of a discrete state, if the model declares a mirror map.
    fn mirror_state(&self, _s: u32) -> Option<u32> {
        None
    }
}

/// A domain with an unknown constant θ, a continuous (or already discrete) state, a finite
/// action set and a discretised observation.
pub trait Model: Describe {
    /// The continuous state; logged and hashed, so it must serialise.
    type State: Clone + Debug + Serialize + serde::de::DeserializeOwned + Send + Sync;

    /// The discrete state of a running continuous state.
    fn discretize(&self, x: &Self::State) -> u32;

    /// An initial state: `Start` is the fixed s0; `Train` the training distribution, which may
    /// depend on θ (it must reach every discrete state a policy could meet under θ).
    fn initial(&self, which: Initial, theta: f64, rng: &mut Stream) -> Self::State;

    /// One transition. Deterministic models ignore `rng`.
    fn step(&self, theta: f64, x: &Self::State, action: u32, rng: &mut Stream) -> Transition<Self::State>;

    /// Whether `step` draws from its stream (observation or transition noise). When it does not,
    /// a logged transition can be re-simulated from its logged input alone (`tenon replay --spot`).
    fn draws_noise(&self) -> bool {
        true
    }

    /// The exact bits of everything `step` reads from `(x, action)`, for a model whose
    /// transition under one θ is a pure function of them that draws nothing from its stream. An
    /// episode runs under one θ, so [`simulate`] answers an `(x, action)` it has already taken
    /// from its own memory: a loop that settles back to the same bits (up, then down to the
    /// same rest) costs its physics once; the evaluation's rows of one episode index share θ and
    /// one such memory ([`Taken`]). `None` (the default): every transition is computed.
    fn exact_key(&self, _x: &Self::State, _action: u32) -> Option<ExactKey> {
        None
    }

    /// Counts a transition answered from a [`Taken`] memory (for [`Model::work`]).
    fn note_repeat(&self) {}

    /// Work done so far by this model instance (zeros for models without physics). For the
    /// timings table only: it observes, it never feeds a result.
    fn work(&self) -> Work {
        Work::default()
    }
}

/// The bits of a state and an action that determine a noise-free transition under a given θ
/// (the peg: its pose, the hand's pose and the action).
pub type ExactKey = [u64; 7];

/// A model's running totals, read before and after each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// Physics steps simulated by transitions.
    pub physics_steps: u64,
    /// Transitions that hit the hold cap instead of coming to rest by the stationarity rule.
    pub hold_caps: u64,
    /// Transitions answered from memory instead of simulated (peg: free-space transitions, and
    /// transitions an episode had already taken).
    pub remembered: u64,
    /// Physics steps of simulated transitions taken without the physics engine's world (peg: a
    /// peg clear of the workpiece stepped alone, the same bits); part of `physics_steps`.
    pub alone_steps: u64,
}

/// The discrete outcome of a transition: the next discrete state, or GOAL / OUTSIDE.
pub fn observe<M: Model>(model: &M, t: &Transition<M::State>) -> u32 {
    match t.outcome {
        Outcome::Running => model.discretize(&t.next),
        Outcome::Goal => model.num_states(),
        Outcome::Outside => model.num_states() + 1,
    }
}

/// K: the number of distinct discrete outcomes of a transition.
pub fn num_outcomes(model: &(impl Describe + ?Sized)) -> u32 {
    model.num_states() + 2
}

/// A readable name of any discrete outcome.
pub fn outcome_label(model: &(impl Describe + ?Sized), o: u32) -> String {
    let n = model.num_states();
    match o {
        o if o < n => model.state_label(o),
        o if o == n => "GOAL".into(),
        _ => "OUTSIDE".into(),
    }
}

/// Something to do with whichever model a scenario names (Rust has no generic closures).
pub trait WithModel {
    type Output;
    fn call<M: Model>(self, model: &M) -> Self::Output;
}

/// The scenario's model, built.
enum Built {
    Tiger(Tiger),
    Chain(Chain),
    PegInHole(Box<PegInHole>),
}

fn build(scenario: &Scenario) -> Built {
    match &scenario.model {
        ModelSpec::Tiger { listen_accuracy } => Built::Tiger(Tiger::new(*listen_accuracy, &scenario.costs)),
        ModelSpec::Chain { length, crawl_success, probe_cost } => {
            Built::Chain(Chain::new(*length, *crawl_success, *probe_cost, &scenario.costs))
        }
        ModelSpec::PegInHole(_) => Built::PegInHole(Box::new(PegInHole::of(scenario).expect("a peg scenario"))),
    }
}

/// Builds the scenario's model and hands it to `job`.
pub fn with_model<J: WithModel>(scenario: &Scenario, job: J) -> J::Output {
    match build(scenario) {
        Built::Tiger(m) => job.call(&m),
        Built::Chain(m) => job.call(&m),
        Built::PegInHole(m) => job.call(&*m),
    }
}

/// The scenario's model, for what only needs its description.
pub fn describe(scenario: &Scenario) -> Box<dyn Describe> {
    match build(scenario) {
        Built::Tiger(m) => Box::new(m),
        Built::Chain(m) => Box::new(m),
        Built::PegInHole(m) => m,
    }
}

/// Checks that need the model: parameters, fixed policies' action names and lengths, mirror
/// support. Passed to [`crate::scenario::load_file`].
pub fn check(scenario: &Scenario) -> Result<(), Invalid> {
    match &scenario.model {
        ModelSpec::Tiger { listen_accuracy } => {
            if !(0.0..=1.0).contains(listen_accuracy) {
                return Err(Invalid::at("model.listen_accuracy", "a probability in [0, 1]", listen_accuracy.to_string()));
            }
        }
        ModelSpec::Chain { length, crawl_success, probe_cost } => {
            // 4 probe signals per cell, 5 actions: the Q tables' size bounds the length.
            let max = crate::scenario::limits::STATE_ACTIONS / 20;
            if *length == 0 || u64::from(*length) > max {
                return Err(Invalid::at("model.length", format!("a number of cells from 1 to {max}"), length.to_string()));
            }
            if !(*crawl_success > 0.0 && *crawl_success <= 1.0) {
                return Err(Invalid::at("model.crawl_success", "a probability in (0, 1]", crawl_success.to_string()));
            }
            if !probe_cost.is_finite() {
                return Err(Invalid::at("model.probe_cost", "a finite cost", probe_cost.to_string()));
            }
        }
        ModelSpec::PegInHole(p) => check_peg(p, scenario)?,
    }
    discrete_theta(scenario)?;
    if scenario.state_grid.is_some() && !matches!(scenario.model, ModelSpec::PegInHole(_)) {
        return Err(Invalid::at("state_grid", "no state grid (this model's states are already discrete)", "a [state_grid] table"));
    }
    check_policies(scenario, &*describe(scenario))
}

/// The exact domains read θ as a label (tiger: 0 = left, 1 = right; chain: the safe lane 0, 1
/// or 2): every distribution over θ must put its points exactly on one, never map a 0.3 or a 7
/// to the nearest.
fn discrete_theta(scenario: &Scenario) -> Result<(), Invalid> {
    let (labels, meaning): (&[f64], &str) = match scenario.model {
        ModelSpec::Tiger { .. } => (&[0.0, 1.0], "points at 0 (tiger left) or 1 (tiger right)"),
        ModelSpec::Chain { .. } => (&[0.0, 1.0, 2.0], "points at 0, 1 or 2 (the safe lane)"),
        ModelSpec::PegInHole(_) => return Ok(()),
    };
    let mut priors = vec![("theta.prior".to_string(), &scenario.theta.prior), ("evaluation.theta".to_string(), &scenario.evaluation.theta)];
    priors.extend(scenario.learners.iter().map(|(name, l)| (format!("learners.{name}.belief"), &l.belief)));
    for (path, prior) in priors {
        match prior {
            crate::scenario::Prior::Points { points, .. } => {
                if let Some((i, p)) = points.iter().enumerate().find(|(_, p)| !labels.contains(p)) {
                    return Err(Invalid::at(&format!("{path}.points.{i}"), meaning, p.to_string()));
                }
            }
            crate::scenario::Prior::Uniform { .. } => return Err(Invalid::at(&path, meaning, "a uniform distribution")),
        }
    }
    Ok(())
}

/// The shortest physics step of the peg model, in seconds (the shipped step is 1e-3 s).
pub const PEG_MIN_DT_S: f64 = 1e-5;
/// The most solver iterations per physics step (rapier's default is 4, the peg scenario's 2):
/// each multiplies the cost of every step.
pub const PEG_SOLVER_ITERATIONS: u32 = 32;

/// The peg model's own checks: positive sizes, masses, stiffnesses and times; a six-axis grid.
fn check_peg(p: &crate::scenario::PegParams, scenario: &Scenario) -> Result<(), Invalid> {
    // (field, value, whether 0 is allowed): sizes, masses, stiffnesses and times are positive;
    // the chamfer, friction, damping and the hang time may be 0.
    let bounded = [
        ("peg_width_m", p.peg_width_m, false),
        ("peg_length_m", p.peg_length_m, false),
        ("clearance_m", p.clearance_m, false),
        ("hole_depth_m", p.hole_depth_m, false),
        ("block_width_m", p.block_width_m, false),
        ("block_height_m", p.block_height_m, false),
        ("peg_mass_kg", p.peg_mass_kg, false),
        ("wrist_stiffness_n_per_m", p.wrist_stiffness_n_per_m, false),
        ("wrist_angular_stiffness_n_m_per_rad", p.wrist_angular_stiffness_n_m_per_rad, false),
        ("dt_s", p.dt_s, false),
        ("length_unit_m", p.length_unit_m, false),
        ("contact_frequency_hz", p.contact_frequency_hz, false),
        ("ramp_s", p.ramp_s, false),
        ("hold_cap_s", p.hold_cap_s, false),
        ("rest_linear_m_per_s", p.rest_linear_m_per_s, false),
        ("rest_angular_rad_per_s", p.rest_angular_rad_per_s, false),
        ("chamfer_m", p.chamfer_m, true),
        ("friction", p.friction, true),
        ("wrist_damping_n_s_per_m", p.wrist_damping_n_s_per_m, true),
        ("wrist_angular_damping_n_m_s_per_rad", p.wrist_angular_damping_n_m_s_per_rad, true),
        ("hang_s", p.hang_s, true),
    ];
    for (name, value, zero_ok) in bounded {
        if !(value.is_finite() && (value > 0.0 || (zero_ok && value == 0.0))) {
            let expected = if zero_ok { "a non-negative number" } else { "a positive number" };
            return Err(Invalid::at(&format!("model.{name}"), expected, value.to_string()));
        }
    }
    // Times bound the physics steps of a transition and of the hang that makes s0; the explicit
    // wrist spring diverges above dt ≈ 1.5 ms (PEG_IN_HOLE.md Appendix A).
    for (name, value, max) in
        [("dt_s", p.dt_s, 0.0015), ("ramp_s", p.ramp_s, 1.0), ("hold_cap_s", p.hold_cap_s, 10.0), ("hang_s", p.hang_s, 10.0)]
    {
        if value > max {
            return Err(Invalid::at(&format!("model.{name}"), format!("at most {max} s"), value.to_string()));
        }
    }
    // ...and from below: a 10 s hang or hold stays within 1e6 steps (dt = 1e-9 s ran for days).
    if p.dt_s < PEG_MIN_DT_S {
        return Err(Invalid::at("model.dt_s", format!("at least {PEG_MIN_DT_S} s"), p.dt_s.to_string()));
    }
    if p.solver_iterations > PEG_SOLVER_ITERATIONS {
        let expected = format!("a count from 1 to {PEG_SOLVER_ITERATIONS}");
        return Err(Invalid::at("model.solver_iterations", expected, p.solver_iterations.to_string()));
    }
    if p.chamfer_m >= p.hole_depth_m || p.hole_depth_m >= p.block_height_m {
        return Err(Invalid::at("model.hole_depth_m", "chamfer < hole depth < block height", p.hole_depth_m.to_string()));
    }
    for (name, value) in [("solver_iterations", p.solver_iterations), ("rest_steps", p.rest_steps)] {
        if value == 0 {
            return Err(Invalid::at(&format!("model.{name}"), "a positive count", "0"));
        }
    }
    if !(0.0..=1.0).contains(&p.train_start_probability) {
        return Err(Invalid::at("model.train_start_probability", "a probability in [0, 1]", p.train_start_probability.to_string()));
    }
    // s0 hangs at θ = 0; transitions build the workpiece at every θ of the grid.
    let edges = &scenario.theta.grid.edges;
    if let Some(theta) = [0.0, edges[0], edges[edges.len() - 1]].into_iter().find(|t| !peg_in_hole::workpiece_buildable(p, *t)) {
        return Err(Invalid::at(
            "model",
            "peg and workpiece sizes that make each piece of the workpiece a polygon with area",
            format!("a piece with its corners on a line at θ = {theta}"),
        ));
    }
    match &scenario.state_grid {
        Some(grid) if grid.axes.len() == 6 => {
            // In u64: two 65,536-edge axes already overflow a u32 state count.
            let states: u64 = grid.axes.iter().map(|a| a.edges.len() as u64 + 1).product();
            let max = crate::scenario::limits::STATE_ACTIONS / 6; // six actions
            if states > max {
                return Err(Invalid::at(
                    "state_grid.axes",
                    format!("at most {max} discrete states (the product of bins per axis)"),
                    states.to_string(),
                ));
            }
            Ok(())
        }
        Some(grid) => Err(Invalid::at("state_grid.axes", "6 axes: x, y, angle, fx, fy, torque", format!("{} axes", grid.axes.len()))),
        None => Err(Invalid::at("state_grid", "a [state_grid] with 6 axes", "none")),
    }
}

/// Fixed policies name actions the model has, one per discrete state or as rules over the state
/// grid's edges; mirrors need a mirror map.
fn check_policies(scenario: &Scenario, model: &dyn Describe) -> Result<(), Invalid> {
    let names = model.actions();
    let action = |path: &str, a: &str| {
        if names.contains(&a) { Ok(()) } else { Err(Invalid::at(path, format!("an action ({})", names.join(", ")), format!("`{a}`"))) }
    };
    for (name, fixed) in &scenario.fixed_policies {
        let path = format!("fixed_policies.{name}");
        match (fixed.actions.is_empty(), &fixed.otherwise) {
            (false, None) if fixed.rules.is_empty() => {}
            (true, Some(otherwise)) => {
                action(&format!("{path}.otherwise"), otherwise)?;
                check_rules(&path, &fixed.rules, scenario.state_grid.as_ref(), &action)?;
                continue;
            }
            _ => {
                return Err(Invalid::at(
                    &path,
                    "either `actions` (one per discrete state) or `rules` with `otherwise`",
                    if fixed.actions.is_empty() { "neither" } else { "both" },
                ));
            }
        }
        let path = format!("{path}.actions");
        if fixed.actions.len() != model.num_states() as usize {
            return Err(Invalid::at(
                &path,
                format!("{} actions, one per discrete state", model.num_states()),
                format!("{}", fixed.actions.len()),
            ));
        }
        for (i, a) in fixed.actions.iter().enumerate() {
            action(&format!("{path}.{i}"), a)?;
        }
    }
    if let Some((name, _)) = scenario.mirrors.iter().next()
        && model.mirror_action(0).is_none()
    {
        return Err(Invalid::at(&format!("mirrors.{name}"), "a model with a mirror map", "a model without one"));
    }
    Ok(())
}

/// Rules need a state grid; each names an action, an axis of the grid and one of its edges.
fn check_rules(
    path: &str,
    rules: &[crate::scenario::BinRule],
    grid: Option<&crate::scenario::StateGridSpec>,
    action: &dyn Fn(&str, &str) -> Result<(), Invalid>,
) -> Result<(), Invalid> {
    let Some(grid) = grid else {
        return Err(Invalid::at(&format!("{path}.rules"), "a model with a [state_grid] (rules are over its bins)", "a model without one"));
    };
    for (i, rule) in rules.iter().enumerate() {
        let at = format!("{path}.rules.{i}");
        action(&format!("{at}.action"), &rule.action)?;
        for (side, bounds) in [("above", &rule.above), ("below", &rule.below)] {
            for (axis, value) in bounds {
                let field = format!("{at}.{side}.{axis}");
                let axes: Vec<&str> = grid.axes.iter().map(|a| a.name.as_str()).collect();
                let Some(spec) = grid.axes.iter().find(|a| a.name == *axis) else {
                    return Err(Invalid::at(&field, format!("an axis of state_grid ({})", axes.join(", ")), format!("`{axis}`")));
                };
                if !spec.edges.contains(value) {
                    let edges: Vec<String> = spec.edges.iter().map(f64::to_string).collect();
                    return Err(Invalid::at(&field, format!("an edge of axis {axis} ({})", edges.join(", ")), value.to_string()));
                }
            }
        }
    }
    Ok(())
}
