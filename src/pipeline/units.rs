//! Work units: a stage's parallel work (learners, J-table cells, trees, blocks of evaluation
//! episodes) split by index, each unit's result and records kept in a unit file as it finishes.
//!
//! One file per unit is what makes a run restartable and shardable without a second code path:
//! a unit found on file is replayed (its records into its lane, its result to the stage) instead
//! of computed, so a resumed run, a merge of shards and an uninterrupted run hand the recorder the
//! same calls in the same order and write the same bytes. A shard computes only the units whose
//! index is its own modulo the shard count, and stops at the end of that stage. Units that read
//! their stage's earlier units (the J tables' refinement rounds) belong to no shard: the stage's
//! merge computes them ([`UnitsOf::merge`]).
//!
//! A unit file: the magic line `TENONUNIT1`, a JSON header line (scenario digest, stage, index,
//! unit count, shard, log level), the unit's records as lane events, the result (postcard), and a
//! 40-byte trailer (header end, events length, result length, the unit's wall seconds, `TENONEND`).
//! It is written to `<index>.unit.part` and renamed when complete, so a unit file is whole.

use crate::error::{Error, Result};
use crate::lanes::{Event, Lane, Ordered};
use crate::record::{Level, Message, Recorder, Stage};
use rayon::prelude::*;
use serde::{Deserialize, Serialize, de::DeserializeOwned};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

const MAGIC: &[u8] = b"TENONUNIT1\n";
const END: &[u8; 8] = b"TENONEND";
const TRAILER: u64 = 40;
/// The `shard` a unit file's header names when the unit is one its stage's merge computes.
const MERGE: &str = "merge";

/// Shard `k` of `n` (`--shard K/N`, K counted from 0): the units whose index is `k` modulo `n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub k: u32,
    pub n: u32,
}

impl Shard {
    /// The whole stage in one process.
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// `K/N` with 0 ≤ K < N.
    pub fn parse(text: &str) -> std::result::Result<Shard, String> {
        let (k, n) = text.split_once('/').ok_or_else(|| format!("expected K/N (e.g. 0/4), found `{text}`"))?;
        let (k, n) = match (k.trim().parse::<u32>(), n.trim().parse::<u32>()) {
            (Ok(k), Ok(n)) => (k, n),
            _ => return Err(format!("expected K/N with whole numbers (e.g. 0/4), found `{text}`")),
        };
        if n == 0 || k >= n {
            return Err(format!("expected K/N with 0 <= K < N (shards are counted from 0), found `{text}`"));
        }
        Ok(Shard { k, n })
    }

    pub fn owns(self, index: usize) -> bool {
        index as u64 % u64::from(self.n) == u64::from(self.k)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// What a unit file says about itself (its JSON header line).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnitHeader {
    pub scenario: String,
    pub stage: String,
    pub index: u64,
    pub units: u64,
    pub shard: String,
    /// The log level its records were kept at (`None`: no log).
    pub level: Option<String>,
}

/// The measured wall seconds of one stage's units: those finished so far, of how many.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UnitTimes {
    /// Units in the stage.
    pub of: usize,
    /// (index, wall seconds) of every finished unit, in index order.
    pub done: Vec<(usize, f64)>,
    /// The first unit the stage's merge computes, not a shard (it and every later unit), if any.
    pub merge_from: Option<usize>,
}

impl UnitTimes {
    /// Adds finished unit `index`; `by_merge` if its stage's merge, not a shard, owns it.
    fn add(&mut self, index: usize, wall_s: f64, by_merge: bool) {
        self.done.push((index, wall_s));
        if by_merge {
            self.merge_from = Some(self.merge_from.map_or(index, |m| m.min(index)));
        }
    }
}

/// The wall seconds of every complete unit file in `dir` (a run's `units/`), by stage: what a
/// running, killed or sharded run has finished so far. A damaged unit file is an error naming it.
pub fn times_on_file(dir: &Path) -> Result<BTreeMap<Stage, UnitTimes>> {
    let mut by_stage = BTreeMap::new();
    for stage in Stage::ALL {
        let mut times = UnitTimes::default();
        for path in unit_files(dir, stage) {
            let unit = UnitFile::open(&path)?;
            times.of = unit.header.units as usize;
            times.add(unit.header.index as usize, unit.wall_s, unit.header.shard == MERGE);
        }
        if !times.done.is_empty() {
            by_stage.insert(stage, times);
        }
    }
    Ok(by_stage)
}

