//! `report.html`: one self-contained page that opens from disk with no network — Table 1 with
//! the paper's rows and the shape verdicts, the figures (inline SVG), the timings, and an
//! explorer for every logged tree (`explorer.js`, data embedded as JSON). Nothing is recomputed:
//! the page shows what the run directory and the log hold.

use super::markdown::to_html;
use super::svg::escape;
use super::tree_view::NodeView;
use serde::Serialize;

/// What the page shows.
pub struct Page {
    /// Scenario name, profile-resolved digest and the like: one line under the title.
    pub title: String,
    pub subtitle: String,
    /// Table 1 and its verdicts, as `table1.md` holds them.
    pub table1_md: String,
    /// `timings.md`, when `tenon run` wrote one.
    pub timings_md: Option<String>,
    /// (caption, SVG) in order.
    pub figures: Vec<(String, String)>,
    pub trees: Vec<ExplorerTree>,
    /// Trees the log does not hold (and why), said on the page.
    pub missing_trees: Vec<String>,
}

/// One tree as the explorer embeds it: its most visited nodes, parents first.
#[derive(Serialize)]
pub struct ExplorerTree {
    pub name: String,
    /// Nodes in the logged tree, and the bound that chose how many are embedded.
    pub total: u32,
    pub limit: usize,
    pub policies: Vec<String>,
    pub actions: Vec<String>,
    /// θ cells [low, high) in millimetres.
    pub cells: Vec<[f64; 2]>,
    pub nodes: Vec<ExplorerNode>,
}

/// A node, compact: `q` holds (visits, Q, children) per action; `p` the posterior per θ cell.
#[derive(Serialize)]
pub struct ExplorerNode {
    pub id: u32,
    pub parent: Option<u32>,
    pub via: Option<String>,
    pub state: String,
    pub depth: u32,
    pub n: u32,
    pub arrivals: u32,
    pub greedy: Option<String>,
    pub q: Vec<(u32, f64, usize)>,
    pub p: Vec<f64>,
    pub leaf: Option<(String, f64)>,
}

impl ExplorerTree {
    pub fn new(name: &str, total: u32, limit: usize, policies: &[String], actions: &[&str], views: Vec<NodeView>) -> ExplorerTree {
        let cells = views.first().map(|v| v.posterior.iter().map(|c| [c.low * 1e3, c.high * 1e3]).collect()).unwrap_or_default();
        let nodes = views
            .into_iter()
            .map(|v| ExplorerNode {
                id: v.id,
                parent: v.parent,
                via: v.via,
                state: v.state,
                depth: v.depth,
                n: v.n,
                arrivals: v.arrivals,
                greedy: v.greedy,
                q: v.actions.iter().map(|a| (a.n, round(a.q, 1e3), a.children)).collect(),
                p: v.posterior.iter().map(|c| round(c.p, 1e6)).collect(),
                leaf: v.leaf.map(|l| (l.policy, round(l.value, 1e3))),
            })
            .collect();
        ExplorerTree {
            name: name.to_string(),
            total,
            limit,
            policies: policies.to_vec(),
            actions: actions.iter().map(|a| a.to_string()).collect(),
            cells,
            nodes,
        }
    }
}

/// For display only: `x` to 1/`scale` (the log keeps the exact values).
fn round(x: f64, scale: f64) -> f64 {
    if x.is_finite() { (x * scale).round() / scale } else { x }
}

const STYLE: &str = include_str!("explorer.css");
const SCRIPT: &str = include_str!("explorer.js");

/// The whole page.
pub fn report_html(page: &Page) -> String {
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n<p class=\"sub\">{}</p>\n",
        escape(&page.title),
        escape(&page.title),
        escape(&page.subtitle)
    );
    s.push_str("<nav><a href=\"#table1\">Table 1</a> · <a href=\"#figures\">Figures</a> · <a href=\"#timings\">Timings</a> · <a href=\"#trees\">Trees</a></nav>\n");
    s.push_str("<h2 id=\"table1\">Table 1</h2>\n");
    s.push_str(&to_html(&page.table1_md));
    s.push_str("<h2 id=\"figures\">Figures</h2>\n");
    if page.figures.is_empty() {
        s.push_str("<p>No figures: this run has no per-θ bins and no Figure 1 section.</p>\n");
    }
    for (caption, svg) in &page.figures {
        s.push_str(&format!("<figure>\n{svg}<figcaption>{}</figcaption>\n</figure>\n", escape(caption)));
    }
    s.push_str("<h2 id=\"timings\">Timings</h2>\n");
    match &page.timings_md {
        Some(md) => s.push_str(&to_html(md)),
        None => s.push_str("<p>No timings.md beside the log (<code>tenon run</code> writes it).</p>\n"),
    }
    s.push_str("<h2 id=\"trees\">Trees</h2>\n<p>Click ▸ to expand a node: its children by the action taken and the state observed, N and Q per action, the posterior over θ cells and the policy the leaf rule picks there.</p>\n");
    for why in &page.missing_trees {
        s.push_str(&format!("<p class=\"note\">{}</p>\n", escape(why)));
    }
    for (i, tree) in page.trees.iter().enumerate() {
        let left_out = tree.total as usize - tree.nodes.len();
        let note = if left_out == 0 {
            format!("all {} nodes", tree.total)
        } else {
            format!(
                "the {} most visited of {} nodes, grown from the root; {left_out} less visited nodes are left out (<code>tenon report RUN --tree-nodes N</code> embeds up to N per tree)",
                tree.nodes.len(),
                tree.total
            )
        };
        s.push_str(&format!(
            "<section class=\"tree\" id=\"tree-{i}\">\n<h3>{}</h3>\n<p class=\"sub\">{note}; policy set: {}</p>\n<div class=\"explorer\" data-tree=\"{i}\"></div>\n</section>\n",
            escape(&tree.name),
            escape(&tree.policies.join(", "))
        ));
    }
    // JSON in a script element: `<` is escaped so no string can close the element.
    let data = serde_json::to_string(&page.trees).expect("explorer data serialises").replace('<', "\\u003c");
    s.push_str(&format!(
        "<script type=\"application/json\" id=\"tree-data\">{data}</script>\n<script>\n{SCRIPT}</script>\n</body>\n</html>\n"
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tree_view::{ActionView, CellView};

    /// Names and labels with markup stay text: the tree heading is escaped, and a state label
    /// holding `</script>` cannot end the data element early.
    #[test]
    fn markup_in_names_and_labels_stays_text() {
        let view = NodeView {
            id: 0,
            parent: None,
            via: None,
            path: String::new(),
            depth: 0,
            state: "</script><b>".into(),
            n: 2,
            arrivals: 0,
            greedy: Some("go".into()),
            actions: vec![ActionView { action: "go".into(), n: 2, q: 1.5, children: 0 }],
            posterior: vec![CellView { low: 0.0, high: 1.0, p: 1.0 }],
            leaf: None,
        };
        let tree = ExplorerTree::new("a<b>&c", 1, 10, &["p".into()], &["go"], vec![view]);
        let page = Page {
            title: "t".into(),
            subtitle: "s".into(),
            table1_md: String::new(),
            timings_md: None,
            figures: vec![],
            trees: vec![tree],
            missing_trees: vec![],
        };
        let html = report_html(&page);
        assert!(html.contains("<h3>a&lt;b&gt;&amp;c</h3>"), "{html}");
        assert_eq!(html.matches("</script>").count(), 2, "only the two real closing tags");
        assert!(html.contains("\\u003c/script>\\u003cb>"), "the label is in the data, escaped");
        assert!(html.contains("all 1 nodes"));
    }
}
