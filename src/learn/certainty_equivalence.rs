//! Robust certainty equivalence (PEG_IN_HOLE.md §2.11): the same θ-sampled, ε-greedy
//! exploration as robust Q-learning, but every transition only counts (s, u) → outcome with its
//! cost, and every `resolve_every` episodes Q is re-solved on the estimated model:
//!
//!   Q(s, u) = c̄(s, u) + Σ_o n(s, u, o) / n(s, u) · [o running] · min_u' Q(o, u')
//!
//! by Gauss-Seidel sweeps over visited (s, u) in ascending index order. Unvisited pairs stay 0
//! (optimistic), so the greedy policy keeps exploring them. Counts live in ordered containers:
//! the sweep order, hence every float sum, is the same in every run.

use super::robust_q::{QTable, Update};
use std::collections::BTreeMap;

/// What one (s, u) pair has seen.
#[derive(Clone, Debug, Default)]
struct Experience {
    n: u32,
    cost_sum: f64,
    /// (outcome, count), sorted by outcome; `running` per outcome is implied by its index.
    next: Vec<(u32, u32)>,
}

pub struct CertaintyEquivalence {
    resolve_every: u32,
    max_sweeps: u32,
    tolerance: f64,
    counts: BTreeMap<(u32, u32), Experience>,
}

impl CertaintyEquivalence {
    pub fn new(resolve_every: u32, max_sweeps: u32, tolerance: f64) -> CertaintyEquivalence {
        CertaintyEquivalence { resolve_every, max_sweeps, tolerance, counts: BTreeMap::new() }
    }

    /// Gauss-Seidel on the estimated model; returns the sweeps used.
    fn solve(&self, q: &mut QTable) -> u32 {
        for sweep in 1..=self.max_sweeps {
            let mut largest = 0.0f64;
            for (&(s, u), e) in &self.counts {
                let n = f64::from(e.n);
                let mut value = e.cost_sum / n;
                for (o, k) in &e.next {
                    if *o < q.states {
                        value += f64::from(*k) / n * q.min_value(*o);
                    }
                }
                let i = q.at(s, u);
                largest = largest.max((value - q.q[i]).abs());
                q.q[i] = value;
            }
            if largest < self.tolerance {
                return sweep;
            }
        }
        self.max_sweeps
    }
}

impl Update for CertaintyEquivalence {
    fn transition(&mut self, q: &mut QTable, s: u32, u: u32, cost: f64, outcome: u32, _alpha: f64) {
        let e = self.counts.entry((s, u)).or_default();
        e.n += 1;
        e.cost_sum += cost;
        match e.next.binary_search_by_key(&outcome, |(o, _)| *o) {
            Ok(i) => e.next[i].1 += 1,
            Err(i) => e.next.insert(i, (outcome, 1)),
        }
        let i = q.at(s, u);
        q.updates[i] += 1;
    }

    fn episode_end(&mut self, q: &mut QTable, episode: u32, last: bool) {
        if (episode + 1).is_multiple_of(self.resolve_every) || last {
            self.solve(q);
        }
    }

    /// `transition` only counts; Q changes only at the re-solves.
    fn frozen_blocks(&self) -> Option<u32> {
        Some(self.resolve_every)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-state chain: s0 —u0→ s1 (cost 1), s1 —u0→ GOAL (cost 1), u1 loops back (cost 1).
    #[test]
    fn solves_a_small_known_model_exactly() {
        let mut q = QTable::new(2, 2);
        let mut ce = CertaintyEquivalence::new(1, 100, 1e-12);
        let goal = 2;
        for _ in 0..3 {
            ce.transition(&mut q, 0, 0, 1.0, 1, 0.0);
            ce.transition(&mut q, 1, 0, 1.0, goal, 0.0);
            ce.transition(&mut q, 1, 1, 1.0, 0, 0.0);
        }
        ce.episode_end(&mut q, 0, false);
        assert_eq!(q.value(1, 0), 1.0);
        assert_eq!(q.value(0, 0), 2.0);
        // Unvisited (0, 1) stays optimistic at 0, so (1, 1) = c̄ + (3/3)·min_u Q(0, u)
        // = 1 + 1·min(Q(0, 0) = 2, Q(0, 1) = 0) = 1 + 0 = 1 (every step exact in f64).
        assert_eq!(q.value(0, 1), 0.0);
        assert_eq!(q.value(1, 1), 1.0, "min over s0's actions includes the unvisited 0");
        assert_eq!(q.best_action(1), 0);
    }
}
