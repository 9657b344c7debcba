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
    /// Per tree: whether a row of the evaluation or of Figure 1 reads it (as itself or through a
    /// replanner). Only these are searched, and only their sets get J tables.
    read: Vec<bool>,
    replanners: Vec<(String, TreeId)>,
}

impl Names {
    /// Resolves a checked scenario (the check made every reference name something that exists;
    /// an unchecked one that does not is a bug in the caller, hence the panic).
    pub fn of(s: &Scenario) -> Names {
        let mut policies: Vec<String> = s.policy_names().into_iter().map(String::from).collect();
        policies.sort();
        let mut names = Names { policies, trees: Vec::new(), read: Vec::new(), replanners: Vec::new() };
        for (name, spec) in &s.trees {
            let set = s.policy_sets[&spec.policy_set].iter().map(|p| names.policy(p)).collect();
            let leaf = match &spec.leaf {
                LeafSpec::Bayes => Leaf::Bayes,
                LeafSpec::Rollout { policy, step_cap } => Leaf::Rollout { policy: names.policy(policy), step_cap: *step_cap },
            };
            names.trees.push(ResolvedTree { name: name.clone(), spec: spec.clone(), set, leaf });
        }
        names.replanners = s.replanners.iter().map(|(name, r)| (name.clone(), names.tree(&r.tree))).collect();
        names.read = vec![false; names.trees.len()];
        let figure1 = s.evaluation.figure1.iter().flat_map(|f| &f.policies);
        for row in s.evaluation.policies.iter().chain(figure1) {
            if let Some(Row::Tree(tree) | Row::Replanner(tree)) = names.row(row) {
                names.read[tree.0] = true;
            }
        }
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

    /// Every tree a row reads, in name order: the trees a run searches. A tree no row of the
    /// evaluation or of Figure 1 reads (the peg's p2-F outside `ci`) is left out, and with it
    /// the J tables only its set needed (at paper size F's two tables are 13 % of the J stage's
    /// CPU time); every other result is the same bytes.
    pub fn trees(&self) -> impl Iterator<Item = (TreeId, &ResolvedTree)> {
        self.trees.iter().enumerate().filter(|(i, _)| self.read[*i]).map(|(i, t)| (TreeId(i), t))
    }

    /// The trees no row reads, in name order: defined in the scenario but not searched.
    pub fn unread_trees(&self) -> impl Iterator<Item = &str> {
        self.trees.iter().zip(&self.read).filter(|(_, read)| !**read).map(|(t, _)| t.name.as_str())
    }

    /// The policies the set of a tree the run searches holds, each once, in name order: those
    /// that need J tables.
    pub fn in_policy_sets(&self) -> Vec<PolicyId> {
        let mut ids: Vec<PolicyId> = self.trees().flat_map(|(_, t)| t.set.iter().copied()).collect();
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

#[cfg(test)]
mod tests {
    const PEG: &str = include_str!("../../scenarios/peg_in_hole.toml");
    const TIGER: &str = include_str!("../../scenarios/tiger.toml");

    /// The trees searched, the trees left out and the policies given J tables, by name, for a
    /// scenario's text under `profile` and `overrides`.
    fn searched(text: &str, profile: &str, overrides: &[&str]) -> (Vec<String>, Vec<String>, Vec<String>) {
        let overrides: Vec<String> = overrides.iter().map(|o| o.to_string()).collect();
        // The model's own checks are downstream of `scenario` and beside the point here.
        let scenario = super::super::load_str_with(text, "scenario.toml", Some(profile), &overrides, &|_| Ok(())).unwrap();
        let names = super::Names::of(&scenario);
        let trees = names.trees().map(|(_, t)| t.name.clone()).collect();
        let unread = names.unread_trees().map(String::from).collect();
        let jtables = names.in_policy_sets().into_iter().map(|p| names.policy_name(p).to_string()).collect();
        (trees, unread, jtables)
    }

    /// Only the trees a row reads are searched, and only their sets get J tables: the peg's
    /// paper profile evaluates no row of F, so p2-F and the two fixed policies' tables are left
    /// out; `ci` evaluates them; a Figure 1 panel or a replanner reads its tree.
    #[test]
    fn a_run_searches_only_the_trees_its_rows_read() {
        let m2 = ["robust", "robust-left", "robust-left-mirror", "robust-mirror"];
        let (trees, unread, jtables) = searched(PEG, "paper", &[]);
        assert_eq!(trees, ["bamcp-M2", "p2-M1", "p3-M1", "p4-M1", "p4-M2", "p6-M2"]);
        assert_eq!(unread, ["p2-F"]);
        assert_eq!(jtables, m2);
        let (trees, unread, jtables) = searched(PEG, "ci", &[]);
        assert_eq!(trees, ["bamcp-M2", "p2-F", "p2-M1", "p3-M1", "p4-M1", "p4-M2", "p6-M2"]);
        assert!(unread.is_empty());
        assert_eq!(jtables, ["down", "feel", "robust", "robust-left", "robust-left-mirror", "robust-mirror"]);
        // The rows Table 1's references name, and p6-M2 in Figure 1 only.
        let rows = r#"evaluation.policies=["nominal", "robust", "p2-M1", "p3-M1", "p4-M1", "p4-M2"]"#;
        let (trees, unread, jtables) = searched(PEG, "paper", &[rows, r#"evaluation.figure1.policies=["p6-M2"]"#]);
        assert_eq!(trees, ["p2-M1", "p3-M1", "p4-M1", "p4-M2", "p6-M2"]);
        assert_eq!(unread, ["bamcp-M2", "p2-F"]);
        assert_eq!(jtables, m2);
        let (trees, _, jtables) = searched(TIGER, "ci", &[r#"evaluation.policies=["robust", "replan-M"]"#]);
        assert_eq!(trees, ["tree-d3"]);
        assert_eq!(jtables, ["listen-then-open", "open-left", "open-right"]);
        let (trees, unread, jtables) = searched(TIGER, "ci", &[r#"evaluation.policies=["robust"]"#]);
        assert_eq!((trees.len(), unread.len(), jtables.len()), (0, 3, 0));
    }
}
