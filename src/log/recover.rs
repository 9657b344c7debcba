//! Saving what a killed run left: every complete record of a `.part` file, rewritten as a
//! valid, indexed MCAP file (same schemas, channels, messages, sequence numbers and log times).

use super::scan::{End, Item, scan};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// Metadata key of a file `tenon recover` made from a cut one: where the records came from.
pub const RECOVERED_FROM: &str = "recovered_from";

/// What [`recover`] kept, and where the input stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    pub messages: u64,
    pub channels: usize,
    /// `None` if the input was already complete.
    pub truncated: Option<(u64, String)>,
}

fn write_err(out: &Path, e: impl std::fmt::Display) -> Error {
    Error::Log(format!("{}: {e}", out.display()))
}

/// Copies every complete record of `input` into `output` (written as `output.part`, renamed
/// when complete). Damage other than truncation is an error, as for reading.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered> {
    let bytes = std::fs::read(input).map_err(|e| Error::io(input, e))?;
    // What every other command would refuse (a foreign or newer file, damage) is refused here
    // too; only a file that stops early is what `recover` is for.
    super::read_run_bytes(&bytes, input)?;
    let scanned = scan(&bytes).map_err(|e| Error::RunFile {
        file: input.display().to_string(),
        offset: e.offset,
        expected: e.expected,
        found: e.found,
    })?;
    let part = std::path::PathBuf::from(format!("{}.part", output.display()));
    let file = File::create(&part).map_err(|e| Error::io(&part, e))?;
    let mut writer = mcap::WriteOptions::new()
        .library(if scanned.library.is_empty() { format!("tenon {}", env!("CARGO_PKG_VERSION")) } else { scanned.library.clone() })
        .profile(scanned.profile.clone())
        .compression(None)
        .create(BufWriter::new(file))
        .map_err(|e| write_err(output, e))?;
    let mut schemas: BTreeMap<u16, u16> = BTreeMap::new();
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    let mut messages = 0u64;
    for item in &scanned.items {
        match item {
            Item::Schema { id, name, encoding, data, .. } => {
                let new = writer.add_schema(name, encoding, data).map_err(|e| write_err(output, e))?;
                schemas.insert(*id, new);
            }
            Item::Channel { id, schema_id, topic, message_encoding, .. } => {
                let schema = if *schema_id == 0 { 0 } else { schemas[schema_id] };
                let new = writer.add_channel(schema, topic, message_encoding, &BTreeMap::new()).map_err(|e| write_err(output, e))?;
                channels.insert(*id, new);
            }
            Item::Message { channel_id, sequence, log_time, data, .. } => {
                let header = mcap::records::MessageHeader {
                    channel_id: channels[channel_id],
                    sequence: *sequence,
                    log_time: *log_time,
                    publish_time: *log_time,
                };
                writer.write_to_known_channel(&header, data).map_err(|e| write_err(output, e))?;
                messages += 1;
            }
            Item::Metadata { name, fields, .. } => {
                let mut fields = fields.clone();
                if let (true, End::Truncated { offset, reason }) = (name == "tenon.run", &scanned.end) {
                    // The file is valid but not the whole run: readers say so, and a replay of it
                    // is "verified, but incomplete", not a divergence.
                    fields.insert(RECOVERED_FROM.into(), format!("{} (it stopped at byte {offset}: {reason})", input.display()));
                }
                writer
                    .write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: fields })
                    .map_err(|e| write_err(output, e))?;
            }
        }
    }
    writer.finish().map_err(|e| write_err(output, e))?;
    drop(writer);
    std::fs::rename(&part, output).map_err(|e| Error::io(output, e))?;
    let truncated = match scanned.end {
        End::Complete => None,
        End::Truncated { offset, reason } => Some((offset, reason)),
    };
    Ok(Recovered { messages, channels: channels.len(), truncated })
}
