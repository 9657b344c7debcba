//! A linear walk over the bytes of an MCAP file that keeps the byte offset of every record and
//! checks every CRC the writer stored, so a damaged file's error says where it broke and what
//! was expected there. Only uncompressed chunks are opened (tenon writes no others).
//!
//! Hand-written rather than on `mcap` 0.26 (measured against its source and 21,256 bit-flipped
//! files): its `sans_io::LinearReader` can bound record lengths and check CRCs (both off by
//! default), but its errors carry no byte offset, it reports no record's offset, and it cannot
//! tell a never-closed file's half-patched last chunk from damage; its record parser still
//! reserves whatever a string length claims (up to 4 GiB), and its chunk walk can panic on an
//! inner record that overruns its chunk (`linear_reader.rs:745`). Every length here is checked
//! against the bytes that are actually there before it is used.

use std::collections::BTreeMap;

/// The eight bytes every MCAP file starts and ends with.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_CHUNK: u8 = 0x06;
const OP_METADATA: u8 = 0x0C;
const OP_DATA_END: u8 = 0x0F;

/// A record tenon reads, with the offset of its opcode byte.
#[derive(Debug, Clone, PartialEq)]
pub enum Item<'a> {
    Schema { offset: u64, id: u16, name: String, encoding: String, data: &'a [u8] },
    Channel { offset: u64, id: u16, schema_id: u16, topic: String, message_encoding: String },
    Message { offset: u64, channel_id: u16, sequence: u32, log_time: u64, data: &'a [u8] },
    Metadata { offset: u64, name: String, fields: BTreeMap<String, String> },
}

/// How the walk ended.
#[derive(Debug, Clone, PartialEq)]
pub enum End {
    /// Footer and closing magic present; every stored CRC matched.
    Complete,
    /// The bytes stop early (a killed writer's `.part` file, or a cut copy). Items hold every
    /// complete record before `offset`; `reason` says what was cut.
    Truncated { offset: u64, reason: String },
}

/// Everything the walk found.
#[derive(Debug, Clone)]
pub struct Scan<'a> {
    pub library: String,
    pub profile: String,
    pub items: Vec<Item<'a>>,
    pub end: End,
}

/// Why the bytes are not a readable MCAP file: the offset, what belonged there, what was there.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanError {
    pub offset: u64,
    pub expected: String,
    pub found: String,
}

fn err<T>(offset: u64, expected: impl Into<String>, found: impl Into<String>) -> Result<T, ScanError> {
    Err(ScanError { offset, expected: expected.into(), found: found.into() })
}

/// A bounds-checked little-endian reader over one record body; offsets are absolute.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    base: u64,
    what: &'static str,
}

impl<'a> Body<'a> {
    fn at(&self) -> u64 {
        self.base + self.pos as u64
    }
    fn take(&mut self, n: u64, field: &str) -> Result<&'a [u8], ScanError> {
        let left = (self.bytes.len() - self.pos) as u64;
        if n > left {
            return err(self.at(), format!("{n} bytes of {} field `{field}`", self.what), format!("only {left} left in the record"));
        }
        let out = &self.bytes[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(out)
    }
    fn u16(&mut self, field: &str) -> Result<u16, ScanError> {
        Ok(u16::from_le_bytes(self.take(2, field)?.try_into().expect("2 bytes")))
    }
    fn u32(&mut self, field: &str) -> Result<u32, ScanError> {
        Ok(u32::from_le_bytes(self.take(4, field)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, field: &str) -> Result<u64, ScanError> {
        Ok(u64::from_le_bytes(self.take(8, field)?.try_into().expect("8 bytes")))
    }
    fn string(&mut self, field: &str) -> Result<String, ScanError> {
        let at = self.at();
        let len = self.u32(field)?;
        let bytes = self.take(u64::from(len), field)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| ScanError {
            offset: at,
            expected: format!("UTF-8 text in {} field `{field}`", self.what),
            found: "invalid UTF-8".into(),
        })
    }
    fn string_map(&mut self, field: &str) -> Result<BTreeMap<String, String>, ScanError> {
        let len = self.u32(field)?;
        let bytes = self.take(u64::from(len), field)?;
        let mut inner = Body { bytes, pos: 0, base: self.at() - u64::from(len), what: self.what };
        let mut map = BTreeMap::new();
        while inner.pos < bytes.len() {
            let key = inner.string(field)?;
            let value = inner.string(field)?;
            map.insert(key, value);
        }
        Ok(map)
    }
    fn rest(&mut self) -> &'a [u8] {
        let out = &self.bytes[self.pos..];
        self.pos = self.bytes.len();
        out
    }
}

fn op_name(op: u8) -> String {
    let name = match op {
        OP_HEADER => "Header",
        OP_FOOTER => "Footer",
        OP_SCHEMA => "Schema",
        OP_CHANNEL => "Channel",
        OP_MESSAGE => "Message",
        OP_CHUNK => "Chunk",
        0x07 => "MessageIndex",
        0x08 => "ChunkIndex",
        0x09 => "Attachment",
        0x0A => "AttachmentIndex",
        0x0B => "Statistics",
        OP_METADATA => "Metadata",
        0x0D => "MetadataIndex",
        0x0E => "SummaryOffset",
        OP_DATA_END => "DataEnd",
        _ => return format!("opcode {op:#04x}"),
    };
    format!("{name} ({op:#04x})")
}

