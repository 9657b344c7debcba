//! Pr(θ_i | h, v) from the search's own outcome counts, and the leaf rule that picks the best
//! stationary policy under it.
//!
//! likelihood(o | i, h, u) = (e + v[i][h][u][o]) / (K·e + Σ_j v[i][h][u][j]), or with the pooled
//! prior α > 0: (v[i][h][u][o] + α·p̄(o)) / (Σ_j v[i][h][u][j] + α), p̄(o) the outcome's frequency
//! at (h, u) over all cells (with e per outcome)
//! Pr(θ_i | h_t, v) ∝ b0(i) · Π_{t'<t} likelihood(s_{t'+1} | i, h_{t'}, u_{t'})

use super::tree::{Action, NodeId, Obs, ROOT, Tree};
use crate::learn::JTable;
use crate::scenario::Condition;

/// The Dirichlet posterior-mean likelihood of `outcome` after (node, action), per cell, times
/// `belief` in place (unnormalised).
fn multiply_likelihood(tree: &Tree, node: NodeId, action: Action, outcome: Obs, belief: &mut [f64]) {
    let cells = tree.cells as usize;
    match tree.condition {
        Condition::History => {
            let edge = tree.edge(node, action);
            let child = tree.child(node, action, outcome);
            let arrivals = |i: usize| child.map_or(0, |c| tree.arrivals[c.index() * cells + i]);
            times_likelihood(tree, belief, |i| (arrivals(i), tree.edge_total[edge * cells + i]));
        }
        Condition::State => {
            let pooled = tree.pooled.get(&(tree.outcome[node.index()], action));
            let arrivals = pooled.and_then(|p| p.by_outcome.get(&outcome));
            times_likelihood(tree, belief, |i| (arrivals.map_or(0, |c| c[i]), pooled.map_or(0, |p| p.total[i])));
        }
    }
}