/// Units of a stage and who computes them when the stage is sharded (a [`Stage`] alone: its shards).
#[derive(Clone, Copy, Debug)]
pub struct UnitsOf {
    stage: Stage,
    owner: Owner,
}

impl UnitsOf {
    /// Units that read the results of their stage's earlier units (the J tables' refinement
    /// rounds): no shard owns them, so a shard of the stage leaves them and the stage's merge,
    /// which has every earlier unit, computes the ones not on file.
    pub fn merge(stage: Stage) -> UnitsOf {
        UnitsOf { stage, owner: Owner::Merge }
    }
}

impl From<Stage> for UnitsOf {
    fn from(stage: Stage) -> UnitsOf {
        UnitsOf { stage, owner: Owner::Shards }
    }
}

/// A unit computed or read back: the stage's unit count, the unit's wall seconds, who owns it.
type UnitSeen = (usize, f64, Owner);

/// Who computes a unit when its stage is sharded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Owner {
    /// Shard `index mod N`: the stage's independent units.
    Shards,
    /// The stage's merge, once every shard has finished: units that read the stage's earlier ones.
    Merge,
}

/// How a run treats its stages' units.
pub struct UnitPlan {
    /// `DIR/units`, or `None`: no unit files (in-process runs and tests).
    dir: Option<PathBuf>,
    scenario: String,
    level: Option<Level>,
    /// Compute only this stage's share, keep the units already on file, and stop there.
    shard: Option<(Stage, Shard)>,
    /// False for a merge: every unit must be on file.
    compute: bool,
    /// Stop after this stage (a merge of the stages up to it).
    until: Option<Stage>,
    /// Every unit computed here or read from its file.
    times: Mutex<BTreeMap<(Stage, usize), UnitSeen>>,
    /// Units read back from their files, and units computed, by this process.
    read: AtomicU64,
    computed: AtomicU64,
}

impl UnitPlan {
    /// No unit files: every unit computed, as an in-process run.
    pub fn none() -> UnitPlan {
        UnitPlan {
            dir: None,
            scenario: String::new(),
            level: None,
            shard: None,
            compute: true,
            until: None,
            times: Mutex::default(),
            read: AtomicU64::new(0),
            computed: AtomicU64::new(0),
        }
    }

    /// Units in `dir` (the run directory's `units/`): units found there are replayed, the others
    /// computed and kept (a run, or a resumed run).
    pub fn files(dir: &Path, scenario_digest: &str, level: Option<Level>) -> UnitPlan {
        UnitPlan { dir: Some(dir.to_path_buf()), scenario: scenario_digest.to_string(), level, ..UnitPlan::none() }
    }

    /// This shard's units of `stage` (every earlier stage's units must be on file).
    pub fn shard(self, stage: Stage, shard: Shard) -> UnitPlan {
        UnitPlan { shard: Some((stage, shard)), compute: true, ..self }
    }

    /// Every unit must be on file (a merge).
    pub fn merge_only(self) -> UnitPlan {
        UnitPlan { compute: false, ..self }
    }

    /// The stage this process is a shard of, if it is one.
    pub fn shard_stage(&self) -> Option<Stage> {
        self.shard.map(|(s, _)| s)
    }