/// What a record's frame holds once it is known to fit: opcode, body, offsets.
struct Frame<'a> {
    op: u8,
    offset: u64,
    body: &'a [u8],
    next: usize,
}

/// Reads the frame at `pos` of `bytes` (absolute offset `base + pos`); `Err` (offset, what was
/// cut) when the bytes stop before the record does.
fn frame<'a>(bytes: &'a [u8], pos: usize, base: u64) -> Result<Frame<'a>, (u64, String)> {
    let offset = base + pos as u64;
    let left = bytes.len() - pos;
    if left < 9 {
        return Err((offset, format!("the file ends {left} bytes into a record's opcode and length")));
    }
    let op = bytes[pos];
    let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
    if op == OP_CHUNK && len == u64::MAX {
        return Err((offset, "an unfinished chunk (its writer was stopped before closing it)".into()));
    }
    if len > (left - 9) as u64 {
        return Err((offset, format!("a {} record of {len} bytes, of which only {} are in the file", op_name(op), left - 9)));
    }
    let next = pos + 9 + len as usize;
    Ok(Frame { op, offset, body: &bytes[pos + 9..next], next })
}

/// Walks `bytes`. `Err` for damage (bad magic, CRC mismatch, a record that does not parse);
/// a file that simply stops is `Ok` with [`End::Truncated`].
pub fn scan(bytes: &[u8]) -> Result<Scan<'_>, ScanError> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        let found = if bytes.starts_with(&MAGIC[..bytes.len().min(8)]) { "a file shorter than the magic" } else { "other bytes" };
        return err(0, "the MCAP magic bytes 89 4D 43 41 50 30 0D 0A", found);
    }
    let mut out = Scan { library: String::new(), profile: String::new(), items: Vec::new(), end: End::Complete };
    let mut channels: BTreeMap<u16, ()> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, ()> = BTreeMap::new();
    // A file that ends with the closing magic was not cut: a record running past its end is damage.
    let closed = bytes.len() >= 16 && bytes.ends_with(MAGIC);
    let mut pos = 8usize;
    let mut summary_start: Option<usize> = None;
    loop {
        if pos == bytes.len() {
            out.end = End::Truncated { offset: pos as u64, reason: "the file ends between records, before the footer".into() };
            return Ok(out);
        }
        let f = match frame(bytes, pos, 0) {
            Ok(f) => f,
            Err((offset, reason)) if closed => {
                return err(offset, "a record that fits in the file (it ends with the closing magic, so it was not cut)", reason);
            }
            Err((offset, reason)) => {
                out.end = End::Truncated { offset, reason };
                return Ok(out);
            }
        };
        if pos == 8 && f.op != OP_HEADER {
            return err(f.offset, "a Header record (0x01) right after the magic", op_name(f.op));
        }
        let mut body = Body { bytes: f.body, pos: 0, base: f.offset + 9, what: "record" };
        match f.op {
            OP_HEADER => {
                body.what = "Header";
                out.profile = body.string("profile")?;
                out.library = body.string("library")?;
            }
            OP_FOOTER => {
                body.what = "Footer";
                let _summary_start = body.u64("summary_start")?;
                let _summary_offset_start = body.u64("summary_offset_start")?;
                let crc = body.u32("summary_crc")?;
                let from = summary_start.unwrap_or(f.offset as usize);
                let covered = &bytes[from..f.offset as usize + 9 + 16];
                if crc != 0 && crc32fast::hash(covered) != crc {
                    return err(
                        from as u64,
                        format!("summary bytes {from}..{} matching the footer's CRC {crc:#010x}", f.offset + 25),
                        format!("CRC {:#010x} (the summary is damaged)", crc32fast::hash(covered)),
                    );
                }
                let tail = &bytes[f.next..];
                if tail != MAGIC {
                    let found = if MAGIC.starts_with(tail) {
                        format!("{} of its 8 bytes", tail.len())
                    } else {
                        format!("{} other bytes", tail.len())
                    };
                    return err(f.next as u64, "the closing MCAP magic right after the footer, then the end of the file", found);
                }
                out.end = End::Complete;
                return Ok(out);
            }
            OP_DATA_END => {
                body.what = "DataEnd";
                let crc = body.u32("data_section_crc")?;
                let computed = crc32fast::hash(&bytes[..pos]);
                if crc != 0 && computed != crc {
                    return err(
                        f.offset,
                        format!("data section bytes 0..{pos} matching the DataEnd CRC {crc:#010x}"),
                        format!("CRC {computed:#010x} (bytes before this point are damaged)"),
                    );
                }
                summary_start = Some(f.next);
            }
            OP_CHUNK if summary_start.is_none() => {
                let before = out.items.len();
                match read_chunk(&f, &mut out.items, &mut schemas, &mut channels) {
                    Ok(()) => {}
                    // The last record of a file that was never closed: a chunk whose header the
                    // killed writer was still patching. Everything before it stands.
                    Err(e) if !closed && f.next == bytes.len() => {
                        out.items.truncate(before);
                        out.end =
                            End::Truncated { offset: f.offset, reason: format!("an unfinished last chunk ({}: {})", e.expected, e.found) };
                        return Ok(out);
                    }
                    Err(e) => return Err(e),
                }
            }
            _ if summary_start.is_none() => read_item(&f, &mut out.items, &mut schemas, &mut channels, false)?,
            // Summary records repeat what the data section said; their bytes are covered by the
            // footer's CRC.
            _ => {}
        }
        pos = f.next;
    }
}

