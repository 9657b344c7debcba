//! The 2-D peg-in-hole task in rapier2d-f64 (PEG_IN_HOLE.md §2). A square peg hangs from a
//! compliant wrist above a fixed workpiece whose hole is shifted horizontally by θ. One
//! transition ramps the hand target by one action's increment, then holds it until the peg is
//! stationary by our rule (pose change per step below thresholds for `rest_steps` steps) or
//! the hold cap is hit.
//!
//! Purity: every transition starts afresh from the logged continuous state (peg pose at rest,
//! zero velocity, hand pose): in a fresh world, or, while the peg is clear of the workpiece,
//! as the body alone ([`FreeBody`], the same bits). So it is a pure function of (θ, state,
//! action) and any logged transition can be re-run on its own.

use super::free_body::{FreeBody, FreeBodyConstants};
use super::free_space::FreeSpace;
use super::wrist::{TipPose, Vector2, Wrist};
use super::{Describe, ExactKey, Model, Outcome, Transition, Work};
use crate::grid::StateGrid;
use crate::rng::Stream;
use crate::scenario::{Costs, Initial, PegParams, StateGridSpec};
use rapier2d_f64::math::Rotation;
use rapier2d_f64::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};

pub const UP: u32 = 0;
pub const DOWN: u32 = 1;
pub const LEFT: u32 = 2;
pub const RIGHT: u32 = 3;
pub const CW: u32 = 4;
pub const CCW: u32 = 5;

/// The continuous state at rest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PegState {
    /// The peg's tip pose (x m, y m, angle rad).
    pub peg: [f64; 3],
    /// The commanded hand pose (x m, y m, angle rad): where the tip would be with no deflection.
    pub hand: [f64; 3],
    /// The contact wrench at rest (fx N, fy N, torque N·m about the tip), from the wrist.
    pub wrench: [f64; 3],
    /// Physics steps of the transition that produced this state.
    pub physics_steps: u32,
    /// Whether that transition hit the hold cap instead of coming to rest.
    pub hold_capped: bool,
}

impl PegState {
    /// The six variables the state grid discretises: x, y, angle, fx, fy, torque.
    pub fn observed(&self) -> [f64; 6] {
        [self.peg[0], self.peg[1], self.peg[2], self.wrench[0], self.wrench[1], self.wrench[2]]
    }
}

pub struct PegInHole {
    p: PegParams,
    grid: StateGrid,
    costs: Costs,
    wrist: Wrist,
    params: IntegrationParameters,
    /// s0, computed once: it hangs far from the workpiece, so it does not depend on θ.
    start: PegState,
    /// Physics steps taken by transitions (not by hanging starts), and transitions that hit the
    /// hold cap, for the timings table; integer sums, the same for any order.
    steps_taken: AtomicU64,
    hold_caps: AtomicU64,
    /// Transitions an episode answered from its own memory ([`Model::exact_key`]).
    repeats: AtomicU64,
    /// Transitions that never came near the workpiece, by their inputs' bits.
    free: FreeSpace,
    /// The peg's mass properties and the world's parameters as rapier holds them, for stepping
    /// a peg clear of the workpiece without rapier ([`FreeBody`]); `None` would mean rapier
    /// always (a body setting `FreeBody` does not repeat).
    free_body: Option<FreeBodyConstants>,
    /// Physics steps that [`FreeBody`] took instead of rapier: of transitions (counted in
    /// `steps_taken` too), and of hangs.
    alone_steps: AtomicU64,
    alone_hang_steps: AtomicU64,
}

/// Which body a transition runs on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Engine {
    /// rapier for every step.
    Rapier,
    /// [`FreeBody`] while the peg is clear of the workpiece for every θ, then rapier, in a world
    /// built around the moving peg at the step it comes near; the same bits either way.
    FreeWhenClear,
}

/// The peg's rigid body: rapier's, in a world with the workpiece, or the same body alone.
trait PegBody {
    /// (linear velocity, angular velocity, world centre of mass) now.
    fn motion(&self) -> (Vector, f64, Vector);
    /// Replaces the applied wrench: `force` at the world point `point`, and `torque`.
    fn apply(&mut self, force: Vector, point: Vector, torque: f64);
    /// One physics step.
    fn step(&mut self);
    /// (rotation, translation) of the body's frame.
    fn pose(&self) -> (Rotation, Vector);
    /// Told once the peg is no longer clear of the workpiece.
    fn left_clearance(&mut self) {}
}

