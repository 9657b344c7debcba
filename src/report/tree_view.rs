//! A logged search tree, inspected offline: select a node by its readable path, or the most
//! visited nodes where the leaf rule picks a given policy, and describe each node (visits, Q per
//! action, the posterior over θ cells, the leaf's pick) as a typed view that the text, JSON and
//! DOT printers of `tenon tree` share.

use crate::error::{Error, Result};
use crate::grid::ThetaGrid;
use crate::learn::JTable;
use crate::log::RunLog;
use crate::model::{Describe, outcome_label};
use crate::plan::{Action, NodeId, ROOT, Tree, best_policy, expected_j, posterior, weighted_visits};
use crate::scenario::{Leaf, Names, Scenario};
use serde::Serialize;

/// One edge of a described node.
#[derive(Clone, Debug, Serialize)]
pub struct ActionView {
    pub action: String,
    pub n: u32,
    pub q: f64,
    pub children: usize,
}

/// The posterior mass of one θ cell [low, high).
#[derive(Clone, Debug, Serialize)]
pub struct CellView {
    pub low: f64,
    pub high: f64,
    pub p: f64,
}

/// The leaf rule's pick at a node: the policy of M, its expected J, and the J-episode visits
/// behind that value as the posterior weighs them (Σ_i b_i·n_i): a small count says the value may
/// be a lucky mean (the winner's curse, docs/calibration.md issue 10 step 3).
#[derive(Clone, Debug, Serialize)]
pub struct LeafView {
    pub policy: String,
    pub value: f64,
    pub visits: f64,
    /// Every member of M at the node, in the set's order: what the pick won against (a slow
    /// member that wins by a hair, or against a member J never saw here, shows only in these).
    pub members: Vec<MemberJ>,
}

/// One member of M at a leaf: its posterior-weighted J and the J visits behind it.
#[derive(Clone, Debug, Serialize)]
pub struct MemberJ {
    pub policy: String,
    pub value: f64,
    pub visits: f64,
}

/// One node, described.
#[derive(Clone, Debug, Serialize)]
pub struct NodeView {
    pub id: u32,
    pub parent: Option<u32>,
    /// The action from the parent.
    pub via: Option<String>,
    /// action,outcome,… from the root (empty at the root).
    pub path: String,
    pub depth: u32,
    pub state: String,
    /// Simulations through the node's edges.
    pub n: u32,
    pub arrivals: u32,
    pub greedy: Option<String>,
    pub actions: Vec<ActionView>,
    pub posterior: Vec<CellView>,
    /// `None` for terminal nodes and rollout-leaf trees.
    pub leaf: Option<LeafView>,
}

/// A tree from a run log with what it takes to evaluate its leaf rule.
pub struct LoggedTree {
    name: String,
    tree: Tree,
    /// The policy set's name, its policies' names and J tables (no J tables for a rollout leaf).
    set_name: String,
    set: Vec<String>,
    jtables: Vec<JTable>,
    grid: ThetaGrid,
}

