//! [`Ordered`] lanes: the records of parallel work, written to one recorder in index order while
//! the work runs, in bounded memory.
//!
//! Lane `i`'s records and boundaries go straight through while every lane before it has
//! finished; until then they wait and are replayed, boundaries included, when it becomes the
//! head. The recorder therefore sees the same calls in the same order for any thread count and
//! any timing (so the file bytes are the same), and a killed run has already written every
//! finished episode of the head lane.
//!
//! Waiting records are kept in memory up to [`MEMORY_LIMIT`] bytes over all lanes; past that the
//! lane holding the most moves its records, as one segment, to a scratch file the recorder
//! provides (an unnamed file beside its own, which the system removes when it is closed, even
//! by a kill). A paper-size tree stage logs about 1.2 M simulations, most of them behind the
//! head tree, and kept them all in memory before (851 MB at peak). A recorder without a scratch
//! file keeps everything in memory, as before; what is written is the same either way.

use crate::error::Error;
use crate::record::{Level, Message, Recorder, Topic};
use std::fs::File;
use std::os::unix::fs::FileExt;

/// Bytes of waiting records (their JSON and topic paths) kept in memory over all lanes.
pub const MEMORY_LIMIT: usize = 64 << 20;

/// What a lane saw, kept until the lane is at the head of the order (and, in a unit file, what
/// a work unit logged: `pipeline::units`).
#[derive(Debug)]
pub(crate) enum Event {
    Push(Message),
    Boundary,
}

impl Event {
    /// What the event costs in memory, near enough for a limit.
    fn bytes(&self) -> usize {
        match self {
            Event::Push(m) => m.json.len() + m.topic.name.len() + 64,
            Event::Boundary => 16,
        }
    }

    /// `0` for a boundary; `1`, the topic path's length (u32 LE) and bytes, the JSON's length
    /// (u32 LE) and bytes for a message.
    pub(crate) fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Event::Boundary => out.push(0),
            Event::Push(m) => Event::encode_push(m, out),
        }
    }

    /// [`Event::encode`] of `Event::Push(message)`, from a borrowed message (a unit file writes
    /// every message its lane also keeps, and need not copy it for that).
    pub(crate) fn encode_push(message: &Message, out: &mut Vec<u8>) {
        let path = message.topic.path();
        out.push(1);
        for part in [path.as_bytes(), &message.json] {
            out.extend_from_slice(&(part.len() as u32).to_le_bytes());
            out.extend_from_slice(part);
        }
    }

    /// The next event written by [`Event::encode`] from `input`; `Ok(None)` at its end, an
    /// `InvalidData` error for bytes that are not an event.
    pub(crate) fn read_from(input: &mut impl std::io::Read) -> std::io::Result<Option<Event>> {
        let bad = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, what.to_string());
        let mut tag = [0u8; 1];
        if input.read(&mut tag)? == 0 {
            return Ok(None);
        }
        let part = |input: &mut dyn std::io::Read| -> std::io::Result<Vec<u8>> {
            let mut len = [0u8; 4];
            input.read_exact(&mut len)?;
            let mut bytes = vec![0; u32::from_le_bytes(len) as usize];
            input.read_exact(&mut bytes)?;
            Ok(bytes)
        };
        match tag[0] {
            0 => Ok(Some(Event::Boundary)),
            1 => {
                let path = part(input)?;
                let topic = std::str::from_utf8(&path).ok().and_then(Topic::parse).ok_or_else(|| bad("not a topic path"))?;
                Ok(Some(Event::Push(Message { topic, json: part(input)? })))
            }
            _ => Err(bad("not an event tag")),
        }
    }

    /// Hands the event to `rec`.
    pub(crate) fn replay(self, rec: &mut (dyn Recorder + Send + '_)) {
        replay_event(rec, self);
    }

    /// The events of one segment written by [`Event::encode`]; `None` if it does not read back.
    fn decode_all(mut bytes: &[u8]) -> Option<Vec<Event>> {
        fn take<'a>(bytes: &mut &'a [u8], n: usize) -> Option<&'a [u8]> {
            let (head, tail) = (bytes.get(..n)?, bytes.get(n..)?);
            *bytes = tail;
            Some(head)
        }
        fn part<'a>(bytes: &mut &'a [u8]) -> Option<&'a [u8]> {
            let n = u32::from_le_bytes(take(bytes, 4)?.try_into().ok()?) as usize;
            take(bytes, n)
        }
        let mut events = Vec::new();
        while let Some((&tag, rest)) = bytes.split_first() {
            bytes = rest;
            events.push(match tag {
                0 => Event::Boundary,
                1 => {
                    let topic = Topic::parse(std::str::from_utf8(part(&mut bytes)?).ok()?)?;
                    Event::Push(Message { topic, json: part(&mut bytes)?.to_vec() })
                }
                _ => return None,
            });
        }
        Some(events)
    }
}

