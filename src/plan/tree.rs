//! The search tree as parallel arrays indexed by node and edge (edge = node·A + u). Node ids
//! are creation order, so a tree is a pure function of the simulations that built it. Nodes,
//! actions and discrete outcomes are distinct types ([`NodeId`], [`Action`], [`Obs`]), so a call
//! cannot swap them; all three serialise as their `u32`, so the digests see plain integers.

use crate::scenario::{Condition, TreeSpec};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A node: its creation order (the root is 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct NodeId(pub u32);

/// An action: its index in the model's action list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Action(pub u32);

/// A discrete outcome of a transition: the next discrete state, GOAL or OUTSIDE (the model's
/// `observe`); at the root, the root's discrete state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Obs(pub u32);

impl NodeId {
    /// The node's position in the per-node arrays.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// The root's id.
pub const ROOT: NodeId = NodeId(0);
/// The root's "action from parent".
pub const NO_ACTION: Action = Action(u32::MAX);

/// Outcome counts pooled by (discrete state, action), for `condition = "state"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PooledEdge {
    /// Σ_j v[i][c][u][j], per θ cell.
    pub total: Vec<u32>,
    /// v[i][c][u][o] per outcome o, per θ cell.
    pub by_outcome: BTreeMap<Obs, Vec<u32>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    pub actions: u32,
    pub cells: u32,
    /// Non-terminal discrete states; outcomes ≥ this are GOAL / OUTSIDE.
    pub states: u32,
    pub depth_limit: u32,
    /// K: distinct discrete outcomes (states + GOAL + OUTSIDE).
    pub outcomes: u32,
    pub dirichlet_e: f64,
    /// α of the pooled prior (`TreeSpec::dirichlet_pooled`); 0 is the scalar prior e. Not part
    /// of the tree's bytes (the scenario digest holds it), so trees without it hash as before;
    /// a tree read back from bytes sets it from its spec ([`Tree::from_nodes`] does so itself).
    #[serde(skip)]
    pub dirichlet_pooled: f64,
    pub condition: Condition,
    // Per node.
    pub parent: Vec<NodeId>,
    pub action: Vec<Action>,
    pub outcome: Vec<Obs>,
    pub depth: Vec<u32>,
    /// v[i][parent][action][outcome]: simulations with θ in cell i that arrived here. [node][cell].
    pub arrivals: Vec<u32>,
    // Per edge.
    pub edge_n: Vec<u32>,
    pub edge_q: Vec<f64>,
    /// Σ over outcomes of the edge's arrivals, per cell. [edge][cell].
    pub edge_total: Vec<u32>,
    /// Children of each edge, sorted by outcome.
    pub children: Vec<Vec<(Obs, NodeId)>>,
    /// Pooled counts by (the parent's discrete state, action), only when the condition is `state`.
    pub pooled: BTreeMap<(Obs, Action), PooledEdge>,
}

impl Tree {
    /// A tree holding only the root, at discrete state `root_state`.
    pub fn new(actions: u32, cells: u32, states: u32, depth_limit: u32, dirichlet_e: f64, condition: Condition, root_state: Obs) -> Tree {
        let mut tree = Tree {
            actions,
            cells,
            states,
            depth_limit,
            outcomes: states + 2,
            dirichlet_e,
            dirichlet_pooled: 0.0,
            condition,
            parent: Vec::new(),
            action: Vec::new(),
            outcome: Vec::new(),
            depth: Vec::new(),
            arrivals: Vec::new(),
            edge_n: Vec::new(),
            edge_q: Vec::new(),
            edge_total: Vec::new(),
            children: Vec::new(),
            pooled: BTreeMap::new(),
        };
        tree.push_node(ROOT, NO_ACTION, root_state, 0);
        tree
    }

    pub fn len(&self) -> u32 {
        self.parent.len() as u32
    }

    pub fn is_empty(&self) -> bool {
        self.parent.is_empty()
    }

    /// Every node, in creation order.
    pub fn nodes(&self) -> impl Iterator<Item = NodeId> + use<> {
        (0..self.len()).map(NodeId)
    }

    /// Every action, in index order.
    pub fn all_actions(&self) -> impl Iterator<Item = Action> + use<> {
        (0..self.actions).map(Action)
    }

    pub fn edge(&self, node: NodeId, action: Action) -> usize {
        (node.0 * self.actions + action.0) as usize
    }

    pub fn is_terminal(&self, node: NodeId) -> bool {
        self.outcome[node.index()].0 >= self.states
    }

    /// Visits of a node: Σ over its edges.
    pub fn visits(&self, node: NodeId) -> u32 {
        let e = self.edge(node, Action(0));
        self.edge_n[e..e + self.actions as usize].iter().sum()
    }

    pub fn child(&self, node: NodeId, action: Action, outcome: Obs) -> Option<NodeId> {
        let kids = &self.children[self.edge(node, action)];
        kids.binary_search_by_key(&outcome, |(o, _)| *o).ok().map(|i| kids[i].1)
    }

    /// The child for (action, outcome), created if new; returns (child, created).
    pub fn child_or_insert(&mut self, node: NodeId, action: Action, outcome: Obs) -> (NodeId, bool) {
        let e = self.edge(node, action);
        match self.children[e].binary_search_by_key(&outcome, |(o, _)| *o) {
            Ok(i) => (self.children[e][i].1, false),
            Err(i) => {
                let id = NodeId(self.len());
                let depth = self.depth[node.index()] + 1;
                self.push_node(node, action, outcome, depth);
                self.children[e].insert(i, (outcome, id));
                (id, true)
            }
        }
    }

    fn push_node(&mut self, parent: NodeId, action: Action, outcome: Obs, depth: u32) {
        self.parent.push(parent);
        self.action.push(action);
        self.outcome.push(outcome);
        self.depth.push(depth);
        self.arrivals.extend(std::iter::repeat_n(0, self.cells as usize));
        let a = self.actions as usize;
        self.edge_n.extend(std::iter::repeat_n(0, a));
        self.edge_q.extend(std::iter::repeat_n(0.0, a));
        self.edge_total.extend(std::iter::repeat_n(0, a * self.cells as usize));
        self.children.extend(std::iter::repeat_with(Vec::new).take(a));
    }

    /// The greedy action argmin_u Q(node, u) over tried actions, lowest index on ties; `None`
    /// if no action was tried.
    pub fn greedy(&self, node: NodeId) -> Option<Action> {
        let e = self.edge(node, Action(0));
        self.all_actions().filter(|u| self.edge_n[e + u.0 as usize] > 0).fold(None, |best: Option<Action>, u| match best {
            Some(b) if self.edge_q[e + b.0 as usize] <= self.edge_q[e + u.0 as usize] => Some(b),
            _ => Some(u),
        })
    }

    /// The path from the root to `node` as (action, outcome) pairs.
    pub fn path(&self, node: NodeId) -> Vec<(Action, Obs)> {
        let mut steps = Vec::new();
        let mut n = node;
        while n != ROOT {
            steps.push((self.action[n.index()], self.outcome[n.index()]));
            n = self.parent[n.index()];
        }
        steps.reverse();
        steps
    }

    /// Σ over θ cells of the simulations that arrived at `node`.
    pub fn arrivals_total(&self, node: NodeId) -> u32 {
        let c = self.cells as usize;
        self.arrivals[node.index() * c..(node.index() + 1) * c].iter().sum()
    }
}

/// One node's final statistics as logged: enough, with the other nodes, to rebuild the tree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct NodeRecord {
    /// Creation order; the root is 0.
    pub id: u32,
    pub parent: u32,
    /// The action from the parent (`u32::MAX` at the root).
    pub action: u32,
    /// The discrete outcome that led here (the root's discrete state at the root).
    pub outcome: u32,
    pub depth: u32,
    /// Simulations that arrived here, per θ cell.
    pub arrivals: Vec<u32>,
    pub edges: Vec<EdgeRecord>,
}

