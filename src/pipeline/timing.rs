//! Stage timings: wall and CPU time, transitions and physics work per stage. Timing observes
//! only; nothing here feeds a result.

use crate::model::{Model, Work};
use serde::Serialize;
use std::time::Instant;

/// The stage name of the run's whole-process row in timings.md (stages and the log together).
pub const TOTAL_ROW: &str = "total (stages + log)";

/// Wall and CPU time of one stage, and the transitions it simulated.
#[derive(Clone, Debug, Serialize)]
pub struct StageTiming {
    pub stage: String,
    pub wall_s: f64,
    pub transitions: u64,
    /// Physics steps the model simulated in the stage (0 for models without physics).
    pub physics_steps: u64,
    /// Transitions of the stage that hit the model's hold cap.
    pub hold_caps: u64,
    /// Transitions of the stage the model answered from memory (free-space peg transitions).
    pub remembered: u64,
    /// Of `physics_steps`, those the model took without its engine's world (the peg's free body).
    pub alone_steps: u64,
    /// CPU time of the whole process during the stage (all threads).
    pub cpu_s: f64,
    /// The process's peak resident memory during the stage in bytes (see [`Clock::start`]).
    pub peak_memory_bytes: u64,
}

/// CPU seconds this process has used so far (all threads), from /proc; 0 where unavailable.
pub fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else { return 0.0 };
    // Fields after the command name (which may contain spaces): utime and stime are 14 and 15.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else { return 0.0 };
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(0.0);
    // fields[0] is field 3 (state); utime is field 14 → index 11, stime 15 → 12. 100 ticks/s on Linux.
    (ticks(11) + ticks(12)) / 100.0
}

/// The process's peak resident memory so far in bytes (`VmHWM`, from /proc); 0 where unavailable.
pub fn peak_memory_bytes() -> u64 {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else { return 0 };
    let line = status.lines().find(|l| l.starts_with("VmHWM:"));
    line.and_then(|l| l.split_whitespace().nth(1)).and_then(|kb| kb.parse::<u64>().ok()).map_or(0, |kb| kb * 1024)
}

/// Starts a new peak for [`peak_memory_bytes`] (Linux: `5` into `/proc/self/clear_refs` sets
/// `VmHWM` to the current resident size), so each stage's peak is its own rather than the
/// largest of the stages before it. Where that is refused the peak stays the run's so far.
fn restart_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// A stage's stopwatch: wall time, CPU time and the model's work counters at its start.
pub struct Clock {
    start: Instant,
    cpu_s: f64,
    work: Work,
}

impl Clock {
    pub fn start<M: Model>(model: &M) -> Clock {
        restart_peak_memory();
        Clock { start: Instant::now(), cpu_s: process_cpu_seconds(), work: model.work() }
    }

    /// The timing of the stage `stage` that started at this clock and simulated `transitions`.
    pub fn stop<M: Model>(self, model: &M, stage: &str, transitions: u64) -> StageTiming {
        let work = model.work();
        StageTiming {
            stage: stage.into(),
            wall_s: self.start.elapsed().as_secs_f64(),
            transitions,
            physics_steps: work.physics_steps - self.work.physics_steps,
            hold_caps: work.hold_caps - self.work.hold_caps,
            remembered: work.remembered - self.work.remembered,
            alone_steps: work.alone_steps - self.work.alone_steps,
            cpu_s: process_cpu_seconds() - self.cpu_s,
            peak_memory_bytes: peak_memory_bytes(),
        }
    }
}
