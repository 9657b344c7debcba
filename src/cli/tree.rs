//! `tenon tree RUN.mcap`: a logged search tree, offline. Select a tree and a node by its path
//! (`--path listen,heard-left,…`: action names and discrete-state labels in turn) and see N, Q
//! per action, the posterior over θ cells and which π ∈ M the leaf rule picks there.

use crate::error::{Error, Result};
use crate::grid::ThetaGrid;
use crate::log::{RunLog, read_run_partial};
use crate::model::{Model, WithModel, outcome_label};
use crate::plan::{ROOT, Tree, best_policy, posterior};
use crate::scenario::Scenario;
use clap::{Args, ValueEnum};
use serde_json::{Value, json};
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    Text,
    Json,
    Dot,
}

#[derive(Args)]
pub struct TreeArgs {
    /// A run.mcap (or a killed run's run.mcap.part), or the run directory holding it.
    run: PathBuf,
    /// Which tree; default: the first tree in the evaluation's rows.
    #[arg(long)]
    tree: Option<String>,
    /// Node path from the root: action,outcome,action,outcome,… (outcomes as printed: a state
    /// tuple such as (5,4,5,1,2,2), GOAL or OUTSIDE; quote the argument for the shell).
    #[arg(long)]
    path: Option<String>,
    /// Instead of a subtree: the K (`--top`, default 5) most visited nodes where the leaf rule
    /// picks this policy.
    #[arg(long)]
    leaf_picks: Option<String>,
    /// Levels below the selected node to show.
    #[arg(long, default_value_t = 1)]
    depth: u32,
    /// Show only the K most visited children of each node.
    #[arg(long)]
    top: Option<usize>,
    #[arg(long, value_enum, default_value = "text")]
    format: Format,
}

pub fn tree(args: TreeArgs) -> Result<()> {
    let file = super::run_mcap(&args.run);
    // A killed run's trees are usable as soon as their stage finished.
    let log = read_run_partial(&file)?;
    if let Some((offset, reason)) = &log.truncated {
        eprintln!("note: {} is partial (it stops at byte {offset}: {reason}); showing what it holds", file.display());
    }
    let scenario = log.scenario()?;
    let output = crate::model::with_model(&scenario, View { args: &args, log: &log, scenario: &scenario })?;
    print!("{output}");
    Ok(())
}

struct View<'a> {
    args: &'a TreeArgs,
    log: &'a RunLog,
    scenario: &'a Scenario,
}

