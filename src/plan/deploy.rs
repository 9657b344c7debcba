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
use super::tree::{ROOT, Tree};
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
    node: Option<u32>,
    /// Posterior carried past the tree's edge (the step that left it).
    belief: Option<Vec<f64>>,
    /// The policy followed since the handover.
    follow: Option<&'a Policy>,
    t: u32,
    switch: Option<(String, u32)>,
}

impl<'a> Deployed<'a> {
    pub fn new(tree: &'a Tree, prior: &'a [f64], handoff: Handoff<'a>) -> Deployed<'a> {
        Deployed { tree, prior, handoff, node: Some(ROOT), belief: None, follow: None, t: 0, switch: None }
    }

    fn switch_to(&mut self, s: u32) {
        let policy = match &self.handoff {
            Handoff::Rollout(p) => *p,
            Handoff::BestOf { jtables, policies } => {
                let belief = match (&self.belief, self.node) {
                    (Some(b), _) => b.clone(),
                    (None, Some(node)) => posterior(self.tree, self.prior, node),
                    (None, None) => self.prior.to_vec(),
                };
                policies[best_policy(&belief, jtables, s).policy]
            }
        };
        self.follow = Some(policy);
        self.node = None;
        self.switch = Some((policy.name.clone(), self.t));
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
            let at_depth = self.tree.depth[node as usize] >= self.tree.depth_limit;
            match self.tree.greedy(node) {
                Some(u) if !at_depth => return u,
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
        let Some(node) = self.node else { return };
        match self.tree.child(node, action, outcome) {
            Some(child) if !self.tree.is_terminal(child) => self.node = Some(child),
            Some(_) => self.node = None,
            None => {
                let here = posterior(self.tree, self.prior, node);
                self.belief = Some(extend(self.tree, &here, node, action, outcome));
                self.node = None;
            }
        }
    }

    fn handover(&self) -> Option<Handover> {
        self.switch.clone().map(|(policy, step)| Handover::Switched { policy, step })
    }
}

/// Robust replanning over M with a tree's posterior.
pub struct Replanner<'a> {
    tree: &'a Tree,
    prior: &'a [f64],
    jtables: Vec<&'a JTable>,
    policies: Vec<&'a Policy>,
    node: Option<u32>,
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
        let Some(node) = self.node else { return };
        match self.tree.child(node, action, outcome) {
            Some(child) if !self.tree.is_terminal(child) => self.node = Some(child),
            Some(_) => self.node = None,
            None => {
                self.belief = extend(self.tree, &self.belief, node, action, outcome);
                self.node = None;
            }
        }
    }

    fn handover(&self) -> Option<Handover> {
        self.last.map(|k| Handover::Replanned { last: self.policies[k].name.clone(), changes: self.changes })
    }
}