struct RapierPeg {
    world: PhysicsWorld,
    handle: RigidBodyHandle,
}

impl PegBody for RapierPeg {
    fn motion(&self) -> (Vector, f64, Vector) {
        let body = &self.world.bodies[self.handle];
        (body.linvel(), body.angvel(), body.center_of_mass())
    }

    fn apply(&mut self, force: Vector, point: Vector, torque: f64) {
        let body = &mut self.world.bodies[self.handle];
        body.reset_forces(true);
        body.reset_torques(true);
        body.add_force_at_point(force, point, true);
        body.add_torque(torque, true);
    }

    fn step(&mut self) {
        self.world.step();
    }

    fn pose(&self) -> (Rotation, Vector) {
        let body = &self.world.bodies[self.handle];
        (*body.rotation(), body.translation())
    }
}

/// The peg alone while it is clear of the workpiece, then in rapier's world under θ: the world
/// is built around the moving peg (its pose and velocities) when the peg comes near, or when
/// [`FreeBody`] refuses a step.
struct FreePeg<'a> {
    model: &'a PegInHole,
    theta: f64,
    body: FreeBody,
    constants: &'a FreeBodyConstants,
    world: Option<RapierPeg>,
    /// The wrench applied for the coming step, for a world built just before it.
    wrench: (Vector, Vector, f64),
    /// Physics steps taken alone.
    alone: u32,
}

impl FreePeg<'_> {
    fn enter_world(&mut self) {
        if self.world.is_none() {
            let b = &self.body;
            self.world = Some(self.model.build_at(self.theta, *b.pose(), b.linvel(), b.angvel()));
        }
    }
}

impl PegBody for FreePeg<'_> {
    fn motion(&self) -> (Vector, f64, Vector) {
        match &self.world {
            Some(world) => world.motion(),
            None => (self.body.linvel(), self.body.angvel(), self.body.center_of_mass()),
        }
    }

    fn apply(&mut self, force: Vector, point: Vector, torque: f64) {
        match &mut self.world {
            Some(world) => world.apply(force, point, torque),
            None => {
                self.body.apply(force, point, torque);
                self.wrench = (force, point, torque);
            }
        }
    }

    fn step(&mut self) {
        if self.world.is_none() {
            if self.body.step(self.constants) {
                self.alone += 1;
                return;
            }
            self.enter_world();
            let (force, point, torque) = self.wrench;
            self.apply(force, point, torque);
        }
        self.world.as_mut().expect("entered above").step();
    }

    fn pose(&self) -> (Rotation, Vector) {
        match &self.world {
            Some(world) => world.pose(),
            None => (self.body.pose().rotation, self.body.pose().translation),
        }
    }

    fn left_clearance(&mut self) {
        self.enter_world();
    }
}

/// The workpiece outline for θ: (left block, right block, floor) polygons.
fn workpiece(p: &PegParams, theta: f64) -> [Vec<[f64; 2]>; 3] {
    let a = (p.peg_width_m + p.clearance_m) / 2.0;
    let (h, b, ch, d) = (p.block_height_m, p.block_width_m, p.chamfer_m, p.hole_depth_m);
    let right = vec![[theta + a, -h], [theta + a + b, -h], [theta + a + b, 0.0], [theta + a + ch, 0.0], [theta + a, -ch]];
    let left = right.iter().rev().map(|[x, y]| [2.0 * theta - x, *y]).collect();
    let floor = vec![[theta - a, -h], [theta + a, -h], [theta + a, -d], [theta - a, -d]];
    [left, right, floor]
}

/// The workpiece's three colliders for θ, or `None` if a piece is no polygon with area (sizes
/// so far apart in scale that rounding puts its corners on a line).
fn workpiece_colliders(p: &PegParams, theta: f64) -> Option<Vec<ColliderBuilder>> {
    workpiece(p, theta)
        .iter()
        .map(|outline| {
            let points: Vec<Vector> = outline.iter().map(|[x, y]| Vector::new(*x, *y)).collect();
            ColliderBuilder::convex_hull(&points).map(|c| c.friction(p.friction).restitution(0.0))
        })
        .collect()
}

