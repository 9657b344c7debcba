//! The peg alone, stepped exactly as rapier steps it while nothing touches it.
//!
//! A physics step of a peg clear of the workpiece has no contact, no constraint and no joint:
//! rapier's whole step comes down to adding the wrist wrench and gravity to the velocity and
//! integrating the pose, twice (two substeps), plus a broad phase that finds nothing. That
//! bookkeeping is most of a clear step's cost. [`FreeBody`] repeats the arithmetic rapier 0.36.1
//! does for such a body, operation for operation and in rapier's own types (glam vectors, glamx
//! rotations), so every result is the same bits; `tests/suite/peg.rs` compares whole transitions
//! and hangs against rapier for that. Where rapier would do something this file does not repeat
//! (continuous collision detection for a fast body), [`FreeBody::step`] refuses and the caller
//! runs rapier instead.
//!
//! The sequence, from rapier's sources (vendor/rapier2d-f64): `RigidBody::reset_forces`,
//! `reset_torques`, `add_force_at_point` and `add_torque` (each skips a zero); at the step,
//! `RigidBodyForces::compute_effective_force_and_torque`, the staged solver's velocity
//! increments (worker.rs: `force · inv_mass · h`, `inv_inertia · torque · h`, h = dt / substeps),
//! per substep the increment, the speed caps and `RigidBodyVelocity::integrate_linearized`, then
//! the writeback through `apply_damping` and `update_world_mass_properties`.

use rapier2d_f64::math::{Pose, Rotation, Vector};
use rapier2d_f64::prelude::{IntegrationParameters, RigidBody};

/// What a step reads besides the body's own state: the body's mass properties and the world's
/// parameters, copied once from a rapier body so that they are rapier's bits too.
#[derive(Clone, Copy, Debug)]
pub struct FreeBodyConstants {
    local_com: Vector,
    inv_mass: Vector,
    mass: Vector,
    inv_inertia: f64,
    gravity: Vector,
    gravity_scale: f64,
    linear_damping: f64,
    angular_damping: f64,
    dt: f64,
    substeps: usize,
    substep_dt: f64,
    max_linear_velocity: f64,
    max_angular_velocity: f64,
    /// Largest distance of a point of the peg from its centre of mass (a bound: the CCD guard).
    max_extent: f64,
}

impl FreeBodyConstants {
    /// The constants of `body` (a dynamic body as the peg model builds it, already in a world
    /// under `gravity` and `params`). `None` if the body has a setting this file does not
    /// repeat (locked axes, fast rotation, extra solver iterations).
    pub fn of(body: &RigidBody, gravity: Vector, params: &IntegrationParameters, max_extent: f64) -> Option<FreeBodyConstants> {
        let m = body.mass_properties();
        let plain = m.flags.is_empty()
            && body.is_dynamic()
            && !body.is_ccd_enabled()
            && body.additional_solver_iterations() == 0
            && !body.is_fast_rotation_allowed()
            && params.num_solver_iterations > 0;
        let substeps = params.num_solver_iterations;
        plain.then(|| FreeBodyConstants {
            local_com: m.local_mprops.local_com,
            inv_mass: m.effective_inv_mass,
            mass: m.effective_mass(),
            inv_inertia: m.effective_world_inv_inertia,
            gravity,
            gravity_scale: body.gravity_scale(),
            linear_damping: body.linear_damping(),
            angular_damping: body.angular_damping(),
            dt: params.dt,
            substeps,
            substep_dt: params.dt / substeps as f64,
            max_linear_velocity: params.max_linear_velocity(),
            max_angular_velocity: core::f64::consts::FRAC_PI_4 * params.inv_dt(),
            max_extent,
        })
    }
}

/// A free rigid body's state between steps, as rapier keeps it.
#[derive(Clone, Copy, Debug)]
pub struct FreeBody {
    pose: Pose,
    linvel: Vector,
    angvel: f64,
    world_com: Vector,
    user_force: Vector,
    user_torque: f64,
}

/// A step whose motion comes this close to rapier's fast-body test (half the peg's thinnest
/// half-extent per step) is not taken here: rapier would run its CCD sweep on it.
const CCD_GUARD_M: f64 = 1e-3;

impl FreeBody {
    /// The body at `pose` at rest with no force applied, as `RigidBodyBuilder` leaves it.
    pub fn at(pose: Pose, k: &FreeBodyConstants) -> FreeBody {
        FreeBody { pose, linvel: Vector::ZERO, angvel: 0.0, world_com: pose * k.local_com, user_force: Vector::ZERO, user_torque: 0.0 }
    }

    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    pub fn linvel(&self) -> Vector {
        self.linvel
    }

    pub fn angvel(&self) -> f64 {
        self.angvel
    }

    pub fn center_of_mass(&self) -> Vector {
        self.world_com
    }

    /// `reset_forces`, `reset_torques`, `add_force_at_point(force, point)`, `add_torque(torque)`.
    pub fn apply(&mut self, force: Vector, point: Vector, torque: f64) {
        if self.user_force != Vector::ZERO {
            self.user_force = Vector::ZERO;
        }
        if self.user_torque != 0.0 {
            self.user_torque = 0.0;
        }
        if force != Vector::ZERO {
            self.user_force += force;
            // rapier's `gcross` for 2-D vectors: x·y' − y·x', which is glam's `perp_dot`.
            self.user_torque += (point - self.world_com).perp_dot(force);
        }
        if torque != 0.0 {
            self.user_torque += torque;
        }
    }

    /// One physics step; `false` (and the body unchanged) where rapier would run its CCD.
    pub fn step(&mut self, k: &FreeBodyConstants) -> bool {
        let force = self.user_force + k.gravity * k.mass * k.gravity_scale;
        let torque = self.user_torque;
        let increment_angular = k.inv_inertia * torque * k.substep_dt;
        let increment_linear = force * k.inv_mass * k.substep_dt;

        let mut linear = self.linvel;
        let mut angular = self.angvel;
        let solver_pose = self.pose.prepend_translation(k.local_com);
        let (mut translation, mut rotation) = (solver_pose.translation, solver_pose.rotation);
        for _ in 0..k.substeps {
            linear += increment_linear;
            angular += increment_angular;
            if k.max_linear_velocity != f64::MAX {
                let n = linear.length();
                if n > k.max_linear_velocity {
                    linear *= k.max_linear_velocity / n;
                }
            }
            if angular.abs() > k.max_angular_velocity {
                angular = angular.signum() * k.max_angular_velocity;
            }
            integrate_linearized(linear, angular, k.substep_dt, &mut translation, &mut rotation);
        }
        if (linear.length() + angular.abs() * k.max_extent) * k.dt > CCD_GUARD_M {
            return false;
        }
        self.linvel = linear * (1.0 / (1.0 + k.dt * k.linear_damping));
        self.angvel = angular * (1.0 / (1.0 + k.dt * k.angular_damping));
        self.pose = Pose { rotation, translation }.prepend_translation(-k.local_com);
        self.world_com = self.pose * k.local_com;
        true
    }
}

/// rapier's `RigidBodyVelocity::integrate_linearized` (2-D), which is crate-private there.
fn integrate_linearized(linvel: Vector, angvel: f64, dt: f64, translation: &mut Vector, rotation: &mut Rotation) {
    let dang = angvel * dt;
    let new_cos = rotation.re - dang * rotation.im;
    let new_sin = rotation.im + dang * rotation.re;
    *rotation = Rotation::from_cos_sin_unchecked(new_cos, new_sin);
    rotation.normalize_mut();
    *translation += linvel * dt;
}