/// What to show of a tree.
pub enum Selection<'a> {
    /// The node at `path` (`None`: the root) and `depth` levels below it, the `top` most visited
    /// children of each node.
    Subtree { path: Option<&'a str>, depth: u32, top: Option<usize> },
    /// Node `id` (as handovers.md names it) and `depth` levels below it, like `Subtree`.
    Node { id: u32, depth: u32, top: Option<usize> },
    /// The `top` most visited nodes where the leaf rule picks `policy`.
    LeafPicks { policy: &'a str, top: usize },
    /// At most `limit` nodes, most visited first, grown from the root so that every node's parent
    /// is among them (what the browser explorer embeds of a large tree).
    MostVisited { limit: usize },
}

impl LoggedTree {
    /// The tree's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// How many nodes the tree has (at least the root).
    pub fn node_count(&self) -> u32 {
        self.tree.len()
    }

    /// The names of the tree's policy set, in set order.
    pub fn policies(&self) -> &[String] {
        &self.set
    }

    /// Tree `name` of the run (default: the first tree Table 1 evaluates, else the first by name).
    pub fn read(model: &dyn Describe, log: &RunLog, scenario: &Scenario, name: Option<&str>) -> Result<LoggedTree> {
        let names = Names::of(scenario);
        let name = match name {
            Some(n) => n.to_string(),
            None => scenario
                .evaluation
                .policies
                .iter()
                .find(|p| scenario.trees.contains_key(*p))
                .cloned()
                .or_else(|| names.trees().next().map(|(_, t)| t.name.clone()))
                .ok_or_else(|| Error::Usage("the run has no trees".into()))?,
        };
        if names.unread_trees().any(|t| t == name) {
            let searched: Vec<&str> = names.trees().map(|(_, t)| t.name.as_str()).collect();
            return Err(Error::Usage(format!(
                "{}: tree `{name}` is in the scenario but the run did not search it, as no row of the evaluation or of Figure 1 reads it (searched: {})",
                log.file,
                searched.join(", ")
            )));
        }
        let tree = log.tree(scenario, model.num_states(), &name)?;
        let id = names.tree(&name);
        let resolved = names.tree_of(id);
        let set = names.set_names(id);
        let jtables = match resolved.leaf {
            Leaf::Bayes => log.jtables(&set)?,
            Leaf::Rollout { .. } => Vec::new(),
        };
        Ok(LoggedTree { name, tree, set_name: resolved.spec.policy_set.clone(), set, jtables, grid: ThetaGrid::of(&scenario.theta) })
    }

    /// The leaf rule's pick at `node`, for a Bayesian-leaf tree and a non-terminal node.
    fn leaf(&self, node: NodeId, belief: &[f64]) -> Option<LeafView> {
        if self.jtables.is_empty() || self.tree.is_terminal(node) {
            return None;
        }
        let refs: Vec<&JTable> = self.jtables.iter().collect();
        let s = self.tree.outcome[node.index()].0;
        let choice = best_policy(belief, &refs, s);
        let members: Vec<MemberJ> = self
            .set
            .iter()
            .zip(&refs)
            .map(|(policy, j)| MemberJ { policy: policy.clone(), value: expected_j(belief, j, s), visits: weighted_visits(belief, j, s) })
            .collect();
        let visits = members[choice.policy].visits;
        Some(LeafView { policy: self.set[choice.policy].clone(), value: choice.value, visits, members })
    }

    /// The selected nodes, described, in display order.
    pub fn select(&self, model: &dyn Describe, selection: &Selection<'_>) -> Result<Vec<NodeView>> {
        let tree = &self.tree;
        let nodes = match *selection {
            Selection::Subtree { path, depth, top } => {
                let mut nodes = Vec::new();
                collect(tree, resolve(model, tree, path)?, depth, top, &mut nodes);
                nodes
            }
            Selection::Node { id, depth, top } => {
                if id >= tree.len() {
                    return Err(Error::Usage(format!("--node {id}: tree `{}` has nodes 0 to {}", self.name, tree.len() - 1)));
                }
                let mut nodes = Vec::new();
                collect(tree, NodeId(id), depth, top, &mut nodes);
                nodes
            }
            Selection::LeafPicks { policy, top } => {
                if !self.set.iter().any(|p| p == policy) {
                    return Err(Error::Usage(format!(
                        "--leaf-picks: expected a policy of {} ({}), found `{policy}`",
                        self.set_name,
                        self.set.join(", ")
                    )));
                }
                if self.jtables.is_empty() {
                    return Err(Error::Usage(format!("--leaf-picks: tree `{}` has a rollout leaf, not the Bayesian leaf rule", self.name)));
                }
                let mut found: Vec<(u32, NodeId)> = tree
                    .nodes()
                    .filter(|n| self.leaf(*n, &posterior(tree, &self.grid.mass, *n)).is_some_and(|l| l.policy == policy))
                    .map(|n| (tree.visits(n) + tree.arrivals_total(n), n))
                    .collect();
                found.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
                found.into_iter().take(top).map(|(_, n)| n).collect()
            }
            Selection::MostVisited { limit } => most_visited(tree, limit),
        };
        Ok(nodes.into_iter().map(|n| self.describe(model, n)).collect())
    }

    fn describe(&self, model: &dyn Describe, node: NodeId) -> NodeView {
        let (tree, grid) = (&self.tree, &self.grid);
        let action = |u: Action| model.actions()[u.0 as usize].to_string();
        let belief = posterior(tree, &grid.mass, node);
        let path: Vec<String> = tree.path(node).iter().map(|(u, o)| format!("{},{}", action(*u), outcome_label(model, o.0))).collect();
        NodeView {
            id: node.0,
            parent: (node != ROOT).then(|| tree.parent[node.index()].0),
            via: (node != ROOT).then(|| action(tree.action[node.index()])),
            path: path.join(","),
            depth: tree.depth[node.index()],
            state: outcome_label(model, tree.outcome[node.index()].0),
            n: tree.visits(node),
            arrivals: tree.arrivals_total(node),
            greedy: tree.greedy(node).map(action),
            actions: tree
                .all_actions()
                .map(|u| {
                    let e = tree.edge(node, u);
                    ActionView { action: action(u), n: tree.edge_n[e], q: tree.edge_q[e], children: tree.children[e].len() }
                })
                .collect(),
            posterior: belief.iter().enumerate().map(|(i, p)| CellView { low: grid.edges[i], high: grid.edges[i + 1], p: *p }).collect(),
            leaf: self.leaf(node, &belief),
        }
    }
}

/// The node at a readable path (action,outcome,… with outcomes as printed), or the root.
fn resolve(model: &dyn Describe, tree: &Tree, path: Option<&str>) -> Result<NodeId> {
    let Some(path) = path.filter(|p| !p.is_empty()) else { return Ok(ROOT) };
    let parts = split_path(path);
    let mut node = ROOT;
    for pair in parts.chunks(2) {
        let action = model
            .actions()
            .iter()
            .position(|a| *a == pair[0])
            .ok_or_else(|| Error::Usage(format!("--path: expected an action ({}), found `{}`", model.actions().join(", "), pair[0])))?;
        let action = Action(action as u32);
        let Some(label) = pair.get(1) else {
            return Err(Error::Usage(format!("--path: `{}` needs the outcome that followed it", pair[0])));
        };
        let kids = &tree.children[tree.edge(node, action)];
        let found = kids.iter().find(|(o, _)| outcome_label(model, o.0) == *label);
        node = match found {
            Some((_, child)) => *child,
            None => {
                let known: Vec<String> = kids.iter().map(|(o, _)| outcome_label(model, o.0)).collect();
                return Err(Error::Usage(format!("--path: after `{}` expected one of [{}], found `{label}`", pair[0], known.join(", "))));
            }
        };
    }
    Ok(node)
}

/// Splits `a,(1,2),b,GOAL` at the commas outside parentheses.
fn split_path(path: &str) -> Vec<&str> {
    let (mut parts, mut depth, mut start) = (Vec::new(), 0i32, 0);
    for (i, c) in path.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(path[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(path[start..].trim());
    parts
}

fn collect(tree: &Tree, node: NodeId, depth: u32, top: Option<usize>, out: &mut Vec<NodeId>) {
    out.push(node);
    if depth == 0 {
        return;
    }
    let mut kids: Vec<(u32, NodeId)> = tree
        .all_actions()
        .flat_map(|u| tree.children[tree.edge(node, u)].iter().map(|(_, c)| (tree.visits(*c) + tree.arrivals_total(*c), *c)))
        .collect();
    kids.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for (_, child) in kids.into_iter().take(top.unwrap_or(usize::MAX)) {
        collect(tree, child, depth - 1, top, out);
    }
}

/// Best-first from the root by weight (visits + arrivals, ties to the lower id): the `limit`
/// heaviest nodes whose parents are all included, in the order they were taken.
fn most_visited(tree: &Tree, limit: usize) -> Vec<NodeId> {
    let weight = |n: NodeId| tree.visits(n) + tree.arrivals_total(n);
    let mut frontier = std::collections::BinaryHeap::from([(weight(ROOT), std::cmp::Reverse(ROOT))]);
    let mut out = Vec::new();
    while let Some((_, std::cmp::Reverse(node))) = frontier.pop() {
        if out.len() == limit {
            break;
        }
        out.push(node);
        for u in tree.all_actions() {
            frontier.extend(tree.children[tree.edge(node, u)].iter().map(|(_, c)| (weight(*c), std::cmp::Reverse(*c))));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn paths_split_at_commas_outside_state_tuples() {
        assert_eq!(super::split_path("left, (4,5,5,1,0,2),cw,GOAL"), ["left", "(4,5,5,1,0,2)", "cw", "GOAL"]);
        assert_eq!(super::split_path("listen,heard-left"), ["listen", "heard-left"]);
    }
}