    /// (units read back from their files, units computed) so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.read.load(Ordering::Relaxed), self.computed.load(Ordering::Relaxed))
    }

    /// Run no stage after `stage`.
    pub fn until(self, stage: Stage) -> UnitPlan {
        UnitPlan { until: Some(stage), ..self }
    }

    /// Whether the run ends with `stage`, its outputs complete (a merge up to it).
    pub fn ends_with(&self, stage: Stage) -> bool {
        self.until == Some(stage)
    }

    /// The wall seconds of each unit seen, by stage, in index order.
    pub fn times(&self) -> BTreeMap<Stage, UnitTimes> {
        let mut by_stage: BTreeMap<Stage, UnitTimes> = BTreeMap::new();
        for ((stage, i), (of, s, owner)) in self.times.lock().unwrap_or_else(std::sync::PoisonError::into_inner).iter() {
            let stage = by_stage.entry(*stage).or_default();
            stage.of = *of;
            stage.add(*i, *s, *owner == Owner::Merge);
        }
        by_stage
    }

    /// Whether this process is a shard of `stage` (it runs nothing after it).
    pub fn stops_after(&self, stage: Stage) -> bool {
        matches!(self.shard, Some((s, _)) if s == stage)
    }

    /// Runs units `order` of `stage` (of `total` in the stage), each through `compute` or from
    /// its file, their records to `rec` in index order. Each thread that comes free takes the
    /// next unit of the order: a range is index order, [`dearest_first`] hands the longest
    /// searches out before the short ones, so none starts last while the other threads idle (the
    /// refinement's pilots take 0.5–127 s each at paper size). Results and records are in index
    /// order whatever the order, so it changes no byte of output. `None` when this process is a
    /// shard of `stage` (it computed its share and merges nothing). A stage's units are its
    /// shards'; those of [`UnitsOf::merge`] are its merge's.
    pub fn run<U, F>(
        &self,
        units: impl Into<UnitsOf>,
        order: impl Into<UnitOrder>,
        total: usize,
        rec: &mut (dyn Recorder + Send),
        compute: F,
    ) -> Result<Option<Vec<U>>>
    where
        U: Serialize + DeserializeOwned + Send,
        F: Fn(usize, &mut UnitLane<'_, '_>) -> U + Sync,
    {
        let UnitOrder { indices, order } = order.into();
        let UnitsOf { stage, owner } = units.into();
        let shard = match self.shard {
            Some((s, shard)) if s == stage => Some(shard),
            _ => None,
        };
        if owner == Owner::Merge && shard.is_some() {
            return Ok(None);
        }
        let first = indices.start;
        let ordered = Ordered::new(rec, indices.len());
        let one = |i: usize| -> Result<Option<U>> {
            let mut lane = UnitLane { lane: ordered.lane(i - first), file: None };
            if shard.is_some_and(|s| !s.owns(i)) {
                return Ok(None);
            }
            let path = self.dir.as_ref().map(|d| unit_path(d, stage, i));
            if let Some(path) = &path
                && path.exists()
            {
                let unit = UnitFile::open(path)?;
                unit.check(self, stage, i, total, shard)?;
                self.note_time(stage, i, (total, unit.wall_s), owner);
                self.read.fetch_add(1, Ordering::Relaxed);
                if shard.is_some() {
                    return Ok(None); // a shard run again keeps what it finished
                }
                if lane.wants(Level::Summary) {
                    unit.replay(&mut lane)?;
                }
                return unit.result().map(Some);
            }
            // A merge computes only the units no shard owns, and a shard builds only on merged
            // stages.
            if (!self.compute && owner == Owner::Shards) || self.shard.is_some_and(|(s, _)| stage < s) {
                return Err(self.missing(stage, i, total));
            }
            if let Some(path) = &path {
                let written_by = match owner {
                    Owner::Shards => shard.unwrap_or(Shard::ALL).to_string(),
                    Owner::Merge => MERGE.to_string(),
                };
                lane.file = Some(UnitWriter::create(path, &self.header(stage, i, total, written_by))?);
            }
            let clock = Instant::now();
            let result = compute(i, &mut lane);
            let wall_s = clock.elapsed().as_secs_f64();
            self.note_time(stage, i, (total, wall_s), owner);
            self.computed.fetch_add(1, Ordering::Relaxed);
            if let Some(writer) = lane.file.take() {
                writer.finish(&result, wall_s)?;
            }
            Ok((shard.is_none()).then_some(result))
        };
        let mut results: Vec<(usize, Result<Option<U>>)> = order.into_iter().par_bridge().map(|i| (i, one(i))).collect();
        drop(ordered);
        results.sort_unstable_by_key(|(i, _)| *i);
        let mut units = Vec::with_capacity(results.len());
        for (_, result) in results {
            if let Some(unit) = result? {
                units.push(unit);
            }
        }
        Ok((!self.stops_after(stage)).then_some(units))
    }

    fn note_time(&self, stage: Stage, index: usize, (total, wall_s): (usize, f64), owner: Owner) {
        self.times.lock().unwrap_or_else(std::sync::PoisonError::into_inner).insert((stage, index), (total, wall_s, owner));
    }

    fn header(&self, stage: Stage, index: usize, total: usize, shard: String) -> UnitHeader {
        UnitHeader {
            scenario: self.scenario.clone(),
            stage: stage.name().to_string(),
            index: index as u64,
            units: total as u64,
            shard,
            level: self.level.map(|l| l.name().to_string()),
        }
    }

    /// Unit `index` is not on file: which shard should have written it.
    fn missing(&self, stage: Stage, index: usize, total: usize) -> Error {
        let dir = self.dir.as_deref().unwrap_or(Path::new("units"));
        let n = sharding_of(dir, stage);
        let who = match n {
            Some(n) => format!("shard {}/{n} of stage {} has not finished it", index as u64 % u64::from(n), stage.name()),
            None => format!(
                "no unit of stage {} is on file; run its shards (`tenon run … --stage {} --shard K/N`) first",
                stage.name(),
                stage.name()
            ),
        };
        Error::Usage(format!(
            "{}: missing ({} of {total} units of stage {}: {who})",
            unit_path(dir, stage, index).display(),
            index,
            stage.name()
        ))
    }
}