/// Whether the workpiece can be built at θ; [`super::check`] asks before anything is simulated.
pub fn workpiece_buildable(p: &PegParams, theta: f64) -> bool {
    workpiece_colliders(p, theta).is_some()
}

fn tip(a: &[f64; 3]) -> TipPose {
    TipPose::new(a[0], a[1], a[2])
}

impl PegInHole {
    /// The scenario's peg model, or `None` if the scenario is of another model. A checked peg
    /// scenario has a state grid.
    pub fn of(scenario: &crate::Scenario) -> Option<PegInHole> {
        match &scenario.model {
            crate::scenario::ModelSpec::PegInHole(p) => {
                Some(PegInHole::new(p, scenario.state_grid.as_ref().expect("checked: the peg model has a state grid"), &scenario.costs))
            }
            _ => None,
        }
    }

    pub fn new(p: &PegParams, grid: &StateGridSpec, costs: &Costs) -> PegInHole {
        // Every value that differs from rapier's default was needed at millimetre scale
        // (PEG_IN_HOLE.md Appendix A.2d): stiff contacts, no contact recycling, friction in
        // the bias pass, a corrective velocity that can undo micrometre penetrations.
        let params = IntegrationParameters {
            dt: p.dt_s,
            num_solver_iterations: p.solver_iterations as usize,
            length_unit: p.length_unit_m,
            contact_recycling: false,
            friction_in_bias_pass: true,
            normalized_max_corrective_velocity: p.max_corrective_velocity_normalized,
            contact_softness: SpringCoefficients::new(p.contact_frequency_hz, p.contact_damping_ratio),
            static_contact_softness: SpringCoefficients::new(p.contact_frequency_hz, p.contact_damping_ratio),
            ..IntegrationParameters::default()
        };
        let wrist = Wrist {
            k: p.wrist_stiffness_n_per_m,
            c: p.wrist_damping_n_s_per_m,
            k_angle: p.wrist_angular_stiffness_n_m_per_rad,
            c_angle: p.wrist_angular_damping_n_m_s_per_rad,
            length: p.peg_length_m,
        };
        let mut model = PegInHole {
            p: p.clone(),
            grid: StateGrid::new(grid),
            costs: costs.clone(),
            wrist,
            params,
            start: PegState { peg: [0.0; 3], hand: [0.0; 3], wrench: [0.0; 3], physics_steps: 0, hold_capped: false },
            steps_taken: AtomicU64::new(0),
            hold_caps: AtomicU64::new(0),
            repeats: AtomicU64::new(0),
            free: FreeSpace::new(p.length_unit_m),
            free_body: None,
            alone_steps: AtomicU64::new(0),
            alone_hang_steps: AtomicU64::new(0),
        };
        model.free_body = model.free_body_constants();
        model.start = model.hang(0.0, p.start_hand_m_m_rad);
        model
    }

    /// Physics steps taken so far by [`FreeBody`] instead of rapier (transitions and hangs).
    pub fn free_body_steps(&self) -> u64 {
        self.alone_steps.load(Ordering::Relaxed) + self.alone_hang_steps.load(Ordering::Relaxed)
    }

    pub fn params(&self) -> &PegParams {
        &self.p
    }

    pub fn grid(&self) -> &StateGrid {
        &self.grid
    }

    /// The workpiece outline for θ: (left block, right block, floor) polygons, for drawings.
    pub fn workpiece(&self, theta: f64) -> [Vec<[f64; 2]>; 3] {
        workpiece(&self.p, theta)
    }

    /// The peg's outline (four corners, counter-clockwise from bottom left) in state `x`.
    pub fn peg_outline(&self, x: &PegState) -> [[f64; 2]; 4] {
        self.outline_at(&tip(&x.peg))
    }

    /// The peg's outline with its tip at `tip`.
    fn outline_at(&self, tip: &TipPose) -> [[f64; 2]; 4] {
        let (half, l) = (self.p.peg_width_m / 2.0, self.p.peg_length_m);
        let (s, c) = tip.sine_cosine();
        // Body frame: u across the peg, v up its axis.
        let at = |u: f64, v: f64| [tip.x + u * c - v * s, tip.y + u * s + v * c];
        [at(-half, 0.0), at(half, 0.0), at(half, l), at(-half, l)]
    }