/// One edge (node, action) of a [`NodeRecord`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EdgeRecord {
    pub action: u32,
    pub n: u32,
    pub q: f64,
    /// Simulations through the edge, per θ cell.
    pub theta_total: Vec<u32>,
}

impl Tree {
    /// The record of `node`.
    pub fn node_record(&self, node: NodeId) -> NodeRecord {
        let (n, cells) = (node.index(), self.cells as usize);
        let edges = self
            .all_actions()
            .map(|u| {
                let e = self.edge(node, u);
                EdgeRecord {
                    action: u.0,
                    n: self.edge_n[e],
                    q: self.edge_q[e],
                    theta_total: self.edge_total[e * cells..(e + 1) * cells].to_vec(),
                }
            })
            .collect();
        NodeRecord {
            id: node.0,
            parent: self.parent[n].0,
            action: self.action[n].0,
            outcome: self.outcome[n].0,
            depth: self.depth[n],
            arrivals: self.arrivals[n * cells..(n + 1) * cells].to_vec(),
            edges,
        }
    }

    /// The tree the records of all its nodes describe, in creation order; an error names the
    /// first record that does not fit (a foreign, reordered or inconsistent log).
    pub fn from_nodes(nodes: &[NodeRecord], cells: u32, states: u32, spec: &TreeSpec) -> Result<Tree, String> {
        let root = nodes.first().ok_or("no node records")?;
        let actions = root.edges.len() as u32;
        if actions == 0 {
            return Err("the root has no edges".into());
        }
        let mut tree = Tree::new(actions, cells, states, spec.depth, spec.dirichlet_e, spec.condition, Obs(root.outcome));
        tree.dirichlet_pooled = spec.dirichlet_pooled;
        let c = cells as usize;
        for (i, node) in nodes.iter().enumerate() {
            let id = i as u32;
            let at = |what: &str| format!("node record {i}: {what}");
            if node.id != id {
                return Err(at(&format!("id {} out of creation order", node.id)));
            }
            if id > 0 {
                if node.parent >= id || node.action >= actions || node.outcome >= states + 2 {
                    return Err(at(&format!("parent {}, action {}, outcome {} do not fit", node.parent, node.action, node.outcome)));
                }
                if tree.is_terminal(NodeId(node.parent)) {
                    return Err(at("its parent is a terminal outcome"));
                }
                let (child, created) = tree.child_or_insert(NodeId(node.parent), Action(node.action), Obs(node.outcome));
                if child != NodeId(id) || !created {
                    return Err(at("a second node for the same (parent, action, outcome)"));
                }
            }
            if node.arrivals.len() != c || node.edges.len() != actions as usize {
                return Err(at(&format!(
                    "{} arrival cells and {} edges, expected {c} and {actions}",
                    node.arrivals.len(),
                    node.edges.len()
                )));
            }
            tree.arrivals[i * c..(i + 1) * c].copy_from_slice(&node.arrivals);
            for (u, edge) in node.edges.iter().enumerate() {
                if edge.theta_total.len() != c {
                    return Err(at(&format!("edge {u} has {} cells, expected {c}", edge.theta_total.len())));
                }
                let e = tree.edge(NodeId(id), Action(u as u32));
                tree.edge_n[e] = edge.n;
                tree.edge_q[e] = edge.q;
                tree.edge_total[e * c..(e + 1) * c].copy_from_slice(&edge.theta_total);
            }
        }
        if spec.condition == Condition::State {
            tree.pool_arrivals();
        }
        Ok(tree)
    }

