//! Policies deployed from a finished tree.
//!
//! π^p_D(M): follow the tree's greedy action while the observed history stays in the tree and
//! shallower than D; at depth D, or as soon as the history leaves the tree, pick the π ∈ M with
//! the least expected J under the posterior from the final counts, and follow it to the end.
//! A BAMCP-style tree (rollout leaf) switches to its rollout policy instead.
//!
//! Robust replanning: re-choose the best π ∈ M by the same posterior at every step, and take
//! that π's action. After the history leaves the tree the posterior is frozen at its last value.

use super::posterior::{best_policy, extend, posterior};
use super::tree::{Action, NodeId, Obs, ROOT, Tree};
use crate::learn::{Controller, Handover, JTable, Policy};

/// Whom a deployed tree hands over to once it stops following the tree.
pub enum Handoff<'a> {
    /// The best π ∈ M under the posterior (the Bayesian leaf's rule): M's J tables and policies,
    /// in the policy set's order.
    BestOf { jtables: Vec<&'a JTable>, policies: Vec<&'a Policy> },
    /// BAMCP: the tree's rollout policy.
    Rollout(&'a Policy),
}

/// π^p_D(M) (or the BAMCP baseline for a `Rollout` handoff).
pub struct Deployed<'a> {
    tree: &'a Tree,
    prior: &'a [f64],
    handoff: Handoff<'a>,
    node: Option<NodeId>,
    /// Posterior carried past the tree's edge (the step that left it).
    belief: Option<Vec<f64>>,
    /// The policy followed since the handover.
    follow: Option<&'a Policy>,
    t: u32,
    switch: Option<Handover>,
}

impl<'a> Deployed<'a> {
    pub fn new(tree: &'a Tree, prior: &'a [f64], handoff: Handoff<'a>) -> Deployed<'a> {
        Deployed { tree, prior, handoff, node: Some(ROOT), belief: None, follow: None, t: 0, switch: None }
    }

    /// Whether the episode is past its handover (the tree no longer chooses).
    pub fn has_switched(&self) -> bool {
        self.follow.is_some()
    }

    fn switch_to(&mut self, s: u32) {
        let (policy, predicted) = match &self.handoff {
            Handoff::Rollout(p) => (*p, None),
            Handoff::BestOf { jtables, policies } => {
                let belief = match (&self.belief, self.node) {
                    (Some(b), _) => b.clone(),
                    (None, Some(node)) => posterior(self.tree, self.prior, node),
                    (None, None) => self.prior.to_vec(),
                };
                let best = best_policy(&belief, jtables, s);
                (policies[best.policy], Some(best.value))
            }
        };
        self.follow = Some(policy);
        let node = self.node.take().map(|n| n.index() as u32);
        self.switch = Some(Handover::Switched { policy: policy.name.clone(), step: self.t, node, predicted });
    }
}

impl Controller for Deployed<'_> {
    fn begin(&mut self) {
        self.node = Some(ROOT);
        self.belief = None;
        self.follow = None;
        self.t = 0;
        self.switch = None;
    }

    fn act(&mut self, s: u32) -> u32 {
        if let Some(node) = self.node {
            let at_depth = self.tree.depth[node.index()] >= self.tree.depth_limit;
            match self.tree.greedy(node) {
                Some(u) if !at_depth => return u.0,
                _ => self.switch_to(s),
            }
        }
        if self.follow.is_none() {
            self.switch_to(s);
        }
        self.follow.expect("switched above").act(s)
    }

    fn observe(&mut self, action: u32, outcome: u32) {
        self.t += 1;
        if let Some((node, action, outcome)) = step_along(self.tree, &mut self.node, action, outcome) {
            let here = posterior(self.tree, self.prior, node);
            self.belief = Some(extend(self.tree, &here, node, action, outcome));
        }
    }

    fn handover(&self) -> Option<Handover> {
        self.switch.clone()
    }
}

/// Moves `at` along an observed step: to the child if it is a running node, else off the tree
/// (`None`). Returns the step when the tree never saw its outcome from the node it left, whose
/// edge counts still give the step's likelihood.
pub(super) fn step_along(tree: &Tree, at: &mut Option<NodeId>, action: u32, outcome: u32) -> Option<(NodeId, Action, Obs)> {
    let node = (*at)?;
    let (action, outcome) = (Action(action), Obs(outcome));
    let child = tree.child(node, action, outcome);
    *at = child.filter(|c| !tree.is_terminal(*c));
    child.is_none().then_some((node, action, outcome))
}

/// Robust replanning over M with a tree's posterior.
pub struct Replanner<'a> {
    tree: &'a Tree,
    prior: &'a [f64],
    jtables: Vec<&'a JTable>,
    policies: Vec<&'a Policy>,
    node: Option<NodeId>,
    belief: Vec<f64>,
    last: Option<usize>,
    changes: u32,
}