    /// A fresh world: the workpiece for θ (one fixed body, three colliders), then the peg at
    /// `peg` with zero velocity. Insertion order is fixed.
    fn build(&self, theta: f64, peg: &TipPose) -> RapierPeg {
        self.build_at(theta, self.body_pose(peg), Vector::ZERO, 0.0)
    }

    /// [`Self::build`] with the peg's body at `pose`, moving at (`linvel`, `angvel`).
    fn build_at(&self, theta: f64, pose: Pose, linvel: Vector, angvel: f64) -> RapierPeg {
        let p = &self.p;
        let mut world = PhysicsWorld::new();
        world.gravity = self.gravity();
        world.integration_parameters = self.params;
        let fixed = world.insert_body(RigidBodyBuilder::fixed());
        for collider in workpiece_colliders(p, theta).expect("checked: the workpiece pieces are polygons") {
            world.insert_collider(collider, Some(fixed));
        }
        let collider =
            ColliderBuilder::cuboid(p.peg_width_m / 2.0, p.peg_length_m / 2.0).mass(p.peg_mass_kg).friction(p.friction).restitution(0.0);
        let body = RigidBodyBuilder::dynamic().pose(pose).linvel(linvel).angvel(angvel).can_sleep(false);
        let (handle, _) = world.insert(body, collider);
        RapierPeg { world, handle }
    }

    fn gravity(&self) -> Vector {
        Vector::new(0.0, -self.p.gravity_m_per_s2)
    }

    /// The peg body's frame (its centre, turned by the tip's angle) for tip pose `peg`.
    fn body_pose(&self, peg: &TipPose) -> Pose {
        let centre = peg.along(self.p.peg_length_m / 2.0);
        Pose::new(Vector::new(centre.x, centre.y), peg.angle())
    }

