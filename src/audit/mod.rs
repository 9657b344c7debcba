//! Checking runs against their logs and against each other: `replay` re-runs a logged run and
//! compares record by record, `spot` re-simulates sampled transitions from their logged inputs,
//! `diff` says what changed between two run files; `reuse` lends a run's policies and J tables
//! to a new one.

mod diff;
mod first_difference;
mod replay;
mod reuse;
mod spot;

pub use diff::{DigestRow, KeyChange, RunDiff, diff_runs, differing_keys, scenario_changes, settings, stage_digest_rows};
pub use first_difference::first_difference;
pub use replay::{Divergence, ReplayReport, replay, replay_stage};
pub use reuse::{logged_jtables, logged_policies, upstream};
pub use spot::{SpotReport, spot_check};