/// `belief` times the likelihood per cell from `counts(i)` = (arrivals at the outcome, total):
/// the scalar prior e, or the pooled prior α·p̄ when the tree has one.
fn times_likelihood(tree: &Tree, belief: &mut [f64], counts: impl Fn(usize) -> (u32, u32)) {
    let e = tree.dirichlet_e;
    let ke = f64::from(tree.outcomes) * e;
    let alpha = tree.dirichlet_pooled;
    if alpha > 0.0 {
        // The outcome's frequency pooled over cells, summed in cell order.
        let (v_all, total_all) =
            (0..belief.len()).map(&counts).fold((0u64, 0u64), |(v, t), (vi, ti)| (v + u64::from(vi), t + u64::from(ti)));
        let pooled = (e + v_all as f64) / (ke + total_all as f64);
        for (i, b) in belief.iter_mut().enumerate() {
            let (v, total) = counts(i);
            *b *= (f64::from(v) + alpha * pooled) / (f64::from(total) + alpha);
        }
    } else {
        for (i, b) in belief.iter_mut().enumerate() {
            let (v, total) = counts(i);
            *b *= (e + f64::from(v)) / (ke + f64::from(total));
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
pub fn posterior(tree: &Tree, prior: &[f64], node: NodeId) -> Vec<f64> {
    let mut belief = prior.to_vec();
    let mut n = node;
    while n != ROOT {
        let parent = tree.parent[n.index()];
        multiply_likelihood(tree, parent, tree.action[n.index()], tree.outcome[n.index()], &mut belief);
        normalise(&mut belief);
        n = parent;
    }
    belief
}

/// The posterior after one more step (node, action) → outcome that the tree may not hold.
pub fn extend(tree: &Tree, belief: &[f64], node: NodeId, action: Action, outcome: Obs) -> Vec<f64> {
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
        let value = expected_j(belief, j, s);
        if value < best.value {
            best = LeafChoice { value, policy: k };
        }
    }
    best
}

/// Σ_i belief_i · J[i][s]: one policy's value at s under the belief, summed in cell order.
pub fn expected_j(belief: &[f64], j: &JTable, s: u32) -> f64 {
    belief.iter().enumerate().map(|(i, b)| b * j.get(i, s)).sum()
}

/// Σ_i belief_i · n_i(s): the J visits behind a policy's value at s, as the belief weighs them.
pub fn weighted_visits(belief: &[f64], j: &JTable, s: u32) -> f64 {
    belief.iter().enumerate().map(|(i, b)| b * f64::from(j.visits_at(i, s))).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::tree::PooledEdge;
    use std::collections::BTreeMap;

    const PRIOR: [f64; 2] = [0.5, 0.5];
    use crate::plan::tree::ids::{o, u};

    /// |got − want| ≤ 1e-15 per cell, for answers that are not dyadic.
    fn close(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 1e-15, "{got:?} vs {want:?}");
        }
    }

    /// 2 actions, 2 θ cells, 2 running states, so K = 4 (outcome 2 = GOAL, 3 = OUTSIDE), e = 1:
    /// likelihood = (1 + v) / (4 + total).
    ///
    /// ```text
    /// root (s0) ─u0→ n1 (s1) ─u1→ n3 (s0) ─u0→ n4 (s1)
    ///           └u0→ n2 (GOAL)
    /// ```
    /// Per-edge counts [cell 0, cell 1]: (root, u0) total [4, 4], n1 [2, 0], n2 [2, 4];
    /// (n1, u1) total [2, 0], n3 [2, 0]; (n3, u0) total [2, 0], n4 [2, 0]. Pooled by (state of
    /// the parent, action), as `count` builds them: (s0, u0) = (root, u0) + (n3, u0): total [6, 4],
    /// outcome 1 [4, 0], outcome 2 [2, 4]; (s1, u1) = (n1, u1): total [2, 0], outcome 0 [2, 0].
    fn fixture(condition: Condition) -> (Tree, [NodeId; 4]) {
        let mut t = Tree::new(2, 2, 2, 3, 1.0, condition, o(0));
        let (n1, _) = t.child_or_insert(ROOT, u(0), o(1));
        let (n2, _) = t.child_or_insert(ROOT, u(0), o(2));
        let (n3, _) = t.child_or_insert(n1, u(1), o(0));
        let (n4, _) = t.child_or_insert(n3, u(0), o(1));
        let set = |t: &mut Tree, node: NodeId, action: u32, total: [u32; 2]| {
            let e = t.edge(node, u(action));
            t.edge_total[e * 2..e * 2 + 2].copy_from_slice(&total);
        };
        let arrive = |t: &mut Tree, node: NodeId, v: [u32; 2]| t.arrivals[node.index() * 2..node.index() * 2 + 2].copy_from_slice(&v);
        set(&mut t, ROOT, 0, [4, 4]);
        arrive(&mut t, n1, [2, 0]);
        arrive(&mut t, n2, [2, 4]);
        set(&mut t, n1, 1, [2, 0]);
        arrive(&mut t, n3, [2, 0]);
        set(&mut t, n3, 0, [2, 0]);
        arrive(&mut t, n4, [2, 0]);
        t.pooled
            .insert((o(0), u(0)), PooledEdge { total: vec![6, 4], by_outcome: BTreeMap::from([(o(1), vec![4, 0]), (o(2), vec![2, 4])]) });
        t.pooled.insert((o(1), u(1)), PooledEdge { total: vec![2, 0], by_outcome: BTreeMap::from([(o(0), vec![2, 0])]) });
        (t, [n1, n2, n3, n4])
    }

    #[test]
    fn history_posterior_multiplies_the_edge_likelihoods_along_the_path() {
        let (t, [n1, n2, n3, n4]) = fixture(Condition::History);
        assert_eq!(posterior(&t, &PRIOR, ROOT), PRIOR);
        // n1: l = [(1+2)/(4+4), (1+0)/(4+4)] = [3/8, 1/8]; ½·l = [3/16, 1/16] → [3/4, 1/4].
        assert_eq!(posterior(&t, &PRIOR, n1), [0.75, 0.25]);
        // n2 (GOAL): l = [(1+2)/8, (1+4)/8] = [3/8, 5/8], already normalised.
        assert_eq!(posterior(&t, &PRIOR, n2), [0.375, 0.625]);
        // n3: (n1, u1 → s0) l = [(1+2)/(4+2), (1+0)/(4+0)] = [1/2, 1/4], times n1's [3/8, 1/8]:
        // ∝ [3/16, 1/32] = [6/32, 1/32] → [6/7, 1/7].
        close(&posterior(&t, &PRIOR, n3), &[6.0 / 7.0, 1.0 / 7.0]);
        // n4: (n3, u0 → s1) l = [(1+2)/(4+2), 1/4] = [1/2, 1/4] again:
        // ∝ [3/8·1/2·1/2, 1/8·1/4·1/4] = [3/32, 1/128] = [12/128, 1/128] → [12/13, 1/13].
        close(&posterior(&t, &PRIOR, n4), &[12.0 / 13.0, 1.0 / 13.0]);
        // A skewed prior [1/4, 3/4] at n1: [1/4·3/8, 3/4·1/8] = [3/32, 3/32] → [1/2, 1/2].
        assert_eq!(posterior(&t, &[0.25, 0.75], n1), [0.5, 0.5]);
    }

    #[test]
    fn state_posterior_reads_the_counts_pooled_by_the_parents_state() {
        let (t, [n1, n2, n3, n4]) = fixture(Condition::State);
        assert_eq!(posterior(&t, &PRIOR, ROOT), PRIOR);
        // n1: pooled (s0, u0) outcome 1: l = [(1+4)/(4+6), (1+0)/(4+4)] = [1/2, 1/8] → [4/5, 1/5]
        // (the per-edge counts would give [3/4, 1/4]).
        close(&posterior(&t, &PRIOR, n1), &[0.8, 0.2]);
        // n2: pooled (s0, u0) outcome 2: l = [(1+2)/10, (1+4)/8] = [3/10, 5/8] = [12/40, 25/40]
        // → [12/37, 25/37].
        close(&posterior(&t, &PRIOR, n2), &[12.0 / 37.0, 25.0 / 37.0]);
        // n3: pooled (s1, u1) outcome 0 — the key is n1's state s1, not n3's s0:
        // l = [(1+2)/(4+2), (1+0)/(4+0)] = [1/2, 1/4]; ∝ [1/2·1/2, 1/8·1/4] = [1/4, 1/32] → [8/9, 1/9].
        close(&posterior(&t, &PRIOR, n3), &[8.0 / 9.0, 1.0 / 9.0]);
        // n4: (s0, u0) outcome 1 once more: ∝ [1/4·1/2, 1/32·1/8] = [1/8, 1/256] → [32/33, 1/33].
        close(&posterior(&t, &PRIOR, n4), &[32.0 / 33.0, 1.0 / 33.0]);
    }

    #[test]
    fn the_pooled_prior_reads_a_cell_the_edge_never_saw_as_the_pooled_frequency() {
        let (mut t, [n1, _, n3, _]) = fixture(Condition::History);
        t.dirichlet_pooled = 2.0;
        // n1: (root, u0) totals [4, 4], arrivals [2, 0]; pooled p̄ = (e + 2)/(K·e + 8) = 3/12 = 1/4.
        // l = [(2 + 2·1/4)/(4 + 2), (0 + 2·1/4)/(4 + 2)] = [5/12, 1/12] → [5/6, 1/6].
        close(&posterior(&t, &PRIOR, n1), &[5.0 / 6.0, 1.0 / 6.0]);
        // n3: (n1, u1) totals [2, 0], arrivals [2, 0]; p̄ = (1 + 2)/(4 + 2) = 1/2. Cell 1 never took
        // the edge and reads p̄: l = [(2 + 1)/(2 + 2), (0 + 1)/(0 + 2)] = [3/4, 1/2] (the scalar
        // prior reads it as 1/4, evidence against it). ∝ [5/6·3/4, 1/6·1/2] = [15/24, 2/24] → [15/17, 2/17].
        close(&posterior(&t, &PRIOR, n3), &[15.0 / 17.0, 2.0 / 17.0]);
        // An edge never tried: p̄ = e/(K·e) = 1/4 = l for both cells, so the belief is unchanged.
        assert_eq!(extend(&t, &[0.75, 0.25], n1, u(0), o(3)), [0.75, 0.25]);
    }

    #[test]
    fn posteriors_sum_to_one() {
        for condition in [Condition::History, Condition::State] {
            let (t, _) = fixture(condition);
            for node in t.nodes() {
                for prior in [[0.5, 0.5], [0.25, 0.75], [0.9, 0.1]] {
                    let p = posterior(&t, &prior, node);
                    assert!((p.iter().sum::<f64>() - 1.0).abs() <= 2.0 * f64::EPSILON, "{condition:?} node {node:?}: {p:?}");
                }
            }
        }
    }

    #[test]
    fn extend_with_an_outcome_the_tree_never_saw_uses_v_equal_zero() {
        let (t, [n1, _, n3, _]) = fixture(Condition::History);
        let here = [0.75, 0.25];
        // (n1, u1) was tried [2, 0] times and always led to s0; outcome s1 was never seen:
        // l = [(1+0)/(4+2), (1+0)/(4+0)] = [1/6, 1/4]; ∝ [3/4·1/6, 1/4·1/4] = [1/8, 1/16] → [2/3, 1/3].
        close(&extend(&t, &here, n1, u(1), o(1)), &[2.0 / 3.0, 1.0 / 3.0]);
        // (n1, u0) was never tried: l = [1/4, 1/4] for every outcome, so the belief is unchanged.
        assert_eq!(extend(&t, &here, n1, u(0), o(3)), here);
        // Extending n1's posterior by an existing child's step gives that child's posterior.
        close(&extend(&t, &posterior(&t, &PRIOR, n1), n1, u(1), o(0)), &posterior(&t, &PRIOR, n3));

        let (t, [_, _, n3, n4]) = fixture(Condition::State);
        // (s0, u0) pooled: total [6, 4], outcome 3 (OUTSIDE) never seen: l = [1/10, 1/8], a ratio
        // of 4 : 5 → [4/9, 5/9].
        close(&extend(&t, &PRIOR, n3, u(0), o(3)), &[4.0 / 9.0, 5.0 / 9.0]);
        // n4 is in s1, and (s1, u0) has no pooled entry at all: l = [1/4, 1/4].
        assert_eq!(extend(&t, &here, n4, u(0), o(1)), here);
    }

    fn jtable(name: &str, value: [f64; 4]) -> JTable {
        // Row-major [cell][state]: [c0 s0, c0 s1, c1 s0, c1 s1].
        JTable { policy: name.into(), cells: 2, states: 2, value: value.to_vec(), visits: vec![1; 4], fallback: 100.0, transitions: 0 }
    }

    #[test]
    fn best_policy_takes_the_least_expected_j_and_the_first_on_ties() {
        let a = jtable("a", [0.0, 4.0, 0.0, 8.0]);
        let b = jtable("b", [1.0, 6.0, 1.0, 2.0]);
        let c = jtable("c", [-1.0, 2.0, 3.0, 10.0]);
        let belief = [0.75, 0.25];
        // s1: a = 3/4·4 + 1/4·8 = 5, b = 3/4·6 + 1/4·2 = 5, c = 3/4·2 + 1/4·10 = 4.
        assert_eq!(best_policy(&belief, &[&a, &b], 1), LeafChoice { value: 5.0, policy: 0 });
        assert_eq!(best_policy(&belief, &[&b, &a], 1), LeafChoice { value: 5.0, policy: 0 });
        assert_eq!(best_policy(&belief, &[&a, &b, &c], 1), LeafChoice { value: 4.0, policy: 2 });
        // s0: a = 0, b = 1, c = 3/4·(−1) + 1/4·3 = 0: a tie of a and c goes to the first listed.
        assert_eq!(best_policy(&belief, &[&a, &b, &c], 0), LeafChoice { value: 0.0, policy: 0 });
        assert_eq!(best_policy(&belief, &[&c, &b, &a], 0), LeafChoice { value: 0.0, policy: 0 });
        assert_eq!(best_policy(&belief, &[&b, &c, &a], 0), LeafChoice { value: 0.0, policy: 1 });
        // Under [1/4, 3/4] at s1: a = 1 + 6 = 7, b = 1.5 + 1.5 = 3, c = 0.5 + 7.5 = 8.
        assert_eq!(best_policy(&[0.25, 0.75], &[&a, &b, &c], 1), LeafChoice { value: 3.0, policy: 1 });
    }

    #[test]
    fn weighted_visits_are_the_visits_behind_a_value_as_the_belief_weighs_them() {
        let mut b = jtable("b", [1.0, 6.0, 1.0, 2.0]);
        b.visits = vec![40, 2, 40, 10];
        assert_eq!(weighted_visits(&[0.25, 0.75], &b, 1), 8.0);
        assert_eq!(weighted_visits(&[1.0, 0.0], &b, 0), 40.0);
    }
}