    /// The peg at tip pose `peg` under θ alone, if `engine` steps a clear peg alone, the peg is
    /// clear of the workpiece and the body is one [`FreeBody`] repeats.
    fn free_peg(&self, engine: Engine, theta: f64, peg: &TipPose) -> Option<FreePeg<'_>> {
        if engine != Engine::FreeWhenClear {
            return None;
        }
        let constants = self.free_body.as_ref()?;
        let body = FreeBody::at(self.body_pose(peg), constants);
        let no_wrench = (Vector::ZERO, Vector::ZERO, 0.0);
        self.clear_at(peg).then_some(FreePeg { model: self, theta, body, constants, world: None, wrench: no_wrench, alone: 0 })
    }

    /// The peg body's constants, read off a peg built as [`Self::build`] builds it.
    fn free_body_constants(&self) -> Option<FreeBodyConstants> {
        let rapier = self.build(0.0, &tip(&self.p.start_hand_m_m_rad));
        let (w, l) = (self.p.peg_width_m, self.p.peg_length_m);
        FreeBodyConstants::of(&rapier.world.bodies[rapier.handle], self.gravity(), &self.params, (w * w + l * l).sqrt() / 2.0)
    }

    fn tip_of(&self, body: &impl PegBody) -> TipPose {
        let (rotation, c) = body.pose();
        let angle = rotation.angle();
        let half = self.p.peg_length_m / 2.0;
        // The tip is half a length down the axis from the centre: c.x + half·sin, c.y − half·cos.
        TipPose::new(c.x, c.y, angle).moved_along(-half)
    }

    /// One physics step with the wrist wrench for hand pose `hand` moving at `rate`, from the
    /// peg's tip pose `peg` (what [`Self::tip_of`] reads now); returns the tip pose after it, so
    /// each step's pose is read from the body once (an `atan2` and a `sin`/`cos` per read).
    fn step_once(&self, body: &mut impl PegBody, peg: &TipPose, hand: &TipPose, rate: [f64; 3]) -> TipPose {
        let grip = peg.along(self.p.peg_length_m);
        let (v, w, com) = body.motion();
        let grip_velocity = Vector2::new(v.x - w * (grip.y - com.y), v.y + w * (grip.x - com.x));
        let (force, torque) = self.wrist.wrench(hand, rate, peg, grip_velocity, w);
        body.apply(Vector::new(force.x, force.y), Vector::new(grip.x, grip.y), torque);
        body.step();
        self.tip_of(body)
    }

    /// Whether the peg, tip at `peg`, is clear of the workpiece for every θ (see [`FreeSpace`]).
    fn clear_at(&self, peg: &TipPose) -> bool {
        self.free.is_clear(&self.outline_at(peg))
    }

    /// One step as [`Self::step_once`], keeping `clear` (whether the peg has stayed clear at
    /// every step) and telling the body when it no longer is.
    fn step_tracked(&self, body: &mut impl PegBody, peg: &TipPose, hand: &TipPose, rate: [f64; 3], clear: &mut bool) -> TipPose {
        let now = self.step_once(body, peg, hand, rate);
        *clear = *clear && self.clear_at(&now);
        if !*clear {
            body.left_clearance();
        }
        now
    }

    /// Holds `hand` from tip pose `peg` until the peg is at rest by our rule, or the hold cap;
    /// returns (tip pose at the end, steps, capped), and clears `clear` unless the peg stays clear
    /// of the workpiece at every step.
    fn hold(&self, body: &mut impl PegBody, peg: TipPose, hand: &TipPose, max_steps: u32, clear: &mut bool) -> (TipPose, u32, bool) {
        let dt = self.p.dt_s;
        let mut previous = peg;
        let mut still = 0;
        for step in 1..=max_steps {
            let now = self.step_tracked(body, &previous, hand, [0.0; 3], clear);
            let linear = ((now.x - previous.x).powi(2) + (now.y - previous.y).powi(2)).sqrt() / dt;
            let angular = (now.angle() - previous.angle()).abs() / dt;
            still = if linear < self.p.rest_linear_m_per_s && angular < self.p.rest_angular_rad_per_s { still + 1 } else { 0 };
            previous = now;
            if still >= self.p.rest_steps {
                return (previous, step, false);
            }
        }
        (previous, max_steps, true)
    }

    /// The hand's ramp from `from` to `to` and the hold at `to`, on `body` whose peg starts at
    /// tip pose `peg`: (tip pose at rest, physics steps, capped, clear throughout).
    fn ramp_and_hold(&self, body: &mut impl PegBody, peg: TipPose, from: [f64; 3], to: [f64; 3]) -> (TipPose, u32, bool, bool) {
        let mut clear = self.clear_at(&peg);
        let ramp_steps = (self.p.ramp_s / self.p.dt_s).round().max(1.0) as u32;
        let rate = [0, 1, 2].map(|i| (to[i] - from[i]) / (f64::from(ramp_steps) * self.p.dt_s));
        let mut peg = self.tip_of(body);
        for k in 1..=ramp_steps {
            let f = f64::from(k) / f64::from(ramp_steps);
            let hand = [0, 1, 2].map(|i| from[i] + (to[i] - from[i]) * f);
            peg = self.step_tracked(body, &peg, &tip(&hand), rate, &mut clear);
        }
        let cap = (self.p.hold_cap_s / self.p.dt_s).round() as u32;
        let (peg, held, capped) = self.hold(body, peg, &tip(&to), cap, &mut clear);
        (peg, ramp_steps + held, capped, clear)
    }

    /// `steps` physics steps of the peg hanging from the hand at `hand`, from tip pose `hand`.
    fn hang_on(&self, body: &mut impl PegBody, hand: [f64; 3], steps: u32) -> TipPose {
        let mut clear = self.clear_at(&tip(&hand));
        let mut peg = self.tip_of(body);
        for _ in 0..steps {
            peg = self.step_tracked(body, &peg, &tip(&hand), [0.0; 3], &mut clear);
        }
        peg
    }

    /// The state with the peg's tip at `peg` (the last step's pose) under the hand at `hand`.
    fn state_at_rest(&self, peg: TipPose, hand: [f64; 3], physics_steps: u32, hold_capped: bool) -> PegState {
        let weight = Vector2::new(0.0, -self.p.peg_mass_kg * self.p.gravity_m_per_s2);
        let wrench = self.wrist.contact_wrench(&tip(&hand), &peg, weight);
        PegState { peg: [peg.x, peg.y, peg.angle()], hand, wrench, physics_steps, hold_capped }
    }

    /// The peg placed with its tip at `hand`, hung at rest for `hang_s` under θ.
    pub fn hang(&self, theta: f64, hand: [f64; 3]) -> PegState {
        self.hang_by(Engine::FreeWhenClear, theta, hand)
    }

    /// [`Self::hang`] on the given engine; the same bits on either.
    pub fn hang_by(&self, engine: Engine, theta: f64, hand: [f64; 3]) -> PegState {
        let steps = (self.p.hang_s / self.p.dt_s).round() as u32;
        let peg = match self.free_peg(engine, theta, &tip(&hand)) {
            Some(mut body) => {
                let peg = self.hang_on(&mut body, hand, steps);
                self.alone_hang_steps.fetch_add(u64::from(body.alone), Ordering::Relaxed);
                peg
            }
            None => self.hang_on(&mut self.build(theta, &tip(&hand)), hand, steps),
        };
        self.state_at_rest(peg, hand, steps, false)
    }

    /// GOAL, OUTSIDE or still running, for a state at rest (the goal check comes first).
    pub fn classify(&self, x: &PegState) -> Outcome {
        let p = &self.p;
        let [tx, ty, angle] = x.peg;
        let [fx, fy, tau] = x.wrench;
        if ty <= p.goal_y_m {
            Outcome::Goal
        } else if tx.abs() > p.limit_x_m
            || ty > p.limit_y_high_m
            || angle.abs() > p.limit_angle_rad
            || fx.abs() > p.limit_fx_n
            || !(p.limit_fy_low_n..=p.limit_fy_high_n).contains(&fy)
            || tau.abs() > p.limit_torque_n_m
        {
            Outcome::Outside
        } else {
            Outcome::Running
        }
    }

    /// The hand pose after `action`.
    pub fn target(&self, hand: [f64; 3], action: u32) -> [f64; 3] {
        let p = &self.p;
        let [x, y, a] = hand;
        match action {
            UP => [x, y + p.step_y_m, a],
            DOWN => [x, y - p.step_y_m, a],
            LEFT => [x - p.step_x_m, y, a],
            RIGHT => [x + p.step_x_m, y, a],
            CW => [x, y, a - p.step_angle_rad],
            CCW => [x, y, a + p.step_angle_rad],
            _ => panic!("peg_in_hole has 6 actions, got {action}"),
        }
    }

    /// One transition without the outcome bookkeeping: the state at rest after `action`. A
    /// transition that stays clear of the workpiece is computed once and remembered
    /// ([`FreeSpace`]); the result is the same bits either way.
    pub fn settle(&self, theta: f64, x: &PegState, action: u32) -> PegState {
        let key = FreeSpace::key(x, action);
        if let Some(next) = self.free.get(&key) {
            return next;
        }
        let (next, clear) = self.settle_fresh(theta, x, action);
        if clear {
            self.free.insert(key, &next);
        }
        next
    }

    /// One transition by the physics, never from the memo, and whether the peg stayed clear of
    /// the workpiece for every θ at every physics step.
    pub fn settle_fresh(&self, theta: f64, x: &PegState, action: u32) -> (PegState, bool) {
        self.settle_by(Engine::FreeWhenClear, theta, x, action)
    }

    /// [`Self::settle_fresh`] on the given engine; the same bits on either.
    pub fn settle_by(&self, engine: Engine, theta: f64, x: &PegState, action: u32) -> (PegState, bool) {
        let (from, peg) = (x.hand, tip(&x.peg));
        let to = self.target(from, action);
        let (peg, steps, capped, clear) = match self.free_peg(engine, theta, &peg) {
            Some(mut body) => {
                let settled = self.ramp_and_hold(&mut body, peg, from, to);
                self.alone_steps.fetch_add(u64::from(body.alone), Ordering::Relaxed);
                settled
            }
            None => self.ramp_and_hold(&mut self.build(theta, &peg), peg, from, to),
        };
        self.steps_taken.fetch_add(u64::from(steps), Ordering::Relaxed);
        self.hold_caps.fetch_add(u64::from(capped), Ordering::Relaxed);
        (self.state_at_rest(peg, to, steps, capped), clear)
    }
}