impl WithModel for View<'_> {
    type Output = Result<String>;
    fn call<M: Model>(self, model: &M) -> Result<String> {
        let name = match &self.args.tree {
            Some(n) => n.clone(),
            // The first tree Table 1 evaluates, else the first by name.
            None => self
                .scenario
                .evaluation
                .policies
                .iter()
                .find(|p| self.scenario.trees.contains_key(*p))
                .or_else(|| self.scenario.trees.keys().next())
                .cloned()
                .ok_or_else(|| Error::Usage("the run has no trees".into()))?,
        };
        let tree = self.log.tree(self.scenario, model.num_states(), &name)?;
        let spec = &self.scenario.trees[&name];
        let set = &self.scenario.policy_sets[&spec.policy_set];
        let jtables = match spec.rollout() {
            None => set.iter().map(|p| self.log.jtable(p)).collect::<Result<Vec<_>>>()?,
            Some(_) => Vec::new(),
        };
        let grid = ThetaGrid::of(&self.scenario.theta);
        let start = resolve(model, &tree, self.args.path.as_deref())?;
        let mut nodes = Vec::new();
        match &self.args.leaf_picks {
            None => collect(&tree, start, self.args.depth, self.args.top, &mut nodes),
            Some(wanted) => {
                let k = set.iter().position(|p| p == wanted).ok_or_else(|| {
                    Error::Usage(format!("--leaf-picks: expected a policy of {} ({}), found `{wanted}`", spec.policy_set, set.join(", ")))
                })?;
                if jtables.is_empty() {
                    return Err(Error::Usage(format!("--leaf-picks: tree `{name}` has a rollout leaf, not the Bayesian leaf rule")));
                }
                let refs: Vec<_> = jtables.iter().collect();
                let mut found: Vec<(u32, u32)> = (0..tree.len())
                    .filter(|n| !tree.is_terminal(*n))
                    .filter(|n| best_policy(&posterior(&tree, &grid.mass, *n), &refs, tree.outcome[*n as usize]).policy == k)
                    .map(|n| (tree.visits(n) + tree.arrivals_total(n), n))
                    .collect();
                found.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
                nodes.extend(found.into_iter().take(self.args.top.unwrap_or(5)).map(|(_, n)| n));
            }
        }
        let described: Vec<Value> = nodes
            .iter()
            .map(|n| {
                let belief = posterior(&tree, &grid.mass, *n);
                let leaf = (!jtables.is_empty() && !tree.is_terminal(*n)).then(|| {
                    let refs: Vec<_> = jtables.iter().collect();
                    let choice = best_policy(&belief, &refs, tree.outcome[*n as usize]);
                    json!({ "policy": set[choice.policy], "value": choice.value })
                });
                describe(model, &tree, *n, &belief, &grid, leaf)
            })
            .collect();
        Ok(match self.args.format {
            Format::Json => serde_json::to_string_pretty(&json!({ "tree": name, "nodes": described })).expect("json") + "\n",
            Format::Text => text(&name, &described),
            Format::Dot => dot(&name, &described),
        })
    }
}

