//! `tenon tree RUN.mcap`: a logged search tree, offline. Select a tree and a node by its path
//! (`--path listen,heard-left,…`: action names and discrete-state labels in turn) and see N, Q
//! per action, the posterior over θ cells and which π ∈ M the leaf rule picks there. The view
//! is `report::LoggedTree`'s; this file parses arguments and prints.

use crate::error::Result;
use crate::log::read_run_partial;
use crate::report::{LoggedTree, NodeView, Selection};
use clap::{Args, ValueEnum};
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
    /// Instead of a path: the node with this id (handovers.md names nodes by id); its path is
    /// printed with it.
    #[arg(long, conflicts_with_all = ["path", "leaf_picks"])]
    node: Option<u32>,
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
    if let Some(why) = log.incomplete() {
        eprintln!("note: {} is partial ({why}); showing what it holds", file.display());
    }
    let scenario = log.scenario()?;
    let model = crate::model::describe(&scenario);
    let logged = LoggedTree::read(&*model, &log, &scenario, args.tree.as_deref())?;
    let selection = match (&args.leaf_picks, args.node) {
        (Some(policy), _) => Selection::LeafPicks { policy, top: args.top.unwrap_or(5) },
        (None, Some(id)) => Selection::Node { id, depth: args.depth, top: args.top },
        (None, None) => Selection::Subtree { path: args.path.as_deref(), depth: args.depth, top: args.top },
    };
    let nodes = logged.select(&*model, &selection)?;
    let output = match args.format {
        Format::Json => serde_json::to_string_pretty(&serde_json::json!({ "tree": logged.name(), "nodes": nodes })).expect("json") + "\n",
        Format::Text => text(logged.name(), &nodes),
        Format::Dot => dot(logged.name(), &nodes),
    };
    print!("{output}");
    Ok(())
}

fn text(name: &str, nodes: &[NodeView]) -> String {
    let mut s = format!("tree {name}\n");
    for n in nodes {
        let indent = "  ".repeat(n.depth as usize);
        let path = if n.path.is_empty() { "(root)" } else { &n.path };
        let greedy = n.greedy.as_ref().map_or("null".to_string(), |g| format!("\"{g}\""));
        let _ = writeln!(s, "{indent}node {} [{path}] state {} N={} arrivals={} greedy={greedy}", n.id, n.state, n.n, n.arrivals);
        for a in n.actions.iter().filter(|a| a.n > 0) {
            let _ = writeln!(s, "{indent}    {:<12} n={:<8} Q={:.4}", a.action, a.n, a.q);
        }
        let post: Vec<String> = n.posterior.iter().map(|c| format!("[{}, {}): {:.4}", c.low, c.high, c.p)).collect();
        let _ = writeln!(s, "{indent}    posterior {}", post.join("  "));
        if let Some(leaf) = &n.leaf {
            let _ = writeln!(
                s,
                "{indent}    leaf picks {} (expected J {:.4}, behind {:.1} posterior-weighted J visits)",
                leaf.policy, leaf.value, leaf.visits
            );
            let members: Vec<String> =
                leaf.members.iter().map(|m| format!("{} {:.4} ({:.1} visits)", m.policy, m.value, m.visits)).collect();
            let _ = writeln!(s, "{indent}    J by member: {}", members.join(", "));
        }
    }
    s
}

fn dot(name: &str, nodes: &[NodeView]) -> String {
    let mut s = format!("digraph \"{name}\" {{\n  node [shape=box, fontname=\"monospace\"];\n");
    let ids: Vec<u32> = nodes.iter().map(|n| n.id).collect();
    for n in nodes {
        let q: Vec<String> = n.actions.iter().filter(|a| a.n > 0).map(|a| format!("{} n={} Q={:.3}", a.action, a.n, a.q)).collect();
        let leaf = n.leaf.as_ref().map(|l| format!("\\nleaf: {}", l.policy)).unwrap_or_default();
        let count = if n.n > 0 { format!("N={}", n.n) } else { format!("arrivals={}", n.arrivals) };
        let _ = writeln!(s, "  n{} [label=\"{} {count}\\n{}{}\"];", n.id, n.state, q.join("\\n"), leaf);
        if let Some(parent) = n.parent.filter(|p| ids.contains(p)) {
            let _ = writeln!(s, "  n{parent} -> n{} [label=\"{}\"];", n.id, n.via.as_deref().unwrap_or(""));
        }
    }
    s + "}\n"
}
