//! A checked scenario's names resolved once into typed ids: one [`PolicyId`] per policy, one
//! [`TreeId`] per tree, each tree's policy set and [`Leaf`], each evaluated name's [`Row`]. The
//! stages, the controllers and the reports work on ids, so a tree's leaf is matched in one place
//! and a policy cannot be passed where a tree is meant; names come back only for records,
//! digests and reports. Ids follow name order, so maps keyed by them iterate as the name-keyed
//! maps (and the logs written from them) always did.

use super::types::{LeafSpec, Scenario, TreeSpec};

/// A policy of the scenario: learned, fixed or mirrored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct PolicyId(usize);

/// A search tree of the scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TreeId(usize);

/// How a tree values its new and depth-D nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Leaf {
    /// The Bayesian leaf: the best of the policy set under the node's posterior.
    Bayes,
    /// BAMCP-style: the cost of rolling `policy` out, capped at `step_cap` steps.
    Rollout { policy: PolicyId, step_cap: u32 },
}

/// What an evaluated name is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    /// A stationary policy.
    Policy(PolicyId),
    /// A deployed tree (π^p_D, or the BAMCP deployment for a rollout leaf).
    Tree(TreeId),
    /// Robust replanning with the counts of a tree.
    Replanner(TreeId),
}

/// One tree, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedTree {
    pub name: String,
    pub spec: TreeSpec,
    /// Its policy set M, in the order the scenario lists it.
    pub set: Vec<PolicyId>,
    pub leaf: Leaf,
}

/// The scenario's names and what they refer to.
#[derive(Clone, Debug, PartialEq)]
pub struct Names {
    policies: Vec<String>,
    trees: Vec<ResolvedTree>,
    replanners: Vec<(String, TreeId)>,
}

impl Names {
    /// Resolves a checked scenario (the check made every reference name something that exists;
    /// an unchecked one that does not is a bug in the caller, hence the panic).
    pub fn of(s: &Scenario) -> Names {
        let mut policies: Vec<String> = s.policy_names().into_iter().map(String::from).collect();
        policies.sort();
        let mut names = Names { policies, trees: Vec::new(), replanners: Vec::new() };
        for (name, spec) in &s.trees {
            let set = s.policy_sets[&spec.policy_set].iter().map(|p| names.policy(p)).collect();
            let leaf = match &spec.leaf {
                LeafSpec::Bayes => Leaf::Bayes,
                LeafSpec::Rollout { policy, step_cap } => Leaf::Rollout { policy: names.policy(policy), step_cap: *step_cap },
            };
            names.trees.push(ResolvedTree { name: name.clone(), spec: spec.clone(), set, leaf });
        }
        names.replanners = s.replanners.iter().map(|(name, r)| (name.clone(), names.tree(&r.tree))).collect();
        names
    }

    /// The id of policy `name`.
    pub fn policy(&self, name: &str) -> PolicyId {
        self.find_policy(name).unwrap_or_else(|| panic!("no policy `{name}` in a checked scenario"))
    }

    /// The id of policy `name`, if the scenario has it.
    pub fn find_policy(&self, name: &str) -> Option<PolicyId> {
        self.policies.binary_search_by(|p| p.as_str().cmp(name)).ok().map(PolicyId)
    }

    pub fn policy_name(&self, id: PolicyId) -> &str {
        &self.policies[id.0]
    }

    /// Every policy, in name order.
    pub fn policies(&self) -> impl Iterator<Item = (PolicyId, &str)> {
        self.policies.iter().enumerate().map(|(i, n)| (PolicyId(i), n.as_str()))
    }

    /// The id of tree `name`.
    pub fn tree(&self, name: &str) -> TreeId {
        self.find_tree(name).unwrap_or_else(|| panic!("no tree `{name}` in a checked scenario"))
    }

    /// The id of tree `name`, if the scenario has it.
    pub fn find_tree(&self, name: &str) -> Option<TreeId> {
        self.trees.iter().position(|t| t.name == name).map(TreeId)
    }

    pub fn tree_of(&self, id: TreeId) -> &ResolvedTree {
        &self.trees[id.0]
    }

    /// The names of tree `id`'s policy set, in the scenario's order.
    pub fn set_names(&self, id: TreeId) -> Vec<String> {
        self.tree_of(id).set.iter().map(|p| self.policy_name(*p).to_string()).collect()
    }

    /// Every tree, in name order.
    pub fn trees(&self) -> impl Iterator<Item = (TreeId, &ResolvedTree)> {
        self.trees.iter().enumerate().map(|(i, t)| (TreeId(i), t))
    }

    /// The policies some tree's set holds, each once, in name order: those that need J tables.
    pub fn in_policy_sets(&self) -> Vec<PolicyId> {
        let mut ids: Vec<PolicyId> = self.trees.iter().flat_map(|t| t.set.iter().copied()).collect();
        ids.sort();
        ids.dedup();
        ids
    }

    /// What the evaluated name `name` is, if anything.
    pub fn row(&self, name: &str) -> Option<Row> {
        if let Some(tree) = self.find_tree(name) {
            return Some(Row::Tree(tree));
        }
        if let Some((_, tree)) = self.replanners.iter().find(|(n, _)| n == name) {
            return Some(Row::Replanner(*tree));
        }
        self.find_policy(name).map(Row::Policy)
    }
}
