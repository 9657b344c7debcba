//! The channel kind and the JSON Schema of every record type, in one list: the schema is derived
//! from the record struct (schemars, draft 2020-12, which Foxglove and the Python `jsonschema`
//! package read), and the same list gives each struct its [`Record::KIND`].

use crate::eval::Tally;
use crate::learn::{JTableRow, Policy};
use crate::plan::NodeRecord;
use crate::record::{DigestRecord, EpisodeRecord, Kind, Record, RunSummaryRecord, SimulationRecord, TransitionRecord};

macro_rules! kinds {
    ($($kind:ident => $ty:ty),* $(,)?) => {
        $(impl Record for $ty {
            const KIND: Kind = Kind::$kind;
        })*

        /// The JSON Schema text of `kind`'s records.
        pub fn schema_for(kind: Kind) -> String {
            let schema = match kind {
                $(Kind::$kind => schemars::schema_for!($ty),)*
            };
            serde_json::to_string(&schema).expect("schemas serialise")
        }
    };
}

kinds! {
    Episode => EpisodeRecord,
    Transition => TransitionRecord,
    Simulation => SimulationRecord,
    Node => NodeRecord,
    Policy => Policy,
    JtableRow => JTableRow,
    Tally => Tally,
    Digest => DigestRecord,
    RunSummary => RunSummaryRecord,
}
