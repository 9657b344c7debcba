//! The run directory protocol: one writer at a time, no silent overwrite, and files that always
//! belong to one run.
//!
//! - A run holds an exclusive advisory lock (`flock`) on `<dir>/.tenon.lock` while it writes; a
//!   second `tenon run` on the same directory is refused at once. The kernel drops the lock when
//!   the process ends, however it ends, so a killed run never leaves a stale lock behind.
//! - A directory that holds a finished run (`run.mcap` or `digests.json`) or a killed run's
//!   `run.mcap.part` is refused unless the caller forces it; forced, every file a run writes is
//!   removed first, so what the directory holds afterwards comes from the new run alone (a killed
//!   forced run leaves only its own `.part`).
//! - The log is created exclusively (`create_new`), so even a writer that bypassed the lock could
//!   not interleave with another's file.

use crate::error::{Error, Result};
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

/// Every file a run writes into its directory (each also exists as `<name>.part` while it is
/// being written).
pub const RUN_FILES: [&str; 10] = [
    "run.mcap",
    "digests.json",
    "table1.md",
    "timings.md",
    "handovers.md",
    "figure1.svg",
    "figure1.png",
    "figure2.svg",
    "figure2.png",
    "report.html",
];

/// The lock file's name inside a run directory.
pub const LOCK_FILE: &str = ".tenon.lock";

/// A run directory claimed for writing; the lock is held until this is dropped.
#[derive(Debug)]
pub struct RunDir {
    pub path: PathBuf,
    _lock: File,
}

/// What an existing directory holds that a new run would replace.
/// The folder of a run's work units while it runs (`pipeline::units`); removed once the run
/// directory is complete.
pub const UNITS_DIR: &str = "units";

fn previous_run(dir: &Path) -> Option<String> {
    if dir.join("run.mcap").exists() || dir.join("digests.json").exists() {
        return Some("a finished run".into());
    }
    if dir.join(UNITS_DIR).exists() {
        return Some(format!(
            "the work units of an unfinished run (`tenon run --resume {}` continues it; shards merge with `--merge eval`)",
            dir.display()
        ));
    }
    if let Ok(meta) = std::fs::metadata(dir.join("run.mcap.part")) {
        return Some(format!("a killed run's run.mcap.part ({} bytes; `tenon recover` saves its records)", meta.len()));
    }
    let found: Vec<&str> = RUN_FILES.iter().copied().filter(|name| dir.join(name).exists()).collect();
    (!found.is_empty()).then(|| format!("files a run writes ({})", found.join(", ")))
}

impl RunDir {
    /// Claims `dir` for a new run: creates it, takes its lock, refuses a directory another run
    /// is writing (always) or one that holds a run (unless `force`), and with `force` removes the
    /// earlier run's files.
    pub fn claim(dir: &Path, force: bool) -> Result<RunDir> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let lock = lock(dir)?;
        if let Some(what) = previous_run(dir) {
            if !force {
                return Err(Error::Usage(format!(
                    "--out {}: the directory holds {what}; pass --force to replace it, or choose another --out",
                    dir.display()
                )));
            }
            remove_run_files(dir)?;
            remove_units(dir)?;
        }
        Ok(RunDir { path: dir.to_path_buf(), _lock: lock })
    }

    /// Claims `dir` to finish the run whose work units it holds (`--resume`, `--merge eval`):
    /// refuses a finished run or another writer, removes what a killed writer left of the run
    /// files (its `run.mcap.part` among them: the log is written again from the units), and keeps
    /// the units.
    pub fn claim_to_continue(dir: &Path) -> Result<RunDir> {
        if !dir.join(UNITS_DIR).is_dir() {
            return Err(Error::Usage(format!("{}: no work units to continue from (expected a folder {UNITS_DIR}/ there)", dir.display())));
        }
        let lock = lock(dir)?;
        if dir.join("run.mcap").exists() || dir.join("digests.json").exists() {
            return Err(Error::Usage(format!("{}: the directory already holds a finished run", dir.display())));
        }
        remove_run_files(dir)?;
        Ok(RunDir { path: dir.to_path_buf(), _lock: lock })
    }

    /// Removes the work units once the run directory is complete.
    pub fn finish_units(&self) -> Result<()> {
        remove_units(&self.path)
    }
}

/// `dir`'s lock, taken: refused at once (exit 2, naming the directory) while another run holds it.
fn lock(dir: &Path) -> Result<File> {
    let lock_path = dir.join(LOCK_FILE);
    let lock = OpenOptions::new().create(true).truncate(false).write(true).open(&lock_path).map_err(|e| Error::io(&lock_path, e))?;
    match lock.try_lock() {
        Ok(()) => Ok(lock),
        Err(TryLockError::WouldBlock) => Err(Error::Usage(format!(
            "--out {}: another tenon run is writing this directory (it holds {}); wait for it or choose another --out",
            dir.display(),
            lock_path.display()
        ))),
        Err(TryLockError::Error(e)) => Err(Error::io(&lock_path, e)),
    }
}

fn remove_run_files(dir: &Path) -> Result<()> {
    for file in RUN_FILES.iter().flat_map(|name| [dir.join(name), dir.join(format!("{name}.part"))]) {
        match std::fs::remove_file(&file) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&file, e)),
        }
    }
    Ok(())
}

fn remove_units(dir: &Path) -> Result<()> {
    let units = dir.join(UNITS_DIR);
    match std::fs::remove_dir_all(&units) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(&units, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("tenon-rundir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_second_writer_is_refused_while_the_first_holds_the_directory() {
        let dir = temp("two");
        let first = RunDir::claim(&dir, false).unwrap();
        let second = RunDir::claim(&dir, true).unwrap_err().to_string();
        assert!(second.contains("another tenon run is writing this directory"), "{second}");
        drop(first);
        RunDir::claim(&dir, false).expect("free again once the first is done");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_finished_or_killed_run_is_replaced_only_when_forced_and_then_entirely() {
        let dir = temp("force");
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["run.mcap", "digests.json", "figure1.svg"] {
            std::fs::write(dir.join(name), "old").unwrap();
        }
        std::fs::write(dir.join("notes.txt"), "mine").unwrap();
        let refused = RunDir::claim(&dir, false).unwrap_err();
        assert_eq!(refused.exit_code(), 2);
        assert!(refused.to_string().contains("holds a finished run; pass --force"), "{refused}");
        assert!(dir.join("run.mcap").exists(), "a refused claim touches nothing");
        drop(RunDir::claim(&dir, true).unwrap());
        for name in ["run.mcap", "digests.json", "figure1.svg"] {
            assert!(!dir.join(name).exists(), "{name} of the old run is gone");
        }
        assert!(dir.join("notes.txt").exists(), "files that are not a run's stay");
        std::fs::write(dir.join("run.mcap.part"), "cut").unwrap();
        let refused = RunDir::claim(&dir, false).unwrap_err().to_string();
        assert!(refused.contains("a killed run's run.mcap.part (3 bytes"), "{refused}");
        std::fs::remove_file(dir.join("run.mcap.part")).unwrap();
        std::fs::write(dir.join("table1.md"), "someone's table").unwrap();
        let refused = RunDir::claim(&dir, false).unwrap_err().to_string();
        assert!(refused.contains("files a run writes (table1.md)"), "{refused}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