fn replay_event(rec: &mut (dyn Recorder + Send + '_), event: Event) {
    match event {
        Event::Push(message) => rec.push(message),
        Event::Boundary => rec.boundary(),
    }
}

#[derive(Debug, Default)]
struct LaneState {
    /// Events not yet written, after those in `segments`.
    pending: Vec<Event>,
    pending_bytes: usize,
    /// (offset, length) of this lane's earlier events in the scratch file, in order.
    segments: Vec<(u64, usize)>,
    done: bool,
}

struct OrderedState<'r> {
    rec: &'r mut (dyn Recorder + Send),
    head: usize,
    lanes: Vec<LaneState>,
    pending_bytes: usize,
    memory_limit: usize,
    /// Where waiting lanes go when memory is full, once asked for, and the end of its data.
    scratch: Option<File>,
    scratch_end: u64,
    /// False once the recorder had no scratch file or a write to it failed: from then on
    /// waiting records stay in memory (nothing is lost, memory is no longer bounded).
    may_spill: bool,
}

/// Streams the records of parallel work to one recorder in index order while it runs (see the
/// module's documentation).
pub struct Ordered<'r> {
    state: std::sync::Mutex<OrderedState<'r>>,
    level: Option<Level>,
}

impl<'r> Ordered<'r> {
    /// `lanes` indices, to be written in order to `rec`.
    pub fn new(rec: &'r mut (dyn Recorder + Send), lanes: usize) -> Ordered<'r> {
        Ordered::with_memory_limit(rec, lanes, MEMORY_LIMIT)
    }

    /// As [`Ordered::new`], keeping at most `memory_limit` bytes of waiting records in memory.
    pub fn with_memory_limit(rec: &'r mut (dyn Recorder + Send), lanes: usize, memory_limit: usize) -> Ordered<'r> {
        let level = Level::ALL.into_iter().rev().find(|l| rec.wants(*l));
        let lanes = (0..lanes).map(|_| LaneState::default()).collect();
        let state = OrderedState { rec, head: 0, lanes, pending_bytes: 0, memory_limit, scratch: None, scratch_end: 0, may_spill: true };
        Ordered { state: std::sync::Mutex::new(state), level }
    }

    /// The recorder for index `index`; dropping it marks the index finished.
    pub fn lane(&self, index: usize) -> Lane<'_, 'r> {
        Lane { ordered: self, index }
    }

    fn state(&self) -> std::sync::MutexGuard<'_, OrderedState<'r>> {
        // A panicking worker poisons the lock; the records it left are still in order.
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn event(&self, index: usize, event: Event) {
        let mut st = self.state();
        if st.head == index {
            replay_event(st.rec, event);
            return;
        }
        let bytes = event.bytes();
        st.pending_bytes += bytes;
        let lane = &mut st.lanes[index];
        lane.pending_bytes += bytes;
        lane.pending.push(event);
        if st.pending_bytes > st.memory_limit && st.may_spill {
            st.spill();
        }
    }

    fn finish(&self, index: usize) {
        let mut st = self.state();
        st.lanes[index].done = true;
        while st.head < st.lanes.len() && st.lanes[st.head].done {
            st.head += 1;
            let head = st.head;
            if head < st.lanes.len() {
                st.replay_lane(head);
            }
        }
    }
}

impl OrderedState<'_> {
    /// Moves the largest waiting lanes to the scratch file until at most half the limit stays
    /// in memory (or keeps everything, without a scratch file).
    fn spill(&mut self) {
        if self.scratch.is_none() {
            match self.rec.scratch() {
                Some(Ok(file)) => self.scratch = Some(file),
                _ => {
                    self.may_spill = false;
                    return;
                }
            }
        }
        let file = self.scratch.as_ref().expect("opened above");
        while self.pending_bytes > self.memory_limit / 2 {
            let index = (0..self.lanes.len()).max_by_key(|i| (self.lanes[*i].pending_bytes, std::cmp::Reverse(*i))).unwrap_or(0);
            let lane = &mut self.lanes[index];
            let mut bytes = Vec::with_capacity(lane.pending_bytes);
            lane.pending.iter().for_each(|e| e.encode(&mut bytes));
            if file.write_all_at(&bytes, self.scratch_end).is_err() {
                self.may_spill = false;
                return;
            }
            lane.segments.push((self.scratch_end, bytes.len()));
            self.scratch_end += bytes.len() as u64;
            self.pending_bytes -= lane.pending_bytes;
            lane.pending_bytes = 0;
            lane.pending.clear();
        }
    }

    /// Writes out everything lane `index` has waited with: its segments, then its memory.
    fn replay_lane(&mut self, index: usize) {
        let segments = std::mem::take(&mut self.lanes[index].segments);
        for (offset, len) in segments {
            let events = self.scratch.as_ref().and_then(|file| read_segment(file, offset, len));
            match events {
                Some(events) => events.into_iter().for_each(|e| replay_event(self.rec, e)),
                None => self.rec.lost(Error::Log(format!(
                    "records of parallel work kept in a scratch file did not read back ({len} bytes at offset {offset})"
                ))),
            }
        }
        if self.scratch_end > 0
            && self.lanes.iter().all(|l| l.segments.is_empty())
            && let Some(file) = &self.scratch
            && file.set_len(0).is_ok()
        {
            // Every segment is written out: the space is free again.
            self.scratch_end = 0;
        }
        let lane = &mut self.lanes[index];
        let pending = std::mem::take(&mut lane.pending);
        self.pending_bytes -= std::mem::take(&mut lane.pending_bytes);
        for event in pending {
            replay_event(self.rec, event);
        }
    }
}

fn read_segment(file: &File, offset: u64, len: usize) -> Option<Vec<Event>> {
    let mut bytes = vec![0; len];
    file.read_exact_at(&mut bytes, offset).ok()?;
    Event::decode_all(&bytes)
}

/// One index's view of an [`Ordered`] recorder.
pub struct Lane<'o, 'r> {
    ordered: &'o Ordered<'r>,
    index: usize,
}

impl Recorder for Lane<'_, '_> {
    fn wants(&self, level: Level) -> bool {
        self.ordered.level.is_some_and(|l| level <= l)
    }
    fn push(&mut self, message: Message) {
        if self.wants(Level::Summary) {
            self.ordered.event(self.index, Event::Push(message));
        }
    }
    fn boundary(&mut self) {
        if self.wants(Level::Summary) {
            self.ordered.event(self.index, Event::Boundary);
        }
    }
    /// Lanes within a lane (a learner's episode blocks) spill beside the outer recorder too.
    fn scratch(&mut self) -> Option<std::io::Result<File>> {
        self.ordered.state().rec.scratch()
    }
    fn lost(&mut self, error: Error) {
        self.ordered.state().rec.lost(error);
    }
}

impl Drop for Lane<'_, '_> {
    fn drop(&mut self) {
        self.ordered.finish(self.index);
    }
}

impl Drop for Ordered<'_> {
    /// Writes out any lane that never ran, so no record is left behind.
    fn drop(&mut self) {
        let lanes = self.state().lanes.len();
        for index in 0..lanes {
            if !self.state().lanes[index].done {
                self.finish(index);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{Buffer, RecordExt, Stage};

    /// A [`Buffer`] that also gives a scratch file, and counts how often it was asked.
    struct Spilling {
        buffer: Buffer,
        asked: u32,
    }

    impl Recorder for Spilling {
        fn wants(&self, level: Level) -> bool {
            self.buffer.wants(level)
        }
        fn push(&mut self, message: Message) {
            self.buffer.push(message);
        }
        fn boundary(&mut self) {
            self.buffer.push(Message { topic: Topic::digest(), json: b"boundary".to_vec() });
        }
        fn scratch(&mut self) -> Option<std::io::Result<File>> {
            self.asked += 1;
            Some(tempfile())
        }
    }

    fn tempfile() -> std::io::Result<File> {
        let path = std::env::temp_dir().join(format!("tenon-lanes-test-{}-{:?}", std::process::id(), std::thread::current().id()));
        let file = File::options().read(true).write(true).create_new(true).open(&path)?;
        std::fs::remove_file(&path)?;
        Ok(file)
    }

    /// Lanes 0..4 of 50 records each, pushed in the order `order` names (lane, record) and
    /// finished after their last record; the messages the recorder got, and whether it spilled.
    fn written(order: &[(usize, u32)], limit: usize) -> (Vec<(String, Vec<u8>)>, u32) {
        let mut rec = Spilling { buffer: Buffer::new(Level::Episodes), asked: 0 };
        {
            let ordered = Ordered::with_memory_limit(&mut rec, 4, limit);
            let mut lanes: Vec<_> = (0..4).map(|i| Some(ordered.lane(i))).collect();
            for &(lane, k) in order {
                let l = lanes[lane].as_mut().expect("pushed before its end");
                let topic = Topic::episode(Stage::Eval, &format!("row/{lane}"));
                l.push(Message {
                    topic: topic.clone(),
                    json: format!("{{\"k\":{k},\"pad\":\"{}\"}}", "x".repeat(k as usize)).into_bytes(),
                });
                if k % 10 == 9 {
                    l.boundary();
                }
                if k == 49 {
                    lanes[lane] = None;
                }
            }
        }
        let messages = rec.buffer.messages.iter().map(|m| (m.topic.path(), m.json.clone())).collect();
        (messages, rec.asked)
    }

    #[test]
    fn lanes_write_in_index_order_the_same_bytes_whether_or_not_they_spill() {
        let in_order: Vec<(usize, u32)> = (0..4).flat_map(|l| (0..50).map(move |k| (l, k))).collect();
        // The last lane first, then the others interleaved backwards: every lane but one waits.
        let mut scrambled: Vec<(usize, u32)> = (0..50).map(|k| (3, k)).collect();
        scrambled.extend((0..50).flat_map(|k| [(2, k), (1, k), (0, k)]));
        let (expected, asked) = written(&in_order, MEMORY_LIMIT);
        assert_eq!(asked, 0);
        assert_eq!(expected.len(), 4 * 55);
        assert_eq!(expected[0].1, b"{\"k\":0,\"pad\":\"\"}");
        assert_eq!(expected[10].1, b"boundary");
        for limit in [MEMORY_LIMIT, 4096, 600, 1] {
            let (got, asked) = written(&scrambled, limit);
            assert_eq!(got, expected, "limit {limit}");
            assert_eq!(asked, u32::from(limit < MEMORY_LIMIT), "limit {limit}");
        }
    }

    #[test]
    fn a_recorder_without_scratch_keeps_waiting_records_in_memory() {
        let mut buffer = Buffer::new(Level::Episodes);
        {
            let ordered = Ordered::with_memory_limit(&mut buffer, 2, 1);
            let mut second = ordered.lane(1);
            second.record(&Topic::digest(), &crate::record::DigestRecord { stage: "b".into(), blake3: "1".into() });
            drop(second);
            let mut first = ordered.lane(0);
            first.record(&Topic::digest(), &crate::record::DigestRecord { stage: "a".into(), blake3: "0".into() });
        }
        let stages: Vec<_> = buffer.records::<crate::record::DigestRecord>(&Topic::digest()).into_iter().map(|d| d.stage).collect();
        assert_eq!(stages, ["a", "b"]);
    }

    #[test]
    fn a_segment_reads_back_exactly_and_a_damaged_one_not_at_all() {
        let events = [
            Event::Push(Message { topic: Topic::policy("left/mirror"), json: b"{}".to_vec() }),
            Event::Boundary,
            Event::Push(Message { topic: Topic::simulation("p4-M2"), json: vec![b'7'; 300] }),
        ];
        let mut bytes = Vec::new();
        events.iter().for_each(|e| e.encode(&mut bytes));
        let back = Event::decode_all(&bytes).expect("reads back");
        assert_eq!(format!("{back:?}"), format!("{events:?}"));
        assert!(Event::decode_all(&bytes[..bytes.len() - 1]).is_none());
        assert!(Event::decode_all(&[2]).is_none());
    }
}