/// The shard count the unit files of `stage` were written with, read from the first a shard wrote.
fn sharding_of(dir: &Path, stage: Stage) -> Option<u32> {
    unit_files(dir, stage).iter().find_map(|path| Shard::parse(&UnitFile::open(path).ok()?.header.shard).ok().map(|s| s.n))
}

/// The units [`UnitPlan::run`] runs, `indices`, in the order threads take them up.
pub struct UnitOrder {
    indices: std::ops::Range<usize>,
    order: Vec<usize>,
}

impl From<std::ops::Range<usize>> for UnitOrder {
    /// Index order.
    fn from(indices: std::ops::Range<usize>) -> UnitOrder {
        UnitOrder { order: indices.clone().collect(), indices }
    }
}

/// Units `first..first + costs.len()` ordered by `costs` (one per unit), the dearest first; equal
/// costs keep index order.
pub fn dearest_first(first: usize, costs: &[f64]) -> UnitOrder {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|a, b| costs[*b].total_cmp(&costs[*a]).then(a.cmp(b)));
    UnitOrder { indices: first..first + costs.len(), order: order.into_iter().map(|k| first + k).collect() }
}

/// The complete unit files of `stage` in `dir`, in index order.
fn unit_files(dir: &Path, stage: Stage) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir.join(stage.name())) else { return Vec::new() };
    let mut names: Vec<PathBuf> =
        entries.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "unit")).collect();
    names.sort();
    names
}

/// Refuses to start shard `shard` of `stage` when units of the stage are on file from another
/// shard count (two shardings of one stage overlap, so some units would be written twice).
pub fn check_sharding(dir: &Path, stage: Stage, shard: Shard) -> Result<()> {
    for path in unit_files(dir, stage) {
        let unit = UnitFile::open(&path)?;
        if unit.header.shard != MERGE && Shard::parse(&unit.header.shard).map(|s| s.n) != Ok(shard.n) {
            return Err(Error::Usage(format!(
                "{}: written by shard {} but this is shard {shard}: the stage is already sharded another way (duplicate units); use N = {} or remove {}",
                path.display(),
                unit.header.shard,
                unit.header.shard.split('/').nth(1).unwrap_or("?"),
                dir.join(stage.name()).display()
            )));
        }
    }
    Ok(())
}

/// `DIR/units/<stage>/<index>.unit`.
pub fn unit_path(dir: &Path, stage: Stage, index: usize) -> PathBuf {
    dir.join(stage.name()).join(format!("{index:05}.unit"))
}

/// A unit's recorder: its lane of the stage's [`Ordered`] recorder, and its unit file while it
/// is computed.
pub struct UnitLane<'o, 'r> {
    lane: Lane<'o, 'r>,
    file: Option<UnitWriter>,
}

impl Recorder for UnitLane<'_, '_> {
    fn wants(&self, level: Level) -> bool {
        self.lane.wants(level)
    }
    fn push(&mut self, message: Message) {
        if let Some(file) = &mut self.file {
            file.event(|out| Event::encode_push(&message, out));
        }
        self.lane.push(message);
    }
    fn boundary(&mut self) {
        if let Some(file) = &mut self.file {
            file.event(|out| Event::Boundary.encode(out));
        }
        self.lane.boundary();
    }
    fn scratch(&mut self) -> Option<std::io::Result<File>> {
        self.lane.scratch()
    }
    fn lost(&mut self, error: Error) {
        self.lane.lost(error);
    }
}

/// A unit file being written: `<index>.unit.part` until [`UnitWriter::finish`].
struct UnitWriter {
    part: PathBuf,
    target: PathBuf,
    out: BufWriter<File>,
    header_end: u64,
    events_len: u64,
    error: Option<std::io::Error>,
    scratch: Vec<u8>,
}