impl<'a> Replanner<'a> {
    pub fn new(tree: &'a Tree, prior: &'a [f64], jtables: Vec<&'a JTable>, policies: Vec<&'a Policy>) -> Replanner<'a> {
        Replanner { tree, prior, jtables, policies, node: Some(ROOT), belief: prior.to_vec(), last: None, changes: 0 }
    }
}

impl Controller for Replanner<'_> {
    fn begin(&mut self) {
        self.node = Some(ROOT);
        self.belief = self.prior.to_vec();
        self.last = None;
        self.changes = 0;
    }

    fn act(&mut self, s: u32) -> u32 {
        if let Some(node) = self.node {
            self.belief = posterior(self.tree, self.prior, node);
        }
        let k = best_policy(&self.belief, &self.jtables, s).policy;
        if self.last.is_some_and(|l| l != k) {
            self.changes += 1;
        }
        self.last = Some(k);
        self.policies[k].act(s)
    }

    fn observe(&mut self, action: u32, outcome: u32) {
        if let Some((node, action, outcome)) = step_along(self.tree, &mut self.node, action, outcome) {
            self.belief = extend(self.tree, &self.belief, node, action, outcome);
        }
    }

    fn handover(&self) -> Option<Handover> {
        self.last.map(|k| Handover::Replanned { last: self.policies[k].name.clone(), changes: self.changes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The handover as (policy, step) for a deployed tree and (last policy, changes) for a
    /// replanner.
    fn switched(c: &impl Controller) -> Option<(String, u32)> {
        c.handover().map(|h| match h {
            Handover::Switched { policy, step, .. } => (policy, step),
            Handover::Replanned { last, changes } => (last, changes),
        })
    }

    /// A deployed tree's handover node and the J its leaf rule predicted there.
    fn predicted(c: &impl Controller) -> (Option<u32>, Option<f64>) {
        match c.handover() {
            Some(Handover::Switched { node, predicted, .. }) => (node, predicted),
            other => panic!("not a deployed tree's handover: {other:?}"),
        }
    }
    use crate::learn::PolicySource;
    use crate::scenario::Condition;

    const PRIOR: [f64; 2] = [0.5, 0.5];

    /// 2 actions, 2 θ cells, 2 running states (K = 4, outcome 2 = GOAL), e = 1, D = 2:
    ///
    /// ```text
    /// root (s0) ─u1→ n1 (s1, depth 1) ─u0→ n2 (s1, depth 2)
    ///           └u0→ n3 (s0)
    /// ```
    /// Root: (u0) n 3, Q 5, total [0, 3] → n3 [0, 3]; (u1) n 8, Q 4, total [8, 0] → n1 [8, 0];
    /// greedy u1. n1: (u0) n 4, Q 2, total [4, 0] → n2 [4, 0]; u1 untried; greedy u0.
    ///
    /// Posteriors (cell 0's share p; likelihood (1 + v)/(4 + total)):
    ///   root: prior, p = 1/2.
    ///   n1: l = [9/12, 1/4] → [3/4, 1/4].
    ///   n2: l = [5/8, 1/4]; ∝ [3/4·5/8, 1/4·1/4] = [15/32, 2/32] → p = 15/17.
    ///   root, u1 → s0 (unseen): l = [1/12, 1/4]; ∝ [1/24, 3/24] → p = 1/4.
    ///   n1, u0 → s0 (unseen): l = [1/8, 1/4]; ∝ [3/32, 2/32] → p = 3/5.
    fn fixture() -> Tree {
        let mut t = Tree::new(2, 2, 2, 2, 1.0, Condition::History, Obs(0));
        let (n1, _) = t.child_or_insert(ROOT, Action(1), Obs(1));
        let (n2, _) = t.child_or_insert(n1, Action(0), Obs(1));
        let (n3, _) = t.child_or_insert(ROOT, Action(0), Obs(0));
        assert_eq!((n1, n2, n3), (NodeId(1), NodeId(2), NodeId(3)));
        let edge = |t: &mut Tree, node: NodeId, u: u32, n: u32, q: f64, total: [u32; 2], child: NodeId| {
            let e = t.edge(node, Action(u));
            (t.edge_n[e], t.edge_q[e]) = (n, q);
            t.edge_total[e * 2..e * 2 + 2].copy_from_slice(&total);
            t.arrivals[child.index() * 2..child.index() * 2 + 2].copy_from_slice(&total);
        };
        edge(&mut t, ROOT, 0, 3, 5.0, [0, 3], n3);
        edge(&mut t, ROOT, 1, 8, 4.0, [8, 0], n1);
        edge(&mut t, n1, 0, 4, 2.0, [4, 0], n2);
        t
    }

    /// left = u0 everywhere, right = u1 everywhere. J as [cell 0, cell 1] per state:
    ///   left:  s0 [3, 0], s1 [1, 0];   right: s0 [0, 2], s1 [0, 4].
    /// So at s0 left costs 3p and right 2(1 − p): left iff p < 2/5;
    ///    at s1 left costs p  and right 4(1 − p): left iff p < 4/5.
    /// By belief: prior (1/2): s0 right, s1 left. n1 (3/4): s0 right, s1 left. n2 (15/17): s0 right,
    /// s1 right. Off at the root (1/4): s0 left, s1 left. Off at n1 (3/5): s0 right, s1 left.
    fn policy_set() -> ([JTable; 2], [Policy; 2]) {
        let j = |name: &str, value: [f64; 4]| JTable {
            policy: name.into(),
            cells: 2,
            states: 2,
            value: value.to_vec(),
            visits: vec![1; 4],
            fallback: 100.0,
            transitions: 0,
        };
        let p = |name: &str, u: u32| Policy { name: name.into(), source: PolicySource::Fixed, actions: vec![u, u] };
        // Row-major [cell][state]: [c0 s0, c0 s1, c1 s0, c1 s1].
        ([j("left", [3.0, 1.0, 0.0, 0.0]), j("right", [0.0, 0.0, 2.0, 4.0])], [p("left", 0), p("right", 1)])
    }

    #[test]
    fn fixture_posteriors_are_the_hand_computed_ones() {
        let t = fixture();
        assert_eq!(posterior(&t, &PRIOR, NodeId(1)), [0.75, 0.25]);
        let n2 = posterior(&t, &PRIOR, NodeId(2));
        assert!((n2[0] - 15.0 / 17.0).abs() <= 1e-15, "{n2:?}");
        assert_eq!(extend(&t, &PRIOR, ROOT, Action(1), Obs(0)), [0.25, 0.75]);
        let off = extend(&t, &[0.75, 0.25], NodeId(1), Action(0), Obs(0));
        assert!((off[0] - 0.6).abs() <= 1e-15, "{off:?}");
    }

    /// Plays `steps` (state, then the (action, outcome) observed after acting, if any) and returns
    /// the actions taken.
    fn play(c: &mut impl Controller, steps: &[(u32, Option<u32>)]) -> Vec<u32> {
        c.begin();
        steps
            .iter()
            .map(|(s, outcome)| {
                let u = c.act(*s);
                if let Some(o) = outcome {
                    c.observe(u, *o);
                }
                u
            })
            .collect()
    }

    #[test]
    fn deployed_follows_the_tree_to_depth_d_then_the_best_policy_by_the_posterior_there() {
        let t = fixture();
        let (j, p) = policy_set();
        let mut d = Deployed::new(&t, &PRIOR, Handoff::BestOf { jtables: vec![&j[0], &j[1]], policies: vec![&p[0], &p[1]] });
        // Root: greedy u1 → s1 (n1); n1: greedy u0 → s1 (n2, depth D); at n2 in s1 the posterior
        // p = 15/17 picks right (left 15/17 > right 8/17; n1's or the prior's belief would pick
        // left), whose u1 it plays from then on.
        assert_eq!(play(&mut d, &[(0, Some(1)), (1, Some(1)), (1, Some(0)), (0, Some(1)), (1, None)]), vec![1, 0, 1, 1, 1]);
        assert_eq!(switched(&d), Some(("right".to_string(), 2)));
        // right at s1 costs 4(1 − p) = 8/17 under n2's posterior.
        let (node, value) = predicted(&d);
        assert_eq!(node, Some(2));
        assert!((value.unwrap() - 8.0 / 17.0).abs() <= 1e-15, "{value:?}");
    }

    #[test]
    fn deployed_switches_when_the_history_leaves_the_tree_and_never_again() {
        let t = fixture();
        let (j, p) = policy_set();
        let mut d = Deployed::new(&t, &PRIOR, Handoff::BestOf { jtables: vec![&j[0], &j[1]], policies: vec![&p[0], &p[1]] });
        // Root: u1 → s0, not a child of (root, u1): p = 1/4, in s0 left (3/4 < 3/2; the prior
        // would pick right). Then left's u0, even in s1 where it is still the best.
        assert_eq!(play(&mut d, &[(0, Some(0)), (0, Some(1)), (1, Some(1)), (1, None)]), vec![1, 0, 0, 0]);
        assert_eq!(switched(&d), Some(("left".to_string(), 1)));
        assert_eq!(predicted(&d), (None, Some(0.75)), "off the tree: left at s0 costs 3p = 3/4");
        // Off at n1 (u0 → s0 unseen): p = 3/5, in s0 right (0.8 < 1.8). Later in s1, where that
        // belief would now pick left (0.6 < 1.6), it keeps right: one switch per episode.
        assert_eq!(play(&mut d, &[(0, Some(1)), (1, Some(0)), (0, Some(1)), (1, Some(1)), (1, None)]), vec![1, 0, 1, 1, 1]);
        assert_eq!(switched(&d), Some(("right".to_string(), 2)));
        // `begin` resets: the depth-D episode again.
        assert_eq!(play(&mut d, &[(0, Some(1)), (1, Some(1)), (1, None)]), vec![1, 0, 1]);
        assert_eq!(switched(&d), Some(("right".to_string(), 2)));
        d.begin();
        assert_eq!(switched(&d), None);
    }

    #[test]
    fn deployed_switches_at_depth_d_even_where_the_tree_has_a_greedy_action() {
        let mut t = fixture();
        t.depth_limit = 1;
        let (j, p) = policy_set();
        let mut d = Deployed::new(&t, &PRIOR, Handoff::BestOf { jtables: vec![&j[0], &j[1]], policies: vec![&p[0], &p[1]] });
        // n1 is at depth 1 = D: instead of its greedy u0 it switches by n1's p = 3/4: in s1 left
        // (3/4 < 1), and keeps left's u0 in s0 (where p = 3/4 would pick right).
        assert_eq!(play(&mut d, &[(0, Some(1)), (1, Some(0)), (0, None)]), vec![1, 0, 0]);
        assert_eq!(switched(&d), Some(("left".to_string(), 1)));
    }

    #[test]
    fn deployed_switches_at_once_on_an_untried_root() {
        let t = Tree::new(2, 2, 2, 2, 1.0, Condition::History, Obs(0));
        let (j, p) = policy_set();
        let mut d = Deployed::new(&t, &PRIOR, Handoff::BestOf { jtables: vec![&j[0], &j[1]], policies: vec![&p[0], &p[1]] });
        // The prior in s1: left (1/2 < 2); then left in s0 too (the prior would pick right there).
        assert_eq!(play(&mut d, &[(1, Some(0)), (0, None)]), vec![0, 0]);
        assert_eq!(switched(&d), Some(("left".to_string(), 0)));
    }

    #[test]
    fn a_bamcp_tree_switches_to_its_rollout_policy() {
        let t = fixture();
        let roll = Policy { name: "roll".into(), source: PolicySource::Fixed, actions: vec![1, 0] };
        let mut d = Deployed::new(&t, &PRIOR, Handoff::Rollout(&roll));
        assert_eq!(play(&mut d, &[(0, Some(1)), (1, Some(1)), (1, Some(0)), (0, None)]), vec![1, 0, 0, 1]);
        assert_eq!(switched(&d), Some(("roll".to_string(), 2)));
        assert_eq!(predicted(&d), (Some(2), None), "a rollout handoff predicts nothing");
        assert_eq!(play(&mut d, &[(0, Some(0)), (1, None)]), vec![1, 0]);
        assert_eq!(switched(&d), Some(("roll".to_string(), 1)));
    }

    #[test]
    fn replanner_rechooses_every_step_by_the_posterior_of_the_history() {
        let t = fixture();
        let (j, p) = policy_set();
        let mut r = Replanner::new(&t, &PRIOR, vec![&j[0], &j[1]], vec![&p[0], &p[1]]);
        // Root, prior, s0: right (u1) → n1. n1, p = 3/4, s1: left (u0) → n2. n2, p = 15/17, s1:
        // right (u1) → s0, but (n2, u1) was never tried: l = [1/4, 1/4], p stays 15/17 and is
        // frozen. s1: right; s0: right. Changes: right → left → right = 2.
        assert_eq!(play(&mut r, &[(0, Some(1)), (1, Some(1)), (1, Some(0)), (1, Some(1)), (0, None)]), vec![1, 0, 1, 1, 1]);
        assert_eq!(switched(&r), Some(("right".to_string(), 2)));
        // Off at n1 (u0 → s0 unseen), p = 3/5 from then on: s0 right, s1 left, s0 right.
        // right, left, right, left, right: 4 changes.
        assert_eq!(play(&mut r, &[(0, Some(1)), (1, Some(0)), (0, Some(1)), (1, Some(0)), (0, None)]), vec![1, 0, 1, 0, 1]);
        assert_eq!(switched(&r), Some(("right".to_string(), 4)));
        // Off at the root: p = 1/4 is kept (the prior would pick right in s0): left throughout.
        assert_eq!(play(&mut r, &[(0, Some(0)), (0, Some(1)), (1, Some(0)), (0, None)]), vec![1, 0, 0, 0]);
        assert_eq!(switched(&r), Some(("left".to_string(), 1)));
        r.begin();
        assert_eq!(switched(&r), None);
    }
}
