//! Parameters of the peg-in-hole model (`[model] kind = "peg_in_hole"`). SI units, unit last
//! in every name; the values in `scenarios/peg_in_hole.toml` come from ../shared/PEG_IN_HOLE.md
//! §2 (a reconstruction: the paper publishes none of them).

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PegParams {
    // Geometry.
    pub peg_width_m: f64,
    pub peg_length_m: f64,
    /// Hole width minus peg width.
    pub clearance_m: f64,
    pub hole_depth_m: f64,
    /// 45° chamfer on both inner top edges of the hole.
    pub chamfer_m: f64,
    pub block_width_m: f64,
    pub block_height_m: f64,
    // Physics.
    pub peg_mass_kg: f64,
    pub friction: f64,
    pub gravity_m_per_s2: f64,
    // Wrist: spring-damper from the commanded hand pose to the peg's grip point (top centre).
    pub wrist_stiffness_n_per_m: f64,
    pub wrist_damping_n_s_per_m: f64,
    pub wrist_angular_stiffness_n_m_per_rad: f64,
    pub wrist_angular_damping_n_m_s_per_rad: f64,
    // Solver.
    pub dt_s: f64,
    pub solver_iterations: u32,
    pub length_unit_m: f64,
    pub contact_frequency_hz: f64,
    pub contact_damping_ratio: f64,
    pub max_corrective_velocity_normalized: f64,
    // Actions: hand increments.
    pub step_x_m: f64,
    pub step_y_m: f64,
    pub step_angle_rad: f64,
    /// The hand target is ramped linearly over this time.
    pub ramp_s: f64,
    // Our stationarity rule: pose change per step / dt below both thresholds for `rest_steps`
    // consecutive steps, with a cap on the hold (counted and logged when hit).
    pub rest_linear_m_per_s: f64,
    pub rest_angular_rad_per_s: f64,
    pub rest_steps: u32,
    pub hold_cap_s: f64,
    /// Initial states hang at rest for this long before the first transition.
    pub hang_s: f64,
    // Start states.
    /// The evaluation start: hand pose (x, y, angle).
    pub start_hand_m_m_rad: [f64; 3],
    /// Probability that a training start is the evaluation start.
    pub train_start_probability: f64,
    /// Otherwise the hand is uniform in this box: [x_low, x_high, y_low, y_high, angle_low, angle_high].
    pub train_box_m_m_rad: [f64; 6],
    /// Training starts touching the workpiece harder than this are redrawn.
    pub train_touch_fy_n: f64,
    // Termination.
    /// GOAL when the tip is at or below this height.
    pub goal_y_m: f64,
    /// OUTSIDE when |x| > limit, y > limit, |angle| > limit, |fx| > limit, fy outside [low, high], |torque| > limit.
    pub limit_x_m: f64,
    pub limit_y_high_m: f64,
    pub limit_angle_rad: f64,
    pub limit_fx_n: f64,
    pub limit_fy_low_n: f64,
    pub limit_fy_high_n: f64,
    pub limit_torque_n_m: f64,
}