impl UnitWriter {
    fn create(target: &Path, header: &UnitHeader) -> Result<UnitWriter> {
        let parent = target.parent().expect("a unit path has a stage folder");
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        let part = PathBuf::from(format!("{}.part", target.display()));
        // Whatever a killed writer left is redone from the start.
        let file = File::create(&part).map_err(|e| Error::io(&part, e))?;
        let mut out = BufWriter::new(file);
        let mut head = MAGIC.to_vec();
        head.extend(serde_json::to_vec(header).expect("a header serialises"));
        head.push(b'\n');
        out.write_all(&head).map_err(|e| Error::io(&part, e))?;
        Ok(UnitWriter {
            part,
            target: target.to_path_buf(),
            out,
            header_end: head.len() as u64,
            events_len: 0,
            error: None,
            scratch: Vec::new(),
        })
    }

    /// Appends one event, encoded by `encode` (one of [`Event`]'s encoders).
    fn event(&mut self, encode: impl FnOnce(&mut Vec<u8>)) {
        if self.error.is_some() {
            return;
        }
        self.scratch.clear();
        encode(&mut self.scratch);
        self.events_len += self.scratch.len() as u64;
        if let Err(e) = self.out.write_all(&self.scratch) {
            self.error = Some(e);
        }
    }

    fn finish<U: Serialize>(mut self, result: &U, wall_s: f64) -> Result<()> {
        let io = |e| Error::io(&self.part, e);
        if let Some(e) = self.error.take() {
            return Err(io(e));
        }
        let bytes = postcard::to_stdvec(result).expect("postcard cannot fail on plain data");
        let mut trailer = Vec::with_capacity(TRAILER as usize);
        for n in [self.header_end, self.events_len, bytes.len() as u64, wall_s.to_bits()] {
            trailer.extend_from_slice(&n.to_le_bytes());
        }
        trailer.extend_from_slice(END);
        self.out.write_all(&bytes).map_err(io)?;
        self.out.write_all(&trailer).map_err(io)?;
        let file = self.out.into_inner().map_err(|e| Error::io(&self.part, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(&self.part, e))?;
        std::fs::rename(&self.part, &self.target).map_err(|e| Error::io(&self.target, e))
    }
}

/// A complete unit file, its header and trailer read and checked against its size.
pub struct UnitFile {
    path: PathBuf,
    pub header: UnitHeader,
    header_end: u64,
    events_len: u64,
    result_len: u64,
    pub wall_s: f64,
}

impl UnitFile {
    pub fn open(path: &Path) -> Result<UnitFile> {
        let damaged = |offset: u64, expected: &str, found: String| Error::RunFile {
            file: path.display().to_string(),
            offset,
            expected: expected.to_string(),
            found,
        };
        let mut file = File::open(path).map_err(|e| Error::io(path, e))?;
        let size = file.metadata().map_err(|e| Error::io(path, e))?.len();
        let mut magic = vec![0; MAGIC.len()];
        if size < MAGIC.len() as u64 + TRAILER || file.read_exact(&mut magic).is_err() || magic != MAGIC {
            return Err(damaged(0, "a tenon unit file (TENONUNIT1 and a 40-byte trailer)", format!("{size} bytes of something else")));
        }
        let mut trailer = [0u8; TRAILER as usize];
        file.seek(SeekFrom::Start(size - TRAILER)).and_then(|_| file.read_exact(&mut trailer)).map_err(|e| Error::io(path, e))?;
        if &trailer[32..] != END {
            return Err(damaged(
                size - 8,
                "the end marker TENONEND (the unit was cut short)",
                format!("{:?}", String::from_utf8_lossy(&trailer[32..])),
            ));
        }
        let word = |k: usize| u64::from_le_bytes(trailer[k * 8..k * 8 + 8].try_into().expect("8 bytes"));
        let (header_end, events_len, result_len, wall_s) = (word(0), word(1), word(2), f64::from_bits(word(3)));
        if header_end.checked_add(events_len).and_then(|n| n.checked_add(result_len)).and_then(|n| n.checked_add(TRAILER)) != Some(size) {
            return Err(damaged(
                size - TRAILER,
                "a trailer whose lengths add up to the file's size",
                format!("{header_end} + {events_len} + {result_len} + 40 for {size} bytes"),
            ));
        }
        let mut head = vec![0; (header_end as usize).saturating_sub(MAGIC.len())];
        file.seek(SeekFrom::Start(MAGIC.len() as u64)).and_then(|_| file.read_exact(&mut head)).map_err(|e| Error::io(path, e))?;
        let header: UnitHeader = serde_json::from_slice(head.strip_suffix(b"\n").unwrap_or(&head))
            .map_err(|e| damaged(MAGIC.len() as u64, "a JSON unit header line", e.to_string()))?;
        Ok(UnitFile { path: path.to_path_buf(), header, header_end, events_len, result_len, wall_s })
    }

