//! The library's one error type. Variants carry *where* (file, line, field, byte offset) and
//! *what* (expected / found), because a research tool's users fix inputs from the message alone.

use std::path::PathBuf;

/// Every fallible library call returns this.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What went wrong, and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario file that does not parse or does not validate.
    #[error("{file}:{line}:{column}: field `{field}`: expected {expected}, found {found}")]
    Scenario { file: String, line: u32, column: u32, field: String, expected: String, found: String },
    /// A run file (MCAP) that tenon cannot read.
    #[error("{file}: at byte {offset}: expected {expected}, found {found}")]
    RunFile { file: String, offset: u64, expected: String, found: String },
    /// A command-line request that names something the run does not have.
    #[error("{0}")]
    Usage(String),
    /// Results differ from a golden file or a replay.
    #[error("{0}")]
    Divergence(String),
    /// A replay matched every record the file holds, but the file holds only part of a run (a
    /// killed run's `.part`, a cut file, or a file `tenon recover` made from one).
    #[error("{0}")]
    Incomplete(String),
    /// The file system refused.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer refused.
    #[error("writing the run log: {0}")]
    Log(String),
    /// A figure's SVG could not be rendered to PNG (a bug in the figure, not in the input).
    #[error("drawing a figure: {0}")]
    Figure(String),
}

impl Error {
    /// The process exit code for this error; the table is in `tenon --help` and ARCHITECTURE.md.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Scenario { .. } | Error::RunFile { .. } | Error::Usage(_) => 2,
            Error::Divergence(_) => 3,
            Error::Incomplete(_) => 4,
            Error::Io { .. } | Error::Log(_) | Error::Figure(_) => 1,
        }
    }

    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io { path: path.into(), source }
    }
}