/// Opens an uncompressed chunk: checks its sizes and CRC, then reads the records inside.
fn read_chunk<'a>(
    f: &Frame<'a>,
    items: &mut Vec<Item<'a>>,
    schemas: &mut BTreeMap<u16, ()>,
    channels: &mut BTreeMap<u16, ()>,
) -> Result<(), ScanError> {
    let mut body = Body { bytes: f.body, pos: 0, base: f.offset + 9, what: "Chunk" };
    let _start = body.u64("message_start_time")?;
    let _end = body.u64("message_end_time")?;
    let size = body.u64("uncompressed_size")?;
    let crc = body.u32("uncompressed_crc")?;
    let compression = body.string("compression")?;
    if !compression.is_empty() {
        return err(
            f.offset,
            "an uncompressed chunk (tenon writes no others)",
            format!("compression `{compression}` (run `mcap decompress` first)"),
        );
    }
    let records_at = body.at();
    let records_len = body.u64("records length")?;
    let records = body.take(records_len, "records")?;
    if records_len != size {
        return err(f.offset, format!("uncompressed_size equal to the records' length {records_len}"), size.to_string());
    }
    let computed = crc32fast::hash(records);
    if crc != 0 && computed != crc {
        return err(
            f.offset,
            format!("chunk records matching the stored CRC {crc:#010x}"),
            format!("CRC {computed:#010x} (bytes {}..{} are damaged)", records_at + 8, records_at + 8 + records_len),
        );
    }
    let mut inner = 0usize;
    while inner < records.len() {
        let g = match frame(records, inner, records_at + 8) {
            Ok(g) => g,
            Err((offset, reason)) => return err(offset, "a whole record inside the chunk", reason),
        };
        read_item(&g, items, schemas, channels, true)?;
        inner = g.next;
    }
    Ok(())
}

/// Parses a Schema, Channel, Message or Metadata record into `items`; skips index records.
fn read_item<'a>(
    f: &Frame<'a>,
    items: &mut Vec<Item<'a>>,
    schemas: &mut BTreeMap<u16, ()>,
    channels: &mut BTreeMap<u16, ()>,
    in_chunk: bool,
) -> Result<(), ScanError> {
    let mut body = Body { bytes: f.body, pos: 0, base: f.offset + 9, what: "record" };
    match f.op {
        OP_SCHEMA => {
            body.what = "Schema";
            let id = body.u16("id")?;
            let name = body.string("name")?;
            let encoding = body.string("encoding")?;
            let len = body.u32("data length")?;
            let data = body.take(u64::from(len), "data")?;
            schemas.insert(id, ());
            items.push(Item::Schema { offset: f.offset, id, name, encoding, data });
        }
        OP_CHANNEL => {
            body.what = "Channel";
            let id = body.u16("id")?;
            let schema_id = body.u16("schema_id")?;
            let topic = body.string("topic")?;
            let message_encoding = body.string("message_encoding")?;
            let _metadata = body.string_map("metadata")?;
            if schema_id != 0 && !schemas.contains_key(&schema_id) {
                return err(
                    f.offset,
                    "a schema id declared by an earlier Schema record",
                    format!("schema id {schema_id} on channel `{topic}`"),
                );
            }
            channels.insert(id, ());
            items.push(Item::Channel { offset: f.offset, id, schema_id, topic, message_encoding });
        }
        OP_MESSAGE => {
            body.what = "Message";
            let channel_id = body.u16("channel_id")?;
            let sequence = body.u32("sequence")?;
            let log_time = body.u64("log_time")?;
            let _publish_time = body.u64("publish_time")?;
            if !channels.contains_key(&channel_id) {
                return err(f.offset, "a channel id declared by an earlier Channel record", format!("channel id {channel_id}"));
            }
            items.push(Item::Message { offset: f.offset, channel_id, sequence, log_time, data: body.rest() });
        }
        OP_METADATA if !in_chunk => {
            body.what = "Metadata";
            let name = body.string("name")?;
            let fields = body.string_map("metadata")?;
            items.push(Item::Metadata { offset: f.offset, name, fields });
        }
        OP_HEADER | OP_FOOTER | OP_CHUNK | OP_DATA_END | OP_METADATA => {
            let place = if in_chunk { "inside a chunk" } else { "at this point of the data section" };
            return err(f.offset, format!("a record allowed {place}"), op_name(f.op));
        }
        // Message indexes, attachments and statistics carry nothing tenon reads.
        _ => {}
    }
    Ok(())
}
