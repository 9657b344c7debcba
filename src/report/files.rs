//! The run directory's small files, each written to a temporary name and renamed, so a file
//! that exists is complete.

use super::table1::{table1, timings_md};
use crate::error::{Error, Result};
use crate::pipeline::RunOutput;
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

/// `digests.json`, `table1.md` and `timings.md` for a finished run.
pub fn write_run_dir(dir: &Path, out: &RunOutput, step_cap: u32, threads: usize) -> Result<()> {
    let digests = serde_json::to_string_pretty(&out.digests).expect("digests serialise") + "\n";
    write_atomic(&dir.join("digests.json"), &digests)?;
    let rows: Vec<_> = out.evals.iter().map(|e| (e.row.clone(), e.tally.clone())).collect();
    write_atomic(&dir.join("table1.md"), &table1(&rows, step_cap))?;
    write_atomic(&dir.join("timings.md"), &timings_md(&out.timings, threads))
}
