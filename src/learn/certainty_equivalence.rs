//! Robust certainty equivalence (PEG_IN_HOLE.md §2.11): the same θ-sampled, ε-greedy
//! exploration as robust Q-learning, but every transition only counts (s, u) → outcome with its
//! cost, and every `resolve_every` episodes Q is re-solved on the estimated model:
//!
//!   Q(s, u) = c̄(s, u) + Σ_o n(s, u, o) / n(s, u) · [o running] · min_u' Q(o, u')
//!
//! by Gauss-Seidel sweeps over visited (s, u) in ascending index order. Unvisited pairs stay 0
//! (optimistic), so the greedy policy keeps exploring them; the last re-solve may instead keep to
//! the tried actions ([`LastSolve`]). Counts live in ordered containers: the sweep order, hence
//! every float sum, is the same in every run.

use super::robust_q::{QTable, Update};
use crate::scenario::LastSolve;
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
    last_solve: LastSolve,
    /// The largest single-transition cost seen: what `LastSolve::Tried` charges for the unknown.
    worst_cost: f64,
    counts: BTreeMap<(u32, u32), Experience>,
}

impl CertaintyEquivalence {
    pub fn new(resolve_every: u32, max_sweeps: u32, tolerance: f64) -> CertaintyEquivalence {
        CertaintyEquivalence {
            resolve_every,
            max_sweeps,
            tolerance,
            last_solve: LastSolve::Optimistic,
            worst_cost: 0.0,
            counts: BTreeMap::new(),
        }
    }

    pub fn with_last_solve(self, last_solve: LastSolve) -> CertaintyEquivalence {
        CertaintyEquivalence { last_solve, ..self }
    }

    /// A running successor's value: min_u Q over all its actions (untried ones read 0), or with
    /// `tried` over the actions tried there, `worst_cost` where none was.
    fn successor_value(&self, q: &QTable, o: u32, tried: bool) -> f64 {
        if !tried {
            return q.min_value(o);
        }
        q.min_tried_value(o).unwrap_or(self.worst_cost)
    }

    /// Gauss-Seidel on the estimated model; returns the sweeps used.
    fn solve(&self, q: &mut QTable, tried: bool) -> u32 {
        for sweep in 1..=self.max_sweeps {
            let mut largest = 0.0f64;
            for (&(s, u), e) in &self.counts {
                let n = f64::from(e.n);
                let mut value = e.cost_sum / n;
                for (o, k) in &e.next {
                    if *o < q.states {
                        value += f64::from(*k) / n * self.successor_value(q, *o, tried);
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
        self.worst_cost = self.worst_cost.max(cost);
        match e.next.binary_search_by_key(&outcome, |(o, _)| *o) {
            Ok(i) => e.next[i].1 += 1,
            Err(i) => e.next.insert(i, (outcome, 1)),
        }
        let i = q.at(s, u);
        q.updates[i] += 1;
    }

    fn episode_end(&mut self, q: &mut QTable, episode: u32, last: bool) {
        if last && self.last_solve == LastSolve::Tried {
            self.solve(q, true);
        } else if (episode + 1).is_multiple_of(self.resolve_every) || last {
            self.solve(q, false);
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

    /// The same model with `LastSolve::Tried`: the last re-solve takes s0's minimum over its one
    /// tried action, so the loop (1, 1) costs 1 + Q(0, 0) instead of reading the untried (0, 1)
    /// as free; a successor never acted from (s2, reached once) reads the largest cost seen.
    #[test]
    fn the_tried_last_solve_values_only_tried_actions() {
        let mut q = QTable::new(3, 2);
        let mut ce = CertaintyEquivalence::new(1, 100, 1e-12).with_last_solve(LastSolve::Tried);
        let goal = 3;
        for _ in 0..3 {
            ce.transition(&mut q, 0, 0, 1.0, 1, 0.0);
            ce.transition(&mut q, 1, 0, 1.0, goal, 0.0);
            ce.transition(&mut q, 1, 1, 1.0, 0, 0.0);
        }
        // s1 —u0→ s2 once at cost 4 (an episode cut there): s2 was never acted from.
        ce.transition(&mut q, 1, 0, 4.0, 2, 0.0);
        ce.episode_end(&mut q, 0, false);
        // Not the last episode: the ordinary optimistic re-solve, s2 reads 0.
        assert_eq!(q.value(1, 0), (3.0 + 4.0) / 4.0);
        assert_eq!(q.value(1, 1), 1.0);
        ce.episode_end(&mut q, 1, true);
        // Q(1, 0) = 7/4 + 1/4 · 4 (s2 at the worst cost) = 2.75; Q(0, 0) = 1 + 2.75.
        assert_eq!(q.value(1, 0), 2.75);
        assert_eq!(q.value(0, 0), 3.75);
        assert_eq!(q.value(1, 1), 1.0 + 3.75);
        assert_eq!(q.value(0, 1), 0.0, "untried entries are left as they were");
        assert_eq!(q.best_tried_action(0), 0);
    }
}
