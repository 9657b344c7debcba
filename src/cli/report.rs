//! `tenon report RUN`: Table 1, Figure 2 and `report.html` (Table 1, figures, timings and a tree
//! explorer in one self-contained page) from a run file, without recomputing anything.

use crate::error::{Error, Result};
use crate::log::{RunLog, read_run};
use crate::record::{EpisodeRecord, Stage, Topic};
use crate::report::{
    ExplorerTree, LoggedTree, Page, Selection, TableRow, figure2_series, figure2_svg, handed_of_records, handovers_md, learner_of,
    report_html, table1, write_atomic, write_figure,
};
use crate::scenario::{Names, Scenario};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ReportArgs {
    /// A run.mcap, or the run directory holding it.
    run: PathBuf,
    /// At most this many nodes of each tree go into report.html's explorer (the most visited,
    /// grown from the root); the page says how many were left out.
    #[arg(long, default_value_t = 1000)]
    tree_nodes: usize,
}

pub fn report(args: ReportArgs) -> Result<()> {
    let file = super::run_mcap(&args.run);
    let log = read_run(&file)?;
    let scenario = log.scenario()?;
    let names = Names::of(&scenario);
    let policies: Vec<_> = scenario.policy_names().into_iter().filter_map(|name| log.policy(name).ok()).collect();
    let sources = policies.iter().map(|p| (p.name.as_str(), &p.source)).collect();
    let mut rows = Vec::new();
    for row in &scenario.evaluation.policies {
        rows.push(TableRow { name: row.clone(), learner: learner_of(&names, &sources, row), tally: log.tally(row)? });
    }
    let md = table1(&scenario, &rows);
    let dir = file.parent().unwrap_or(Path::new("."));
    write_atomic(&dir.join("table1.md"), &md)?;
    if let Some(handovers) = logged_handovers(&log, &scenario)? {
        write_atomic(&dir.join("handovers.md"), &handovers)?;
    }
    let mut figures = Vec::new();
    if let Some(svg) = read_beside(dir, "figure1.svg")? {
        figures.push(("Figure 1 (written by tenon run or tenon render)".to_string(), svg));
    }
    if rows.iter().any(|r| r.tally.bins.len() > 1) {
        let series = figure2_series(&scenario, rows.iter().map(|r| (r.name.as_str(), &r.tally)));
        let svg = figure2_svg(&series, scenario.evaluation.step_cap);
        write_figure(dir, "figure2", &svg)?;
        figures.push(("Figure 2".to_string(), svg));
    }
    let (trees, missing_trees) = explorer_trees(&log, &scenario, args.tree_nodes)?;
    let digests = log.digests();
    let page = Page {
        title: format!("tenon report: {}", scenario.name),
        subtitle: format!(
            "{} · seed {} · run digest {}",
            file.display(),
            scenario.seed,
            digests.get("run").map_or("(none: the run did not finish)", String::as_str)
        ),
        table1_md: md.clone(),
        timings_md: read_beside(dir, "timings.md")?,
        figures,
        trees,
        missing_trees,
    };
    write_atomic(&dir.join("report.html"), &report_html(&page))?;
    print!("{md}");
    eprintln!("wrote {}", dir.join("report.html").display());
    Ok(())
}

/// handovers.md from the log's evaluation episodes (`None` when the log holds none, below
/// `--log episodes`, or no row handed over with a prediction).
fn logged_handovers(log: &RunLog, scenario: &Scenario) -> Result<Option<String>> {
    let mut rows = Vec::new();
    for row in &scenario.evaluation.policies {
        let records: Vec<EpisodeRecord> = log.records(&Topic::episode(Stage::Eval, row))?;
        rows.push((row.clone(), records.len() as u32, handed_of_records(&records)));
    }
    Ok(handovers_md(&rows, scenario.costs.outside))
}

/// A file `tenon run` may have left beside the log; `None` if it is not there.
fn read_beside(dir: &Path, name: &str) -> Result<Option<String>> {
    let path = dir.join(name);
    match std::fs::read_to_string(&path) {
        Ok(text) => Ok(Some(text)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// Every tree the log holds, at most `limit` nodes each; the names of those it does not hold
/// (a run cut before its tree stage), with the reason, for the page to say.
fn explorer_trees(log: &RunLog, scenario: &Scenario, limit: usize) -> Result<(Vec<ExplorerTree>, Vec<String>)> {
    let model = crate::model::describe(scenario);
    let (mut trees, mut missing) = (Vec::new(), Vec::new());
    for name in scenario.trees.keys() {
        match LoggedTree::read(&*model, log, scenario, Some(name)) {
            Ok(logged) => {
                let views = logged.select(&*model, &Selection::MostVisited { limit })?;
                trees.push(ExplorerTree::new(name, logged.node_count(), limit, logged.policies(), model.actions(), views));
            }
            Err(Error::Usage(why)) => missing.push(format!("tree {name}: not shown ({why})")),
            Err(e) => return Err(e),
        }
    }
    Ok((trees, missing))
}
