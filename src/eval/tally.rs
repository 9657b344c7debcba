//! Outcome tallies: the numbers of one Table 1 row, with 95 % Wilson intervals, overall and per
//! θ bin. Sums run in episode order, so a tally is a pure function of the episode list.

use super::episode::EpisodeResult;
use crate::model::Outcome;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The 95 % Wilson score interval for `k` successes in `n` trials, as (low, high) fractions.
pub fn wilson(k: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (f64::from(n), f64::from(k) / f64::from(n));
    let centre = p + z * z / (2.0 * n);
    let spread = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let denom = 1.0 + z * z / n;
    (((centre - spread) / denom).max(0.0), ((centre + spread) / denom).min(1.0))
}

/// One evaluated row's numbers; also its log record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Tally {
    pub episodes: u32,
    pub success: u32,
    pub outside: u32,
    pub over: u32,
    /// Mean steps of the successful episodes (NaN-free: 0 when there are none).
    pub mean_steps_success: f64,
    pub mean_cost: f64,
    /// Standard error of the mean cost.
    pub cost_se: f64,
    pub bins: Vec<BinTally>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BinTally {
    pub low: f64,
    pub high: f64,
    pub episodes: u32,
    pub success: u32,
    pub mean_steps_success: f64,
    pub mean_cost: f64,
}

fn mean(sum: f64, n: u32) -> f64 {
    if n == 0 { 0.0 } else { sum / f64::from(n) }
}

impl Tally {
    /// The tally of `episodes`, with per-θ bins on `edges` (θ outside them goes to the end bins).
    pub fn new(episodes: &[EpisodeResult], edges: &[f64]) -> Tally {
        let count = |o: Outcome| episodes.iter().filter(|e| e.outcome == o).count() as u32;
        let success = count(Outcome::Goal);
        let steps: f64 = episodes.iter().filter(|e| e.outcome == Outcome::Goal).map(|e| f64::from(e.steps)).sum();
        let n = episodes.len() as u32;
        let cost_sum: f64 = episodes.iter().map(|e| e.cost).sum();
        let mean_cost = mean(cost_sum, n);
        let var: f64 = episodes.iter().map(|e| (e.cost - mean_cost).powi(2)).sum::<f64>() / f64::from(n.max(2) - 1);
        let cells = edges.len() - 1;
        let mut bins: Vec<BinTally> = (0..cells)
            .map(|i| BinTally { low: edges[i], high: edges[i + 1], episodes: 0, success: 0, mean_steps_success: 0.0, mean_cost: 0.0 })
            .collect();
        for e in episodes {
            let i = edges[1..cells].partition_point(|x| *x <= e.theta);
            let b = &mut bins[i];
            b.episodes += 1;
            b.mean_cost += e.cost;
            if e.outcome == Outcome::Goal {
                b.success += 1;
                b.mean_steps_success += f64::from(e.steps);
            }
        }
        for b in &mut bins {
            b.mean_steps_success = mean(b.mean_steps_success, b.success);
            b.mean_cost = mean(b.mean_cost, b.episodes);
        }
        Tally {
            episodes: n,
            success,
            outside: count(Outcome::Outside),
            over: count(Outcome::Running),
            mean_steps_success: mean(steps, success),
            mean_cost,
            cost_se: (var / f64::from(n.max(1))).sqrt(),
            bins,
        }
    }

    /// A percentage of all episodes.
    pub fn percent(&self, k: u32) -> f64 {
        100.0 * f64::from(k) / f64::from(self.episodes.max(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_a_reference_value() {
        // 45 of 50: the textbook interval is [0.7864, 0.9565].
        let (lo, hi) = wilson(45, 50);
        assert!((lo - 0.7864).abs() < 1e-4 && (hi - 0.9565).abs() < 1e-4, "{lo} {hi}");
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn tally_counts_and_bins() {
        let ep = |theta, steps, outcome| EpisodeResult { theta, steps, cost: f64::from(steps), outcome, switch: None };
        let eps = [ep(-1.0, 3, Outcome::Goal), ep(1.0, 5, Outcome::Goal), ep(1.5, 50, Outcome::Running), ep(0.5, 2, Outcome::Outside)];
        let t = Tally::new(&eps, &[-2.0, 0.0, 2.0]);
        assert_eq!((t.success, t.outside, t.over, t.episodes), (2, 1, 1, 4));
        assert_eq!(t.mean_steps_success, 4.0);
        assert_eq!(t.bins[0].episodes, 1);
        assert_eq!(t.bins[1].success, 1);
        assert_eq!(t.mean_cost, 15.0);
    }
}