    /// Rebuilds the pooled counts of a `state`-conditioned tree from its per-node arrivals.
    fn pool_arrivals(&mut self) {
        let cells = self.cells as usize;
        for id in 1..self.len() as usize {
            let parent = self.parent[id].index();
            let key = (self.outcome[parent], self.action[id]);
            let pooled = self.pooled.entry(key).or_default();
            pooled.total.resize(cells, 0);
            let row = pooled.by_outcome.entry(self.outcome[id]).or_insert_with(|| vec![0; cells]);
            for (i, a) in self.arrivals[id * cells..(id + 1) * cells].iter().enumerate() {
                pooled.total[i] += a;
                row[i] += a;
            }
        }
    }
}

/// Short constructors for the plan tests' hand-built trees.
#[cfg(test)]
pub(crate) mod ids {
    use super::{Action, NodeId, Obs};

    pub const fn n(i: u32) -> NodeId {
        NodeId(i)
    }
    pub const fn u(i: u32) -> Action {
        Action(i)
    }
    pub const fn o(i: u32) -> Obs {
        Obs(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::tree::ids::{n, o, u};

    /// 3 actions, 2 θ cells, 2 running states (outcomes 2 = GOAL, 3 = OUTSIDE), D = 4.
    fn tree() -> Tree {
        Tree::new(3, 2, 2, 4, 1.0, Condition::History, o(1))
    }

    #[test]
    fn a_new_tree_is_its_root() {
        let t = tree();
        assert_eq!((t.len(), t.outcomes), (1, 4));
        assert_eq!((t.parent[0], t.action[0], t.outcome[0], t.depth[0]), (ROOT, NO_ACTION, o(1), 0));
        // Per node: cells arrivals; per edge (node·A + u): A counts, A·cells totals, A child lists.
        assert_eq!((t.arrivals.len(), t.edge_n.len(), t.edge_q.len(), t.edge_total.len(), t.children.len()), (2, 3, 3, 6, 3));
        assert_eq!(t.path(ROOT), vec![]);
        assert_eq!(t.greedy(ROOT), None);
    }

    #[test]
    fn children_are_numbered_in_creation_order_and_kept_sorted_by_outcome() {
        let mut t = tree();
        // Created in the order outcome 3, 0, 2 under (root, u = 1), then (root, u = 0) → 1.
        assert_eq!(t.child_or_insert(ROOT, u(1), o(3)), (n(1), true));
        assert_eq!(t.child_or_insert(ROOT, u(1), o(0)), (n(2), true));
        assert_eq!(t.child_or_insert(ROOT, u(1), o(2)), (n(3), true));
        assert_eq!(t.child_or_insert(ROOT, u(0), o(1)), (n(4), true));
        // Existing children are found, not duplicated.
        assert_eq!(t.child_or_insert(ROOT, u(1), o(0)), (n(2), false));
        assert_eq!(t.child_or_insert(ROOT, u(1), o(3)), (n(1), false));
        assert_eq!(t.len(), 5);
        assert_eq!(t.children[t.edge(ROOT, u(1))], vec![(o(0), n(2)), (o(2), n(3)), (o(3), n(1))]);
        assert_eq!(t.children[t.edge(ROOT, u(0))], vec![(o(1), n(4))]);
        assert_eq!(t.children[t.edge(ROOT, u(2))], vec![]);
        assert_eq!(t.parent, vec![ROOT; 5]);
        assert_eq!(t.action, vec![NO_ACTION, u(1), u(1), u(1), u(0)]);
        assert_eq!(t.outcome, vec![o(1), o(3), o(0), o(2), o(1)]);
        assert_eq!(t.depth, vec![0, 1, 1, 1, 1]);
        assert_eq!((t.child(ROOT, u(1), o(2)), t.child(ROOT, u(1), o(1)), t.child(ROOT, u(2), o(0))), (Some(n(3)), None, None));
        // Outcomes ≥ states (2) are terminal: GOAL (node 3) and OUTSIDE (node 1).
        assert_eq!(t.nodes().map(|x| t.is_terminal(x)).collect::<Vec<_>>(), vec![false, true, false, true, false]);
        // A grandchild: edge (node 2, u = 2) is 2·3 + 2 = 8; its depth is 2.
        assert_eq!(t.edge(n(2), u(2)), 8);
        assert_eq!(t.child_or_insert(n(2), u(2), o(1)), (n(5), true));
        assert_eq!((t.parent[5], t.depth[5]), (n(2), 2));
        // Six nodes: 6·2 arrivals, 6·3 edges, 6·3·2 edge totals.
        assert_eq!((t.arrivals.len(), t.edge_n.len(), t.edge_total.len(), t.children.len()), (12, 18, 36, 18));
    }

    #[test]
    fn path_lists_action_outcome_pairs_from_the_root() {
        let mut t = tree();
        let (a, _) = t.child_or_insert(ROOT, u(2), o(0));
        let (b, _) = t.child_or_insert(a, u(0), o(1));
        let (c, _) = t.child_or_insert(b, u(1), o(3));
        let (side, _) = t.child_or_insert(a, u(1), o(1));
        assert_eq!(t.path(a), vec![(u(2), o(0))]);
        assert_eq!(t.path(c), vec![(u(2), o(0)), (u(0), o(1)), (u(1), o(3))]);
        assert_eq!(t.path(side), vec![(u(2), o(0)), (u(1), o(1))]);
        assert_eq!(t.depth[c.index()], 3);
    }

    #[test]
    fn greedy_is_the_least_q_over_tried_actions_lowest_index_on_ties() {
        let mut t = tree();
        // Untried edges keep q = 0, which would win if they were not skipped.
        t.edge_n[2] = 1;
        t.edge_q[2] = 5.0;
        assert_eq!(t.greedy(ROOT), Some(u(2)));
        t.edge_n[1] = 4;
        t.edge_q[1] = 7.0;
        assert_eq!(t.greedy(ROOT), Some(u(2)));
        // An exact tie between u = 1 and u = 2 goes to u = 1.
        t.edge_q[1] = 5.0;
        assert_eq!(t.greedy(ROOT), Some(u(1)));
        t.edge_n[0] = 1;
        t.edge_q[0] = 5.0;
        assert_eq!(t.greedy(ROOT), Some(u(0)));
        t.edge_q[0] = 5.5;
        assert_eq!(t.greedy(ROOT), Some(u(1)));
        t.edge_q[2] = -1.0;
        assert_eq!(t.greedy(ROOT), Some(u(2)));
        assert_eq!(t.visits(ROOT), 6);
    }

    #[test]
    fn arrivals_total_sums_a_nodes_cells() {
        let mut t = tree();
        let (a, _) = t.child_or_insert(ROOT, u(0), o(0));
        t.arrivals[a.index() * 2] = 3;
        t.arrivals[a.index() * 2 + 1] = 4;
        assert_eq!((t.arrivals_total(ROOT), t.arrivals_total(a)), (0, 7));
    }
}