    /// Refuses a unit of another run, stage, index or log level, or one written by a shard of
    /// another sharding than `shard` (two shardings of one stage overlap: a duplicate).
    fn check(&self, plan: &UnitPlan, stage: Stage, index: usize, total: usize, shard: Option<Shard>) -> Result<()> {
        let h = &self.header;
        let refuse = |what: String| Err(Error::Usage(format!("{}: {what}", self.path.display())));
        if h.scenario != plan.scenario {
            return refuse(format!(
                "a unit of another run (scenario digest {}; this run's is {}): remove it or choose another --out",
                h.scenario, plan.scenario
            ));
        }
        if (h.stage.as_str(), h.index, h.units) != (stage.name(), index as u64, total as u64) {
            return refuse(format!(
                "says it is unit {} of {} of stage {}, expected unit {index} of {total} of stage {}",
                h.index,
                h.units,
                h.stage,
                stage.name()
            ));
        }
        let level = plan.level.map(|l| l.name().to_string());
        if h.level != level && plan.shard.is_none_or(|(s, _)| s == stage) {
            return refuse(format!(
                "its records were kept at log level {}, this run's is {}: run it again with the same --log",
                h.level.as_deref().unwrap_or("off"),
                level.as_deref().unwrap_or("off")
            ));
        }
        if let Some(shard) = shard
            && Shard::parse(&h.shard).map(|s| s.n) != Ok(shard.n)
        {
            return refuse(format!(
                "written by shard {} but this is shard {shard}: the stage was sharded twice (duplicate units); use one N",
                h.shard
            ));
        }
        Ok(())
    }

    /// Hands the unit's records to `rec`, in the order it logged them.
    fn replay(&self, rec: &mut (dyn Recorder + Send + '_)) -> Result<()> {
        let mut file = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        file.seek(SeekFrom::Start(self.header_end)).map_err(|e| Error::io(&self.path, e))?;
        let mut events = BufReader::new(file).take(self.events_len);
        loop {
            match Event::read_from(&mut events) {
                Ok(Some(event)) => event.replay(rec),
                Ok(None) => return Ok(()),
                Err(e) => {
                    return Err(Error::RunFile {
                        file: self.path.display().to_string(),
                        offset: self.header_end + self.events_len - events.limit(),
                        expected: "a unit's logged record".into(),
                        found: e.to_string(),
                    });
                }
            }
        }
    }

    /// The unit's result.
    fn result<U: DeserializeOwned>(&self) -> Result<U> {
        let offset = self.header_end + self.events_len;
        let mut bytes = vec![0; self.result_len as usize];
        let mut file = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        file.seek(SeekFrom::Start(offset)).and_then(|_| file.read_exact(&mut bytes)).map_err(|e| Error::io(&self.path, e))?;
        postcard::from_bytes(&bytes).map_err(|e| Error::RunFile {
            file: self.path.display().to_string(),
            offset,
            expected: "the unit's result (postcard)".into(),
            found: e.to_string(),
        })
    }
}

/// A recorder that keeps nothing but asks for records of `level`: a shard's, whose units log at
/// the run's level into their files while the shard itself writes no run file.
pub struct Discard(pub Option<Level>);

impl Recorder for Discard {
    fn wants(&self, level: Level) -> bool {
        self.0.is_some_and(|l| level <= l)
    }
    fn push(&mut self, _message: Message) {}
}

#[cfg(test)]
mod tests {
    use super::dearest_first;

    #[test]
    fn the_dearest_unit_comes_first_and_equal_costs_keep_index_order() {
        let order = dearest_first(48, &[0.5, 43.0, 66.6, 43.0, 127.0]);
        assert_eq!((order.indices, order.order), (48..53, vec![52, 50, 49, 51, 48]));
        assert_eq!(dearest_first(0, &[]).order, Vec::<usize>::new());
    }
}
