//! The MCAP recorder: writes `run.mcap.part`, flushes at every boundary, and renames to
//! `run.mcap` only after the summary is written, so a file named `run.mcap` is complete.

use super::schemas::schema_for;
use crate::error::{Error, Result};
use crate::record::{Kind, Level, Message, Recorder, RunSummaryRecord, Topic};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// What the `tenon.run` metadata record holds.
#[derive(Clone, Debug)]
pub struct RunMetadata {
    pub scenario_toml: String,
    pub scenario_digest: String,
    pub seed: u64,
    pub profile: String,
    pub level: Level,
    /// For `tenon run --reuse`: the run whose policies and J tables this one took.
    pub reused_from: Option<String>,
}

/// Metadata key naming the run a `--reuse` run took its policies and J tables from.
pub const REUSED_FROM: &str = "reused_from";

/// A boundary closes a chunk (and hands it to the OS) only once this many message bytes were
/// written since the last flush, or a stage digest was. A chunk per boundary (every episode)
/// made about 700,000 chunks in a `paper` run, and the mcap writer keeps every chunk's index in
/// memory until the summary and clones them all there: ≈ 280 MB at the end of the run. The
/// byte count depends only on what was written, so the file stays a pure function of the run;
/// a digest is flushed at its boundary, so a partial file still holds every finished stage's.
pub const FLUSH_BYTES: u64 = 64 * 1024;

pub struct McapRecorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    part: PathBuf,
    target: PathBuf,
    level: Level,
    channels: BTreeMap<String, u16>,
    schemas: BTreeMap<Kind, u16>,
    counts: BTreeMap<String, u64>,
    clock: u64,
    /// Messages written since the last flush (a boundary with none closes no chunk).
    unflushed: u64,
    /// Their bytes, and whether a stage digest is among them (see [`FLUSH_BYTES`]).
    unflushed_bytes: u64,
    digest_unflushed: bool,
    /// Test hook: after each flush, the number of messages now on disk, one per line.
    trace: Option<File>,
    error: Option<Error>,
}

/// A writer failure, naming the file: the operating system's own words for an I/O error (a full
/// disk says "No space left on device"), the mcap crate's for anything else.
fn write_failure(file: &Path, e: mcap::McapError) -> Error {
    match e {
        mcap::McapError::Io(source) => Error::io(file, source),
        other => Error::Log(format!("{}: {other}", file.display())),
    }
}

impl McapRecorder {
    /// Opens `<target>.part` and writes the header and the metadata record.
    pub fn create(target: &Path, meta: &RunMetadata) -> Result<McapRecorder> {
        let part = PathBuf::from(format!("{}.part", target.display()));
        // Exclusively: a `.part` that exists belongs to another writer (or to a killed run the
        // run directory's claim did not clear), and two writers must never share a file.
        let file = File::create_new(&part).map_err(|e| Error::io(&part, e))?;
        let mut writer = mcap::WriteOptions::new()
            .library(format!("tenon {}", env!("CARGO_PKG_VERSION")))
            .profile("tenon")
            .compression(None)
            .create(BufWriter::new(file))
            .map_err(|e| write_failure(&part, e))?;
        let mut fields = BTreeMap::new();
        fields.insert("scenario_toml".to_string(), meta.scenario_toml.clone());
        fields.insert("scenario_digest".to_string(), meta.scenario_digest.clone());
        fields.insert("seed".to_string(), meta.seed.to_string());
        fields.insert("profile".to_string(), meta.profile.clone());
        fields.insert("level".to_string(), meta.level.name().to_string());
        if let Some(source) = &meta.reused_from {
            fields.insert(REUSED_FROM.to_string(), source.clone());
        }
        fields.insert("format_version".to_string(), super::LOG_FORMAT_VERSION.to_string());
        fields.insert("digest_version".to_string(), crate::codec::FORMAT_VERSION.to_string());
        fields.insert("tenon_version".to_string(), env!("CARGO_PKG_VERSION").to_string());
        fields.insert("rustc".to_string(), env!("TENON_RUSTC").to_string());
        fields.insert("git_commit".to_string(), env!("TENON_GIT_COMMIT").to_string());
        fields.insert("crates".to_string(), env!("TENON_CRATES").to_string());
        writer
            .write_metadata(&mcap::records::Metadata { name: "tenon.run".into(), metadata: fields })
            .map_err(|e| write_failure(&part, e))?;
        Ok(McapRecorder {
            writer: Some(writer),
            part,
            target: target.to_path_buf(),
            level: meta.level,
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            counts: BTreeMap::new(),
            clock: 0,
            unflushed: 0,
            unflushed_bytes: 0,
            digest_unflushed: false,
            trace: None,
            error: None,
        })
    }

