//! Pr(θ_i | h, v) from the search's own outcome counts, and the leaf rule that picks the best
//! stationary policy under it.
//!
//! likelihood(o | i, h, u) = (e + v[i][h][u][o]) / (K·e + Σ_j v[i][h][u][j])
//! Pr(θ_i | h_t, v) ∝ b0(i) · Π_{t'<t} likelihood(s_{t'+1} | i, h_{t'}, u_{t'})

use super::tree::{ROOT, Tree};
use crate::learn::JTable;
use crate::scenario::Condition;

/// The Dirichlet posterior-mean likelihood of `outcome` after (node, action), per cell, times
/// `belief` in place (unnormalised).
fn multiply_likelihood(tree: &Tree, node: u32, action: u32, outcome: u32, belief: &mut [f64]) {
    let e = tree.dirichlet_e;
    let ke = f64::from(tree.outcomes) * e;
    let cells = tree.cells as usize;
    match tree.condition {
        Condition::History => {
            let edge = tree.edge(node, action);
            let child = tree.child(node, action, outcome);
            for (i, b) in belief.iter_mut().enumerate() {
                let total = tree.edge_total[edge * cells + i];
                let v = child.map_or(0, |c| tree.arrivals[c as usize * cells + i]);
                *b *= (e + f64::from(v)) / (ke + f64::from(total));
            }
        }
        Condition::State => {
            let key = (tree.outcome[node as usize], action);
            let pooled = tree.pooled.get(&key);
            for (i, b) in belief.iter_mut().enumerate() {
                let total = pooled.map_or(0, |p| p.total[i]);
                let v = pooled.and_then(|p| p.by_outcome.get(&outcome)).map_or(0, |c| c[i]);
                *b *= (e + f64::from(v)) / (ke + f64::from(total));
            }
        }
    }
}

fn normalise(belief: &mut [f64]) {
    let total: f64 = belief.iter().sum();
    if total > 0.0 {
        belief.iter_mut().for_each(|b| *b /= total);
    }
}

/// Pr(θ_i | history to `node`, counts), normalised; `prior` is b0's mass per cell.
pub fn posterior(tree: &Tree, prior: &[f64], node: u32) -> Vec<f64> {
    let mut belief = prior.to_vec();
    let mut n = node;
    while n != ROOT {
        let parent = tree.parent[n as usize];
        multiply_likelihood(tree, parent, tree.action[n as usize], tree.outcome[n as usize], &mut belief);
        normalise(&mut belief);
        n = parent;
    }
    belief
}

/// The posterior after one more step (node, action) → outcome that the tree may not hold.
pub fn extend(tree: &Tree, belief: &[f64], node: u32, action: u32, outcome: u32) -> Vec<f64> {
    let mut next = belief.to_vec();
    multiply_likelihood(tree, node, action, outcome, &mut next);
    normalise(&mut next);
    next
}

/// The leaf rule's answer: the least expected J and which policy of M gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeafChoice {
    pub value: f64,
    pub policy: usize,
}

/// min over π ∈ M of Σ_i belief_i · J[π][i][s]; ties go to the first policy of the set.
pub fn best_policy(belief: &[f64], jtables: &[&JTable], s: u32) -> LeafChoice {
    let mut best = LeafChoice { value: f64::INFINITY, policy: 0 };
    for (k, j) in jtables.iter().enumerate() {
        let value: f64 = belief.iter().enumerate().map(|(i, b)| b * j.get(i, s)).sum();
        if value < best.value {
            best = LeafChoice { value, policy: k };
        }
    }
    best
}
