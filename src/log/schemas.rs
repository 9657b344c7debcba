//! The JSON Schema of every channel kind, derived from its record struct (schemars, draft
//! 2020-12, which Foxglove and the Python `jsonschema` package read).

use crate::eval::Tally;
use crate::learn::{JTableRow, Policy};
use crate::plan::NodeRecord;
use crate::record::{DigestRecord, EpisodeRecord, Kind, RunSummaryRecord, SimulationRecord, TransitionRecord};

/// The JSON Schema text of `kind`'s records.
pub fn schema_for(kind: Kind) -> String {
    let schema = match kind {
        Kind::Episode => schemars::schema_for!(EpisodeRecord),
        Kind::Transition => schemars::schema_for!(TransitionRecord),
        Kind::Simulation => schemars::schema_for!(SimulationRecord),
        Kind::Node => schemars::schema_for!(NodeRecord),
        Kind::Policy => schemars::schema_for!(Policy),
        Kind::JtableRow => schemars::schema_for!(JTableRow),
        Kind::Tally => schemars::schema_for!(Tally),
        Kind::Digest => schemars::schema_for!(DigestRecord),
        Kind::RunSummary => schemars::schema_for!(RunSummaryRecord),
    };
    serde_json::to_string(&schema).expect("schemas serialise")
}
