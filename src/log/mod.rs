//! The run log: an MCAP file per run, one channel per record type, JSON + JSON Schema so
//! Foxglove and any MCAP reader decode it with no custom code.

mod mcap_read;
mod mcap_sink;
mod schemas;

pub use mcap_read::{RunLog, read_run};
pub use mcap_sink::{McapRecorder, NullRecorder, RunMetadata};
pub use schemas::schema_for;