impl PegInHole {
    /// `n` realistic transitions for tests and benchmarks: a random walk from training starts
    /// with P(down) = 0.4 and the other actions sharing the rest (Appendix A's driver), θ and the
    /// start redrawn every 40 transitions or at a terminal outcome. Returns (θ, state, action,
    /// next state) for each.
    pub fn random_walk(&self, n: usize, seed: u64) -> Vec<(f64, PegState, u32, PegState)> {
        let mut rng = Stream::derive(seed, "peg", "random-walk", 0);
        let mut out = Vec::with_capacity(n);
        let mut theta = rng.uniform_in(-0.002, 0.002);
        let mut x = self.initial(Initial::Train, theta, &mut rng);
        while out.len() < n {
            let action = if rng.bernoulli(0.4) { DOWN } else { [UP, LEFT, RIGHT, CW, CCW][rng.below(5) as usize] };
            let tr = self.step(theta, &x, action, &mut rng);
            out.push((theta, x.clone(), action, tr.next.clone()));
            if tr.outcome == Outcome::Running && out.len() % 40 != 0 {
                x = tr.next;
            } else {
                theta = rng.uniform_in(-0.002, 0.002);
                x = self.initial(Initial::Train, theta, &mut rng);
            }
        }
        out
    }
}

/// The reference force-feedback controller on the continuous readings (PEG_IN_HOLE.md §2.13):
/// push down until the torque shows which side the support is on, slide toward the hole (away
/// from the support), and push down again once the torque has gone. Reaches the goal for every θ
/// in [-2, 2] mm (tested); used as a sanity baseline and for drawings.
pub fn force_feedback(x: &PegState) -> u32 {
    let [_, fy, tau] = x.wrench;
    if fy > 0.5 && tau > 0.002 {
        LEFT
    } else if fy > 0.5 && tau < -0.002 {
        RIGHT
    } else {
        DOWN
    }
}

