//! The run log: an MCAP file per run, one channel per record type, JSON + JSON Schema so
//! Foxglove and any MCAP reader decode it with no custom code.

mod mcap_read;
mod mcap_sink;
mod order;
mod recover;
mod scan;
mod schemas;

pub use mcap_read::{Logged, RunLog, read_run, read_run_bytes, read_run_partial};
pub use mcap_sink::{McapRecorder, REUSED_FROM, RunMetadata};
pub use order::check_order;
pub use recover::{RECOVERED_FROM, Recovered, recover};
pub use scan::{End, Item, MAGIC, Scan, ScanError, scan};
pub use schemas::schema_for;

/// Version of the run file's layout (topics, record shapes, metadata keys), written as the
/// metadata's `format_version`. It moves with the log alone; the version the digests hash is
/// [`crate::codec::FORMAT_VERSION`] (metadata `digest_version`). Version 1 named the tree
/// stage's topics `/plan/<tree>/…`; the reader maps them. Versions 1 and 2 wrote the evaluation
/// row after row; version 3 writes the rows of one episode index together (episode by episode,
/// row by row within one) and every row's tally and digest after the last episode; the reader
/// puts older files in that order.
pub const LOG_FORMAT_VERSION: u32 = 3;