    /// After every flush, appends the number of messages on disk to `path` (the kill test
    /// compares it with what a reader finds in the partial file).
    pub fn trace_flushes(&mut self, path: &Path) -> Result<()> {
        self.trace = Some(File::create(path).map_err(|e| Error::io(path, e))?);
        Ok(())
    }

    fn channel(&mut self, topic: &Topic, path: &str) -> mcap::McapResult<u16> {
        if let Some(id) = self.channels.get(path) {
            return Ok(*id);
        }
        let writer = self.writer.as_mut().expect("open until finish");
        let schema_id = match self.schemas.get(&topic.kind) {
            Some(id) => *id,
            None => {
                let id = writer.add_schema(topic.kind.schema_name(), "jsonschema", schema_for(topic.kind).as_bytes())?;
                self.schemas.insert(topic.kind, id);
                id
            }
        };
        let id = writer.add_channel(schema_id, path, "json", &BTreeMap::new())?;
        self.channels.insert(path.to_string(), id);
        Ok(id)
    }

    fn write(&mut self, topic: &Topic, data: &[u8]) -> mcap::McapResult<()> {
        let path = topic.path();
        let channel_id = self.channel(topic, &path)?;
        let count = self.counts.entry(path).or_insert(0);
        let header = mcap::records::MessageHeader { channel_id, sequence: *count as u32, log_time: self.clock, publish_time: self.clock };
        *count += 1;
        self.clock += 1;
        self.unflushed += 1;
        self.unflushed_bytes += data.len() as u64;
        self.digest_unflushed |= topic.kind == Kind::Digest;
        self.writer.as_mut().expect("open until finish").write_to_known_channel(&header, data)
    }

    /// Writes tenon's own per-channel counts, the MCAP summary and footer, then renames
    /// `.part` to the target. Any earlier write error is reported here.
    pub fn finish(mut self) -> Result<PathBuf> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let mut message_counts = self.counts.clone();
        message_counts.insert(Topic::run_summary().path(), 1);
        let summary = Message::new(Topic::run_summary(), &RunSummaryRecord { message_counts });
        self.write(&summary.topic, &summary.json).map_err(|e| write_failure(&self.part, e))?;
        let mut writer = self.writer.take().expect("finish once");
        writer.finish().map_err(|e| write_failure(&self.part, e))?;
        drop(writer);
        std::fs::rename(&self.part, &self.target).map_err(|e| Error::io(&self.target, e))?;
        Ok(self.target.clone())
    }
}

impl Recorder for McapRecorder {
    fn wants(&self, level: Level) -> bool {
        level <= self.level
    }

    fn push(&mut self, message: Message) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.write(&message.topic, &message.json) {
            self.error = Some(write_failure(&self.part, e));
        }
    }

    fn boundary(&mut self) {
        if self.error.is_some() || self.unflushed == 0 {
            return;
        }
        if self.unflushed_bytes < FLUSH_BYTES && !self.digest_unflushed {
            return;
        }
        if let Err(e) = self.writer.as_mut().expect("open until finish").flush() {
            self.error = Some(write_failure(&self.part, e));
            return;
        }
        (self.unflushed, self.unflushed_bytes, self.digest_unflushed) = (0, 0, false);
        if let Some(trace) = &mut self.trace {
            use std::io::Write;
            let _ = writeln!(trace, "{}", self.clock);
        }
    }

    /// An unnamed file in the run directory (the disk the user chose for the log, unlike a
    /// `/tmp` that may be memory); the system removes it when it is closed, even by a kill.
    fn scratch(&mut self) -> Option<std::io::Result<File>> {
        let dir = self.part.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        Some(tempfile::tempfile_in(dir))
    }

    fn lost(&mut self, error: Error) {
        self.error.get_or_insert(error);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_disk_is_named_with_the_file_and_the_os_reason() {
        let full = std::io::Error::from_raw_os_error(28); // ENOSPC
        let e = write_failure(Path::new("runs/x/run.mcap.part"), mcap::McapError::Io(full));
        let text = e.to_string();
        assert!(text.starts_with("runs/x/run.mcap.part: No space left on device"), "{text}");
        assert!(!text.contains("compression"), "tenon writes no compressed streams: {text}");
        assert_eq!(e.exit_code(), 1);
    }
}
