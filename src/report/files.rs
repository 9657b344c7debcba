//! The run directory's small files, each written to a temporary name and renamed, so a file
//! that exists is complete.

use super::figure2::{PALETTE, Series, figure2_svg, parse_colour};
use super::handovers::{handed_of_eval, handovers_md};
use super::png::png_of;
use super::table1::{TableRow, learner_of, table1, timings_md};
use crate::error::{Error, Result};
use crate::eval::Tally;
use crate::pipeline::RunOutput;
use crate::scenario::Scenario;
use std::path::Path;

/// Writes `contents` to `path` via `path.part` + rename.
pub fn write_atomic(path: &Path, contents: &str) -> Result<()> {
    write_atomic_bytes(path, contents.as_bytes())
}

/// Like [`write_atomic`] for bytes.
pub fn write_atomic_bytes(path: &Path, contents: &[u8]) -> Result<()> {
    let part = path.with_extension(format!("{}.part", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&part, contents).map_err(|e| Error::io(&part, e))?;
    std::fs::rename(&part, path).map_err(|e| Error::io(path, e))
}

/// `<stem>.svg` and `<stem>.png` rendered from it: a figure is drawn once.
pub fn write_figure(dir: &Path, stem: &str, svg: &str) -> Result<()> {
    let png = png_of(svg)?;
    write_atomic(&dir.join(format!("{stem}.svg")), svg)?;
    write_atomic_bytes(&dir.join(format!("{stem}.png")), &png)
}

/// The Table 1 rows of a finished run, in evaluation order.
pub fn table_rows(out: &RunOutput) -> Vec<TableRow> {
    let sources = out.policies.iter().map(|(id, p)| (out.names.policy_name(*id), &p.source)).collect();
    out.evals
        .iter()
        .map(|e| TableRow { name: e.row.clone(), learner: learner_of(&out.names, &sources, &e.row), tally: e.tally.clone() })
        .collect()
}

/// `digests.json`, `table1.md` and `timings.md` for a finished run.
pub fn write_run_dir(dir: &Path, scenario: &Scenario, out: &RunOutput, threads: usize, peak_memory_bytes: u64) -> Result<()> {
    let digests = serde_json::to_string_pretty(&out.digests).expect("digests serialise") + "\n";
    write_atomic(&dir.join("digests.json"), &digests)?;
    write_atomic(&dir.join("table1.md"), &table1(scenario, &table_rows(out)))?;
    let timings = timings_md(&out.timings, threads, peak_memory_bytes) + &super::critical_path_md(&out.unit_times);
    write_atomic(&dir.join("timings.md"), &timings)?;
    let handed: Vec<_> = out.evals.iter().map(|e| (e.row.clone(), e.tally.episodes, handed_of_eval(e))).collect();
    if let Some(md) = handovers_md(&handed, scenario.costs.outside) {
        write_atomic(&dir.join("handovers.md"), &md)?;
    }
    if out.evals.iter().any(|e| e.tally.bins.len() > 1) {
        let series = figure2_series(scenario, out.evals.iter().map(|e| (e.row.as_str(), &e.tally)));
        write_figure(dir, "figure2", &figure2_svg(&series, scenario.evaluation.step_cap))?;
    }
    Ok(())
}

/// Figure 2's lines: the paper's label and colour where the scenario gives them, else the
/// row name and the next palette colour.
pub fn figure2_series<'a>(scenario: &Scenario, rows: impl Iterator<Item = (&'a str, &'a Tally)>) -> Vec<Series<'a>> {
    let mut next = 0;
    rows.map(|(name, tally)| {
        let reference = scenario.evaluation.reference.get(name);
        let (colour, dashed) = match reference.and_then(|r| r.colour.as_deref()) {
            Some(c) => (parse_colour(c), false),
            None => {
                next += 1;
                (PALETTE[(next - 1) % PALETTE.len()], next > PALETTE.len())
            }
        };
        let label = reference.map_or(name.to_string(), |r| format!("{name} ({})", r.label));
        Series { label, colour, dashed, tally }
    })
    .collect()
}