impl Describe for PegInHole {
    fn actions(&self) -> &[&'static str] {
        &["up", "down", "left", "right", "cw", "ccw"]
    }

    fn num_states(&self) -> u32 {
        self.grid.len()
    }

    fn state_label(&self, s: u32) -> String {
        let b = self.grid.decode(s);
        format!("({},{},{},{},{},{})", b[0], b[1], b[2], b[3], b[4], b[5])
    }

    fn mirror_action(&self, action: u32) -> Option<u32> {
        Some([UP, DOWN, RIGHT, LEFT, CCW, CW][action as usize])
    }

    fn mirror_state(&self, s: u32) -> Option<u32> {
        Some(self.grid.mirror(s))
    }
}

impl Model for PegInHole {
    type State = PegState;

    fn discretize(&self, x: &PegState) -> u32 {
        self.grid.encode(&x.observed())
    }

    fn initial(&self, which: Initial, theta: f64, rng: &mut Stream) -> PegState {
        if which == Initial::Start || rng.bernoulli(self.p.train_start_probability) {
            return self.start.clone();
        }
        let b = self.p.train_box_m_m_rad;
        for _ in 0..100 {
            let hand = [rng.uniform_in(b[0], b[1]), rng.uniform_in(b[2], b[3]), rng.uniform_in(b[4], b[5])];
            let x = self.hang(theta, hand);
            if self.classify(&x) == Outcome::Running && x.wrench[1] < self.p.train_touch_fy_n {
                return x;
            }
        }
        self.start.clone()
    }

    fn step(&self, theta: f64, x: &PegState, action: u32, _rng: &mut Stream) -> Transition<PegState> {
        let next = self.settle(theta, x, action);
        let outcome = self.classify(&next);
        let cost = match outcome {
            Outcome::Running => self.costs.step,
            Outcome::Goal => self.costs.goal,
            Outcome::Outside => self.costs.outside,
        };
        Transition { next, outcome, cost }
    }

    fn draws_noise(&self) -> bool {
        false
    }

    /// `settle` reads the peg's pose and the hand's pose (every other field of the state is
    /// derived from the world at rest), and `step` draws nothing.
    fn exact_key(&self, x: &PegState, action: u32) -> Option<ExactKey> {
        Some(FreeSpace::key(x, action))
    }

    fn note_repeat(&self) {
        self.repeats.fetch_add(1, Ordering::Relaxed);
    }

    fn work(&self) -> Work {
        Work {
            physics_steps: self.steps_taken.load(Ordering::Relaxed),
            hold_caps: self.hold_caps.load(Ordering::Relaxed),
            remembered: self.free.hits() + self.repeats.load(Ordering::Relaxed),
            alone_steps: self.alone_steps.load(Ordering::Relaxed),
        }
    }
}
