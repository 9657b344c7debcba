//! Checking runs against their logs and against each other: `replay` re-runs a logged run and
//! compares record by record, `spot` re-simulates sampled transitions from their logged inputs,
//! `diff` says what changed between two run files.

mod diff;
mod first_difference;
mod replay;
mod spot;

pub use diff::{RunDiff, diff_runs};
pub use first_difference::first_difference;
pub use replay::{Divergence, ReplayReport, replay, replay_stage, stage_of};
pub use spot::{SpotReport, spot_check};