fn resolve<M: Model>(model: &M, tree: &Tree, path: Option<&str>) -> Result<u32> {
    let Some(path) = path.filter(|p| !p.is_empty()) else { return Ok(ROOT) };
    let parts = split_path(path);
    let mut node = ROOT;
    for pair in parts.chunks(2) {
        let action = model
            .actions()
            .iter()
            .position(|a| *a == pair[0])
            .ok_or_else(|| Error::Usage(format!("--path: expected an action ({}), found `{}`", model.actions().join(", "), pair[0])))?
            as u32;
        let Some(label) = pair.get(1) else {
            return Err(Error::Usage(format!("--path: `{}` needs the outcome that followed it", pair[0])));
        };
        let kids = &tree.children[tree.edge(node, action)];
        let found = kids.iter().find(|(o, _)| outcome_label(model, *o) == *label);
        node = match found {
            Some((_, child)) => *child,
            None => {
                let known: Vec<String> = kids.iter().map(|(o, _)| outcome_label(model, *o)).collect();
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

fn collect(tree: &Tree, node: u32, depth: u32, top: Option<usize>, out: &mut Vec<u32>) {
    out.push(node);
    if depth == 0 {
        return;
    }
    let mut kids: Vec<(u32, u32)> = (0..tree.actions)
        .flat_map(|u| tree.children[tree.edge(node, u)].iter().map(|(_, c)| (tree.visits(*c) + tree.arrivals_total(*c), *c)))
        .collect();
    kids.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for (_, child) in kids.into_iter().take(top.unwrap_or(usize::MAX)) {
        collect(tree, child, depth - 1, top, out);
    }
}

fn describe<M: Model>(model: &M, tree: &Tree, node: u32, belief: &[f64], grid: &ThetaGrid, leaf: Option<Value>) -> Value {
    let path: Vec<String> =
        tree.path(node).iter().map(|(u, o)| format!("{},{}", model.actions()[*u as usize], outcome_label(model, *o))).collect();
    let actions: Vec<Value> = (0..tree.actions)
        .map(|u| {
            let e = tree.edge(node, u);
            json!({ "action": model.actions()[u as usize], "n": tree.edge_n[e], "q": tree.edge_q[e], "children": tree.children[e].len() })
        })
        .collect();
    let posterior: Vec<Value> =
        belief.iter().enumerate().map(|(i, p)| json!({ "low": grid.edges[i], "high": grid.edges[i + 1], "p": p })).collect();
    json!({
        "id": node,
        "parent": (node != ROOT).then(|| tree.parent[node as usize]),
        "via": (node != ROOT).then(|| model.actions()[tree.action[node as usize] as usize]),
        "path": path.join(","),
        "depth": tree.depth[node as usize],
        "state": outcome_label(model, tree.outcome[node as usize]),
        "n": tree.visits(node),
        "arrivals": tree.arrivals_total(node),
        "greedy": tree.greedy(node).map(|u| model.actions()[u as usize]),
        "actions": actions,
        "posterior": posterior,
        "leaf": leaf,
    })
}

fn text(name: &str, nodes: &[Value]) -> String {
    let mut s = format!("tree {name}\n");
    for n in nodes {
        let indent = "  ".repeat(n["depth"].as_u64().unwrap_or(0) as usize);
        let path = n["path"].as_str().filter(|p| !p.is_empty()).unwrap_or("(root)");
        let _ = writeln!(
            s,
            "{indent}node {} [{}] state {} N={} arrivals={} greedy={}",
            n["id"],
            path,
            n["state"].as_str().unwrap_or(""),
            n["n"],
            n["arrivals"],
            n["greedy"]
        );
        for a in n["actions"].as_array().into_iter().flatten() {
            if a["n"].as_u64() > Some(0) {
                let _ = writeln!(
                    s,
                    "{indent}    {:<12} n={:<8} Q={:.4}",
                    a["action"].as_str().unwrap_or(""),
                    a["n"],
                    a["q"].as_f64().unwrap_or(0.0)
                );
            }
        }
        let post: Vec<String> = n["posterior"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|c| format!("[{}, {}): {:.4}", c["low"], c["high"], c["p"].as_f64().unwrap_or(0.0)))
            .collect();
        let _ = writeln!(s, "{indent}    posterior {}", post.join("  "));
        if let Some(leaf) = n["leaf"].as_object() {
            let _ = writeln!(
                s,
                "{indent}    leaf picks {} (expected J {:.4})",
                leaf["policy"].as_str().unwrap_or(""),
                leaf["value"].as_f64().unwrap_or(0.0)
            );
        }
    }
    s
}

fn dot(name: &str, nodes: &[Value]) -> String {
    let mut s = format!("digraph \"{name}\" {{\n  node [shape=box, fontname=\"monospace\"];\n");
    let ids: Vec<u64> = nodes.iter().filter_map(|n| n["id"].as_u64()).collect();
    for n in nodes {
        let q: Vec<String> = n["actions"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|a| a["n"].as_u64() > Some(0))
            .map(|a| format!("{} n={} Q={:.3}", a["action"].as_str().unwrap_or(""), a["n"], a["q"].as_f64().unwrap_or(0.0)))
            .collect();
        let leaf = n["leaf"].as_object().map(|l| format!("\\nleaf: {}", l["policy"].as_str().unwrap_or(""))).unwrap_or_default();
        let count = if n["n"].as_u64() > Some(0) { format!("N={}", n["n"]) } else { format!("arrivals={}", n["arrivals"]) };
        let _ = writeln!(s, "  n{} [label=\"{} {count}\\n{}{}\"];", n["id"], n["state"].as_str().unwrap_or(""), q.join("\\n"), leaf);
        if let Some(parent) = n["parent"].as_u64().filter(|p| ids.contains(p)) {
            let _ = writeln!(s, "  n{parent} -> n{} [label=\"{}\"];", n["id"], n["via"].as_str().unwrap_or(""));
        }
    }
    s + "}\n"
}

#[cfg(test)]
mod tests {
    #[test]
    fn paths_split_at_commas_outside_state_tuples() {
        assert_eq!(super::split_path("left, (4,5,5,1,0,2),cw,GOAL"), ["left", "(4,5,5,1,0,2)", "cw", "GOAL"]);
        assert_eq!(super::split_path("listen,heard-left"), ["listen", "heard-left"]);
    }
}
