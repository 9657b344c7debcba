//! The run log: an MCAP file per run, one channel per record type, JSON + JSON Schema so
//! Foxglove and any MCAP reader decode it with no custom code.

mod mcap_read;
mod mcap_sink;
mod recover;
mod scan;
mod schemas;

pub use mcap_read::{Logged, RunLog, read_run, read_run_bytes, read_run_partial};
pub use mcap_sink::{McapRecorder, NullRecorder, REUSED_FROM, RunMetadata, SUMMARY_TOPIC};
pub use recover::{Recovered, recover};
pub use scan::{End, Item, MAGIC, Scan, ScanError, scan};
pub use schemas::{level_for, schema_for};
