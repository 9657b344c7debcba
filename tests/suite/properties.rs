//! Property tests (proptest) for hostile input, issue 13: the scenario loader on arbitrary text
//! and on structure-aware mutations of the shipped scenarios, and the run-file reader on mutated
//! and arbitrary bytes. Every rejection must be a located error naming the file, every accepted
//! input must be within tenon's bounds, nothing may panic or run unbounded. Failing cases are
//! kept in `proptest-regressions/properties.txt` beside this file and replayed first.

use super::common::{root, tenon_bin};
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, FileFailurePersistence, TestCaseError, TestRunner};
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use tenon::log::{MAGIC, RunLog, read_run_bytes};
use tenon::record::Kind;
use tenon::scenario::{LeafSpec, LearnMethod, ModelSpec, limits};
use tenon::{Error, Scenario};
use toml::{Table, Value};

/// Where failing cases are kept (committed), replayed before new cases on every run.
const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/suite/proptest-regressions/properties.txt");

/// Cases per run: `cases`, or `PROPTEST_CASES` when it is set.
fn config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(cases);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(REGRESSIONS))),
        max_shrink_time: 120_000,
        // The run test keeps only edits that load and stay small (≈ 2 % of them); proptest's
        // default of 1,024 rejects let a 20-case run fail by chance (twice on 2026-12-17).
        max_global_rejects: 65_536,
        ..Config::default()
    }
}

/// Runs `test` on `cases` inputs drawn from `strategy`, as `proptest!` would (failures shrunk,
/// persisted and reported), and returns how often each outcome it named occurred, so a test
/// can check that its inputs reach every branch.
fn property<S: Strategy>(cases: u32, strategy: S, test: impl Fn(S::Value) -> Result<String, TestCaseError>) -> BTreeMap<String, u32> {
    let seen = std::sync::Mutex::new(BTreeMap::new());
    let mut runner = TestRunner::new(config(cases));
    let result = runner.run(&strategy, |value| {
        let outcome = test(value)?;
        *seen.lock().unwrap().entry(outcome).or_insert(0) += 1;
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}\n{runner}");
    }
    let seen = seen.into_inner().unwrap();
    println!("outcomes: {seen:?}");
    seen
}

/// Whether the case counts are this file's own (not `PROPTEST_CASES`), so outcome shares hold.
fn default_cases() -> bool {
    std::env::var_os("PROPTEST_CASES").is_none()
}

/// How often `outcome` occurred.
fn times(seen: &BTreeMap<String, u32>, outcome: &str) -> u32 {
    seen.get(outcome).copied().unwrap_or(0)
}

/// The longest one load of a scenario, or one command on a small file, may take.
const LOAD_BOUND: Duration = Duration::from_secs(30);
/// The longest a mutated `ci` run may take (an unmutated one takes well under a second).
const RUN_BOUND: Duration = Duration::from_secs(60);
/// The address space a child process may use (the runs here need a few hundred MB).
const MEMORY_BOUND: &str = "--as=4294967296";

/// A fresh path under the temp directory for this process and `label`.
fn scratch(label: &str) -> PathBuf {
    std::env::temp_dir().join(format!("tenon-properties-{}-{label}", std::process::id()))
}

/// Runs `f` on a thread of its own: its value, or a test failure if it panics or outlasts `bound`.
fn bounded<T: Send + 'static>(what: &str, bound: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)));
    });
    match rx.recv_timeout(bound) {
        Ok(Ok(value)) => value,
        Ok(Err(panic)) => {
            let message = panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
            panic!("{what} panicked: {}", message.unwrap_or_default())
        }
        Err(_) => panic!("{what} took more than {bound:?}"),
    }
}

/// Runs the `tenon` binary under [`MEMORY_BOUND`] and `bound`: (exit code, stderr). A signal (a
/// crash, or the allocator failing at the bound) or the time running out fails the test.
fn tenon_bounded(args: &[&str], bound: Duration) -> (i32, String) {
    // stderr to a file, not a pipe: a child that fills a pipe nobody reads would stall.
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let log = scratch(&format!("stderr-{}", CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)));
    let mut child = Command::new("prlimit")
        .arg(MEMORY_BOUND)
        .arg("--")
        .arg(tenon_bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .expect("prlimit (util-linux) runs the binary under a memory bound");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > bound {
            let _ = child.kill();
            let _ = child.wait();
            panic!("tenon {args:?} took more than {bound:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let err = String::from_utf8_lossy(&std::fs::read(&log).unwrap()).into_owned();
    let _ = std::fs::remove_file(&log);
    let code = status.code().unwrap_or_else(|| panic!("tenon {args:?} ended by a signal ({status:?}): {err}"));
    (code, err)
}

// ---------------------------------------------------------------------------------------------
// Damage to bytes, for scenario texts and run files alike.

/// The top-level records of `bytes` (opcode, length, body) after the magic, as byte ranges, up
/// to the first that does not fit.
fn records(bytes: &[u8]) -> Vec<Range<usize>> {
    let (mut out, mut pos) = (Vec::new(), MAGIC.len());
    while let Some(len) = bytes.get(pos + 1..pos + 9).map(|b| u64::from_le_bytes(b.try_into().unwrap())) {
        let Some(end) = usize::try_from(len).ok().and_then(|l| (pos + 9).checked_add(l)).filter(|e| *e <= bytes.len()) else { break };
        out.push(pos..end);
        pos = end;
    }
    out
}

/// A position in a text or file: anywhere, or within its first 16 KB (a run file's header,
/// metadata and first chunks).
#[derive(Clone, Debug)]
struct Pos {
    early: bool,
    at: Index,
}

impl Pos {
    fn of(&self, len: usize) -> usize {
        self.at.index(if self.early { len.min(16 * 1024) } else { len } + 1).min(len)
    }
}

fn pos() -> impl Strategy<Value = Pos> {
    (any::<bool>(), any::<Index>()).prop_map(|(early, at)| Pos { early, at })
}

/// A byte-level change of a scenario text or a run file.
#[derive(Clone, Debug)]
enum Damage {
    Truncate(Pos),
    Flip(Pos, u8),
    Overwrite(Pos, Vec<u8>),
    Insert(Pos, Vec<u8>),
    Remove(Pos, usize),
    /// `len` bytes from one place copied in at another.
    Splice {
        from: Pos,
        len: usize,
        to: Pos,
    },
    /// A line of TOML (or near-TOML) put at the start of the line at a position.
    Line(Pos, &'static str),
    /// A whole top-level MCAP record (a chunk, the metadata, …) repeated, dropped or moved.
    RepeatRecord(Index),
    DropRecord(Index),
    MoveRecord(Index, Index),
    /// A record's length field set to this.
    Length(Index, u64),
}

/// Damage that knows nothing of the format.
fn byte_damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        3 => pos().prop_map(Damage::Truncate),
        3 => (pos(), 1u8..=255).prop_map(|(p, m)| Damage::Flip(p, m)),
        1 => (pos(), prop::collection::vec(any::<u8>(), 1..64)).prop_map(|(p, b)| Damage::Overwrite(p, b)),
        1 => (pos(), prop::collection::vec(any::<u8>(), 1..32)).prop_map(|(p, b)| Damage::Insert(p, b)),
        1 => (pos(), 1usize..64).prop_map(|(p, n)| Damage::Remove(p, n)),
        1 => (pos(), 1usize..4096, pos()).prop_map(|(from, len, to)| Damage::Splice { from, len, to }),
    ]
}

/// Damage to a scenario text: bytes, or a stray line of TOML.
fn text_damage() -> impl Strategy<Value = Damage> {
    let lines = vec![
        "[model]\n",
        "[profiles.ci]\n",
        "[[trees]]\n",
        "name = \"x\"\n",
        "x = 1\n",
        "= 1\n",
        "\"\n",
        "'''\n",
        "a.b.c = [1, \"x\", {}]\n",
        "[learners.robust]\nepisodes = 0\n",
        "kind = \"chain\"\n",
    ];
    prop_oneof![4 => byte_damage(), 1 => (pos(), prop::sample::select(lines)).prop_map(|(p, l)| Damage::Line(p, l))]
}

/// Damage to a run file: bytes, or whole records and their lengths.
fn file_damage() -> impl Strategy<Value = Damage> {
    let lengths = prop_oneof![Just(0u64), Just(1), Just(8), Just(u64::from(u32::MAX)), Just(u64::MAX - 9), Just(u64::MAX), any::<u64>()];
    prop_oneof![
        10 => byte_damage(),
        1 => any::<Index>().prop_map(Damage::RepeatRecord),
        1 => any::<Index>().prop_map(Damage::DropRecord),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Damage::MoveRecord(a, b)),
        1 => (any::<Index>(), lengths).prop_map(|(i, n)| Damage::Length(i, n)),
    ]
}

/// The top-level record of `bytes` that `i` picks, if there is one.
fn record(bytes: &[u8], i: &Index) -> Option<Range<usize>> {
    let all = records(bytes);
    (!all.is_empty()).then(|| all[i.index(all.len())].clone())
}

fn apply_damage(bytes: &mut Vec<u8>, damage: &Damage) {
    let len = bytes.len();
    match damage {
        Damage::Truncate(p) => bytes.truncate(p.of(len)),
        Damage::Flip(p, mask) => {
            if len > 0 {
                bytes[p.of(len - 1)] ^= mask;
            }
        }
        Damage::Overwrite(p, with) => {
            let at = p.of(len);
            let end = (at + with.len()).min(len);
            bytes.splice(at..end, with[..end - at].iter().copied());
        }
        Damage::Insert(p, extra) => {
            let at = p.of(len);
            bytes.splice(at..at, extra.iter().copied());
        }
        Damage::Remove(p, n) => {
            let at = p.of(len);
            bytes.drain(at..(at + n).min(len));
        }
        Damage::Splice { from, len: n, to } => {
            let at = from.of(len);
            let piece = bytes[at..(at + n).min(len)].to_vec();
            let to = to.of(len);
            bytes.splice(to..to, piece);
        }
        Damage::Line(p, line) => {
            let at = p.of(len);
            let start = bytes[..at].iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
            bytes.splice(start..start, line.bytes());
        }
        Damage::RepeatRecord(i) => {
            if let Some(r) = record(bytes, i) {
                let piece = bytes[r.clone()].to_vec();
                bytes.splice(r.end..r.end, piece);
            }
        }
        Damage::DropRecord(i) => {
            if let Some(r) = record(bytes, i) {
                bytes.drain(r);
            }
        }
        Damage::MoveRecord(a, b) => {
            if let Some(r) = record(bytes, a) {
                let piece: Vec<u8> = bytes.drain(r).collect();
                let to = record(bytes, b).map_or(bytes.len(), |r| r.start);
                bytes.splice(to..to, piece);
            }
        }
        Damage::Length(i, n) => {
            if let Some(r) = record(bytes, i) {
                bytes[r.start + 1..r.start + 9].copy_from_slice(&n.to_le_bytes());
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Scenario files.

const SHIPPED: [&str; 3] = ["tiger", "chain", "peg_in_hole"];

/// The shipped scenarios: (name, text, parsed table).
fn shipped() -> &'static [(&'static str, String, Table)] {
    static SHIPPED_FILES: OnceLock<Vec<(&'static str, String, Table)>> = OnceLock::new();
    SHIPPED_FILES.get_or_init(|| {
        SHIPPED
            .iter()
            .map(|name| {
                let text = std::fs::read_to_string(root().join(format!("scenarios/{name}.toml"))).unwrap();
                let table = toml::from_str(&text).unwrap();
                (*name, text, table)
            })
            .collect()
    })
}

/// One step along a path into a TOML document.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    At(usize),
}

/// Every value below the root of `value` with its path, depth first in key order.
fn values(value: &Value) -> Vec<(Vec<Step>, &Value)> {
    fn walk<'v>(value: &'v Value, path: &mut Vec<Step>, out: &mut Vec<(Vec<Step>, &'v Value)>) {
        let children: Vec<(Step, &Value)> = match value {
            Value::Table(t) => t.iter().map(|(k, v)| (Step::Key(k.clone()), v)).collect(),
            Value::Array(a) => a.iter().enumerate().map(|(i, v)| (Step::At(i), v)).collect(),
            _ => return,
        };
        for (step, child) in children {
            path.push(step);
            out.push((path.clone(), child));
            walk(child, path, out);
            path.pop();
        }
    }
    let mut out = Vec::new();
    walk(value, &mut Vec::new(), &mut out);
    out
}

fn get_mut<'a>(value: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(value, |v, step| match (v, step) {
        (Value::Table(t), Step::Key(k)) => t.get_mut(k),
        (Value::Array(a), Step::At(i)) => a.get_mut(*i),
        _ => None,
    })
}

/// A value to put in place of another.
#[derive(Clone, Debug)]
enum New {
    Int(i64),
    Float(f64),
    Str(String),
    Bool(bool),
    Datetime,
    EmptyArray,
    EmptyTable,
    /// A number times this (an integer stays an integer where it can).
    Scale(f64),
    /// An integer plus this.
    Offset(i64),
}

/// One structural edit of a scenario document; `Index`es pick among its values.
#[derive(Clone, Debug)]
enum Edit {
    Set(Index, New),
    Delete(Index),
    /// A key the scenario does not have, beside the value (or inside it, for a table).
    Unknown(Index, String),
    /// An array element twice, or an array's first element appended.
    Duplicate(Index),
    /// An array or table emptied, a string made empty.
    Empty(Index),
    Swap(Index, Index),
}

fn odd_int() -> impl Strategy<Value = i64> {
    prop_oneof![
        prop::sample::select(vec![
            0,
            -1,
            1,
            2,
            100_000,
            100_001,
            100_000_000,
            100_000_001,
            (1 << 24) / 20,
            i64::from(u32::MAX),
            i64::from(u32::MAX) + 1,
            i64::MAX,
            i64::MIN
        ]),
        -1000i64..1000,
        any::<i64>(),
    ]
}

fn odd_float() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.5,
            2.0,
            1e12,
            1.1e12,
            1e308,
            -1e308,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            1e-300,
            1e-9,
            1e-6,
            0.0015,
            0.0016,
            10.0,
            10.5
        ]),
        -10.0f64..10.0,
        any::<f64>(),
    ]
}

fn odd_string() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "",
            " ",
            "\t",
            "\0",
            "\n",
            "x",
            "-",
            ".",
            "..",
            "../../tmp/x",
            "a/b",
            "θ",
            "tiger",
            "chain",
            "peg_in_hole",
            "points",
            "uniform",
            "bayes",
            "rollout",
            "q",
            "ce",
            "start",
            "train",
            "history",
            "state",
            "cap",
            "M",
            "robust",
            "listen",
            "fast-0",
            "tree-d3",
            "\"",
            "'''",
            "[x]",
            "#d62728",
            "#zzzzzz",
        ])
        .prop_map(String::from),
        "[a-z0-9_.-]{0,12}",
        "\\PC{0,16}",
        Just("a".repeat(10_000)),
    ]
}

fn new_value() -> impl Strategy<Value = New> {
    prop_oneof![
        odd_int().prop_map(New::Int),
        odd_float().prop_map(New::Float),
        odd_string().prop_map(New::Str),
        any::<bool>().prop_map(New::Bool),
        Just(New::Datetime),
        Just(New::EmptyArray),
        Just(New::EmptyTable),
        prop::sample::select(vec![2.0, 0.5, -1.0, 10.0, 1e6, 1e-6, 1.0 + f64::EPSILON]).prop_map(New::Scale),
        (-2i64..=2).prop_map(New::Offset),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => (any::<Index>(), new_value()).prop_map(|(i, v)| Edit::Set(i, v)),
        2 => any::<Index>().prop_map(Edit::Delete),
        1 => (any::<Index>(), prop::sample::select(vec!["zz_unknown", "kind", "name", "episodes", "profiles"]))
            .prop_map(|(i, k)| Edit::Unknown(i, k.to_string())),
        1 => any::<Index>().prop_map(Edit::Duplicate),
        1 => any::<Index>().prop_map(Edit::Empty),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::Swap(a, b)),
    ]
}

fn replacement(old: &Value, new: &New) -> Value {
    match new {
        New::Int(i) => Value::Integer(*i),
        New::Float(x) => Value::Float(*x),
        New::Str(s) => Value::String(s.clone()),
        New::Bool(b) => Value::Boolean(*b),
        New::Datetime => Value::Datetime("1979-05-27T07:32:00Z".parse().unwrap()),
        New::EmptyArray => Value::Array(Vec::new()),
        New::EmptyTable => Value::Table(Table::new()),
        New::Scale(k) => match old {
            Value::Integer(i) if (*i as f64 * k).fract() == 0.0 && (*i as f64 * k).abs() < 9e18 => Value::Integer((*i as f64 * k) as i64),
            Value::Integer(i) => Value::Float(*i as f64 * k),
            Value::Float(x) => Value::Float(x * k),
            _ => Value::Float(*k),
        },
        New::Offset(d) => match old {
            Value::Integer(i) => Value::Integer(i.saturating_add(*d)),
            Value::Float(x) => Value::Float(x + *d as f64),
            _ => Value::Integer(*d),
        },
    }
}

/// Applies `edit` to `doc` (a table); an edit that does not apply to the value it picked
/// changes nothing.
fn apply(doc: &mut Value, edit: &Edit) {
    let all: Vec<Vec<Step>> = values(doc).into_iter().map(|(path, _)| path).collect();
    if all.is_empty() {
        return;
    }
    let pick = |i: &Index| all[i.index(all.len())].clone();
    match edit {
        Edit::Set(i, new) => {
            let path = pick(i);
            let target = get_mut(doc, &path).unwrap();
            *target = replacement(target, new);
        }
        Edit::Delete(i) => {
            let path = pick(i);
            match (get_mut(doc, &path[..path.len() - 1]).unwrap(), &path[path.len() - 1]) {
                (Value::Table(t), Step::Key(k)) => {
                    t.remove(k);
                }
                (Value::Array(a), Step::At(n)) => {
                    a.remove(*n);
                }
                _ => unreachable!("values() follows the document"),
            }
        }
        Edit::Unknown(i, key) => {
            let path = pick(i);
            let value = Value::Integer(1);
            match get_mut(doc, &path).unwrap() {
                Value::Table(t) => {
                    t.insert(key.clone(), value);
                }
                _ => {
                    if let Value::Table(t) = get_mut(doc, &path[..path.len() - 1]).unwrap() {
                        t.insert(key.clone(), value);
                    }
                }
            }
        }
        Edit::Duplicate(i) => {
            let path = pick(i);
            if let Value::Array(a) = get_mut(doc, &path).unwrap() {
                if let Some(first) = a.first().cloned() {
                    a.push(first);
                }
            } else if let (Value::Array(a), Step::At(n)) = (get_mut(doc, &path[..path.len() - 1]).unwrap(), &path[path.len() - 1]) {
                let item = a[*n].clone();
                a.insert(*n, item);
            }
        }
        Edit::Empty(i) => match get_mut(doc, &pick(i)).unwrap() {
            Value::Array(a) => a.clear(),
            Value::Table(t) => t.clear(),
            Value::String(s) => s.clear(),
            _ => {}
        },
        Edit::Swap(a, b) => {
            let (pa, pb) = (pick(a), pick(b));
            // Values inside one another cannot trade places.
            if pa.starts_with(&pb) || pb.starts_with(&pa) {
                return;
            }
            let va = get_mut(doc, &pa).unwrap().clone();
            let vb = std::mem::replace(get_mut(doc, &pb).unwrap(), va);
            *get_mut(doc, &pa).unwrap() = vb;
        }
    }
}

/// Top-level keys a scenario error's field may start with (those of [`Scenario`]).
const SCENARIO_KEYS: [&str; 15] = [
    "name",
    "seed",
    "model",
    "costs",
    "theta",
    "state_grid",
    "learners",
    "fixed_policies",
    "mirrors",
    "policy_sets",
    "jtables",
    "trees",
    "replanners",
    "evaluation",
    "profiles",
];

/// A rejection of scenario `bytes` read from `file` is located: a scenario error naming the
/// file, a line and column inside the text and a field, or the usage error for an unknown
/// profile.
fn assert_located_scenario_error(error: &Error, file: &str, bytes: &[u8]) {
    let message = error.to_string();
    match error {
        Error::Scenario { file: named, line, column, field, expected, found } => {
            assert_eq!(named, file, "{message}");
            assert!(message.starts_with(&format!("{file}:{line}:{column}: field `{field}`: expected ")), "{message}");
            let text = String::from_utf8_lossy(bytes);
            let lines: Vec<&str> = text.split('\n').collect();
            assert!((1..=lines.len()).contains(&(*line as usize)), "line {line} of {} lines: {message}", lines.len());
            let width = lines[*line as usize - 1].chars().count();
            assert!((1..=width + 1).contains(&(*column as usize)), "column {column} of a {width}-character line: {message}");
            assert!(!expected.is_empty() && !found.is_empty(), "{message}");
            // A key may itself hold dots (`"a.b" = 1`): compare whole keys, not split fields.
            let top: BTreeSet<String> = toml::from_str::<Table>(&text).map(|t| t.keys().cloned().collect()).unwrap_or_default();
            let under = |key: &str| field == key || field.starts_with(&format!("{key}."));
            assert!(
                field == "(document)" || SCENARIO_KEYS.iter().any(|k| under(k)) || top.iter().any(|k| under(k)),
                "field `{field}` is neither a scenario key nor one of the file's: {message}"
            );
        }
        Error::Usage(m) => assert!(m.starts_with(&format!("{file}: no profile `")), "{message}"),
        other => panic!("a scenario rejected with a {other:?}, not a located error"),
    }
}

/// The number of states × actions of the scenario's model.
fn state_actions(s: &Scenario) -> u64 {
    let model = tenon::model::describe(s);
    u64::from(model.num_states()) * model.actions().len() as u64
}

/// An accepted scenario keeps every bound of `limits` and `model::check`, has no NaN or
/// infinity, and its resolved TOML loads again to the same digest.
fn assert_within_bounds(s: &Scenario) {
    let count = |what: &str, n: u32, max: u32| assert!((1..=max).contains(&n), "{what} = {n}, outside 1..={max}");
    for (name, l) in &s.learners {
        count(&format!("learners.{name}.episodes"), l.episodes, limits::EPISODES);
        count(&format!("learners.{name}.step_cap"), l.step_cap, limits::STEP_CAP);
        if let LearnMethod::Ce { resolve_every, max_sweeps, .. } = &l.method {
            count("resolve_every", *resolve_every, limits::SWEEPS);
            count("max_sweeps", *max_sweeps, limits::SWEEPS);
        }
    }
    count("jtables.episodes_per_cell", s.jtables.episodes_per_cell, limits::EPISODES);
    count("jtables.step_cap", s.jtables.step_cap, limits::STEP_CAP);
    assert!(s.jtables.random_prefix <= limits::DEPTH, "jtables.random_prefix = {}", s.jtables.random_prefix);
    for (name, t) in &s.trees {
        count(&format!("trees.{name}.depth"), t.depth, limits::DEPTH);
        count(&format!("trees.{name}.simulations"), t.simulations, limits::EPISODES);
        if let LeafSpec::Rollout { step_cap, .. } = &t.leaf {
            count("leaf.step_cap", *step_cap, limits::STEP_CAP);
        }
    }
    count("evaluation.episodes", s.evaluation.episodes, limits::EPISODES);
    count("evaluation.step_cap", s.evaluation.step_cap, limits::STEP_CAP);
    for cost in [s.costs.step, s.costs.goal, s.costs.outside] {
        assert!(cost.abs() <= 1e12, "cost {cost}");
    }
    if let ModelSpec::PegInHole(p) = &s.model {
        let times = (tenon::model::PEG_MIN_DT_S..=0.0015).contains(&p.dt_s) && p.ramp_s <= 1.0 && p.hold_cap_s <= 10.0 && p.hang_s <= 10.0;
        assert!(times && (1..=tenon::model::PEG_SOLVER_ITERATIONS).contains(&p.solver_iterations), "{p:?}");
    }
    assert!(state_actions(s) <= limits::STATE_ACTIONS, "{} states × actions", state_actions(s));
    let resolved = s.to_toml();
    let doc = Value::Table(toml::from_str(&resolved).unwrap());
    for (path, value) in values(&doc) {
        if let Value::Float(x) = value {
            assert!(x.is_finite(), "{x} at {path:?}");
        }
    }
    let again = tenon::load_scenario_str(&resolved, "resolved", None).unwrap_or_else(|e| panic!("the resolved scenario: {e}"));
    assert_eq!(again.digest(), s.digest(), "the resolved scenario loads to the same digest");
}

/// Writes `bytes` as a scenario file and loads it under `profile` the way the CLI does (UTF-8
/// check, parse, profile, validate, model check) within [`LOAD_BOUND`]; checks the outcome and
/// returns the scenario if it was accepted.
fn load_and_check(label: &str, bytes: &[u8], profile: Option<&'static str>) -> Option<Scenario> {
    let path = scratch(&format!("{label}.toml"));
    std::fs::write(&path, bytes).unwrap();
    let file = path.display().to_string();
    let what = format!("loading {file} (profile {profile:?})");
    let result = bounded(&what, LOAD_BOUND, move || {
        let result = tenon::load_scenario(&path, profile);
        let _ = std::fs::remove_file(&path);
        if let Ok(s) = &result {
            assert_within_bounds(s);
        }
        result
    });
    match result {
        Ok(s) => Some(s),
        Err(e) => {
            assert_located_scenario_error(&e, &file, bytes);
            None
        }
    }
}

/// Arbitrary input for the loader: raw bytes, any text, TOML-like lines, or a shipped scenario
/// with byte-level cuts.
#[derive(Clone, Debug)]
enum RawScenario {
    Bytes(Vec<u8>),
    Text(String),
    Tomlish(String),
    Shipped(usize, Vec<Damage>),
}

fn raw_scenario() -> impl Strategy<Value = RawScenario> {
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..512).prop_map(RawScenario::Bytes),
        1 => any::<String>().prop_map(RawScenario::Text),
        2 => "((\\[[a-z_.]{0,12}\\]|[a-z_.\"]{1,12} = (-?[0-9.e]{1,8}|\"[a-z]{0,5}\"|\\[[0-9, .]{0,8}\\]|true|nan|-inf|\\{ ?[a-z]{1,4} = [0-9]{1,3} ?\\}))\n){0,16}"
            .prop_map(RawScenario::Tomlish),
        4 => (0..SHIPPED.len(), prop::collection::vec(text_damage(), 1..=3)).prop_map(|(i, d)| RawScenario::Shipped(i, d)),
    ]
}

fn raw_bytes(raw: &RawScenario) -> Vec<u8> {
    match raw {
        RawScenario::Bytes(b) => b.clone(),
        RawScenario::Text(t) | RawScenario::Tomlish(t) => t.clone().into_bytes(),
        RawScenario::Shipped(i, damage) => {
            let mut bytes = shipped()[*i].1.clone().into_bytes();
            for d in damage {
                apply_damage(&mut bytes, d);
            }
            bytes
        }
    }
}

fn profile() -> impl Strategy<Value = Option<&'static str>> {
    prop::sample::select(vec![Some("ci"), Some("ci"), None, Some("paper"), Some("nope")])
}

/// A shipped scenario with structural edits, serialised, then perhaps cut at byte level.
fn mutated(which: usize, edits: &[Edit], damage: &[Damage]) -> Vec<u8> {
    let mut doc = Value::Table(shipped()[which].2.clone());
    for e in edits {
        apply(&mut doc, e);
    }
    let Value::Table(table) = doc else { unreachable!("edits keep the root a table") };
    let mut bytes = toml::to_string(&table).expect("a TOML table serialises").into_bytes();
    for d in damage {
        apply_damage(&mut bytes, d);
    }
    bytes
}

/// Mostly none, else one or two damages to the edited text.
fn text_damages() -> impl Strategy<Value = Vec<Damage>> {
    prop_oneof![3 => Just(Vec::new()), 1 => prop::collection::vec(text_damage(), 1..=2)]
}

fn accepted_or_refused(scenario: Option<Scenario>) -> Result<String, TestCaseError> {
    Ok(if scenario.is_some() { "accepted" } else { "refused" }.to_string())
}

#[test]
fn the_loader_takes_any_text() {
    let seen = property(2000, (raw_scenario(), profile()), |(raw, profile)| {
        accepted_or_refused(load_and_check("text", &raw_bytes(&raw), profile))
    });
    if default_cases() {
        // Mostly refusals; the edits below are the test of accepted scenarios.
        assert!(times(&seen, "refused") >= 1500, "{seen:?}");
    }
}

#[test]
fn the_loader_takes_any_edit_of_a_shipped_scenario() {
    let strategy = (0..SHIPPED.len(), prop::collection::vec(edit(), 1..=3), text_damages(), profile());
    let seen = property(2000, strategy, |(which, edits, damage, profile)| {
        accepted_or_refused(load_and_check("edit", &mutated(which, &edits, &damage), profile))
    });
    if default_cases() {
        assert!(times(&seen, "refused") >= 1000 && times(&seen, "accepted") >= 40, "{seen:?}");
    }
}

/// Whether `s` asks for at most about twice the work of `base` (its shipped `ci` profile): no
/// count grows past twice its value (or 2), no array past twice its length (or 4); the seed
/// may change freely.
fn modest(s: &Scenario, base: &Scenario) -> bool {
    let doc = |s: &Scenario| Value::Table(toml::from_str(&s.to_toml()).unwrap());
    let (new, old) = (doc(s), doc(base));
    let old = values(&old);
    let before = |p: &[Step]| old.iter().find(|(q, _)| q == p).map(|(_, v)| *v);
    values(&new).into_iter().all(|(path, value)| match (value, before(&path)) {
        (Value::Integer(_), _) if path == [Step::Key("seed".into())] => true,
        (Value::Integer(n), Some(Value::Integer(was))) => *n <= (2 * was).max(2),
        (Value::Integer(n), _) => *n <= 2,
        (Value::Array(a), Some(Value::Array(was))) => a.len() <= (2 * was.len()).max(4),
        (Value::Array(a), _) => a.len() <= 4,
        _ => true,
    })
}

#[test]
fn accepted_edits_of_tiger_and_chain_run_their_ci_profile() {
    let seen = property(20, (0..2usize, prop::collection::vec(edit(), 1..=2)), |(which, edits)| {
        let bytes = mutated(which, &edits, &[]);
        let scenario = load_and_check("run", &bytes, Some("ci"));
        let base = super::common::scenario(SHIPPED[which], Some("ci"));
        prop_assume!(scenario.is_some_and(|s| s.digest() != base.digest() && modest(&s, &base)));
        let (file, out) = (scratch("run.toml"), scratch("run-out"));
        std::fs::write(&file, &bytes).unwrap();
        let (code, err) = tenon_bounded(
            &["run", file.to_str().unwrap(), "--profile", "ci", "--out", out.to_str().unwrap(), "--force", "--log", "off"],
            RUN_BOUND,
        );
        let _ = (std::fs::remove_dir_all(&out), std::fs::remove_file(&file));
        prop_assert!(code == 0 || code == 2, "exit {code}: {err}");
        Ok(format!("{} exit {code}", SHIPPED[which]))
    });
    // (Cases kept in the regressions file run first, on top of these.)
    assert!(seen.values().sum::<u32>() >= config(20).cases, "every case ran: {seen:?}");
}

// ---------------------------------------------------------------------------------------------
// Run files.

/// A small real run file, made once per process: tiger with its `ci` budgets cut to a few dozen
/// episodes and simulations, logged at `full` (every record kind, ~180 KB), and the log it reads
/// as.
fn small_run() -> &'static (Vec<u8>, RunLog) {
    static RUN: OnceLock<(Vec<u8>, RunLog)> = OnceLock::new();
    RUN.get_or_init(|| {
        let mut doc = shipped()[0].2.clone();
        let ci = doc.get_mut("profiles").and_then(|p| p.get_mut("ci")).expect("tiger has a ci profile");
        for (stage, key, value) in [
            ("learners", "robust.episodes", 60),
            ("jtables", "episodes_per_cell", 8),
            ("trees", "tree-d3.simulations", 150),
            ("trees", "tree-d3-pooled.simulations", 60),
            ("trees", "bamcp-d3.simulations", 60),
            ("evaluation", "episodes", 12),
        ] {
            let mut at = ci.get_mut(stage).unwrap();
            for part in key.split('.') {
                at = at.get_mut(part).unwrap();
            }
            *at = Value::Integer(value);
        }
        let dir = scratch("small-run");
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("tiger-small.toml");
        std::fs::write(&file, toml::to_string(&doc).unwrap()).unwrap();
        super::common::run_ci(&file, &dir.join("run"), "full");
        let bytes = std::fs::read(dir.join("run/run.mcap")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let log = read_run_bytes(&bytes, Path::new("small.mcap")).unwrap();
        assert!(log.truncated.is_none() && log.topics().any(|t| t.kind == Kind::Transition), "a complete file at level full");
        (bytes, log)
    })
}

/// Input for the reader: the small run damaged, or bytes of no run at all (plain, after the
/// magic, or after the start of the real file).
#[derive(Clone, Debug)]
enum RawRun {
    Damaged(Vec<Damage>),
    Bytes(Vec<u8>),
    AfterMagic(Vec<u8>),
    AfterPrefix(Pos, Vec<u8>),
}

fn raw_run() -> impl Strategy<Value = RawRun> {
    prop_oneof![
        8 => prop::collection::vec(file_damage(), 1..=3).prop_map(RawRun::Damaged),
        1 => prop::collection::vec(any::<u8>(), 0..2048).prop_map(RawRun::Bytes),
        1 => prop::collection::vec(any::<u8>(), 0..2048).prop_map(RawRun::AfterMagic),
        1 => (pos(), prop::collection::vec(any::<u8>(), 0..256)).prop_map(|(p, b)| RawRun::AfterPrefix(p, b)),
    ]
}

fn run_bytes(raw: &RawRun) -> Vec<u8> {
    let original = &small_run().0;
    match raw {
        RawRun::Damaged(damage) => {
            let mut bytes = original.clone();
            for d in damage {
                apply_damage(&mut bytes, d);
            }
            bytes
        }
        RawRun::Bytes(b) => b.clone(),
        RawRun::AfterMagic(b) => MAGIC.iter().chain(b).copied().collect(),
        RawRun::AfterPrefix(p, b) => original[..p.of(original.len())].iter().chain(b).copied().collect(),
    }
}

/// A refused run file or record is located: a run-file error at a byte offset inside the file,
/// or a usage or scenario error naming the file.
fn assert_located_run_error(error: &Error, file: &str, len: usize) {
    let message = error.to_string();
    match error {
        Error::RunFile { file: named, offset, expected, found } => {
            assert_eq!(named, file, "{message}");
            assert!(*offset <= len as u64, "offset {offset} beyond {len} bytes: {message}");
            assert!(message.starts_with(&format!("{file}: at byte {offset}: expected ")), "{message}");
            assert!(!expected.is_empty() && !found.is_empty(), "{message}");
        }
        Error::Usage(m) => assert!(m.contains(file), "the message names the file: {message}"),
        Error::Scenario { file: named, .. } => assert!(named.contains(file), "the message names the file: {message}"),
        other => panic!("a run file refused with {other:?}, not a located error"),
    }
}

/// Reads `bytes` and calls every accessor on what it accepts, for every name the file lists;
/// every failure must be located. Returns whether the file was refused, partial or complete.
fn read_and_check(bytes: &[u8]) -> &'static str {
    let path = Path::new("mutated/run.mcap");
    let file = path.display().to_string();
    let (original, good) = small_run();
    let log = match read_run_bytes(bytes, path) {
        Ok(log) => log,
        Err(e) => {
            assert_located_run_error(&e, &file, bytes.len());
            return "refused";
        }
    };
    assert_eq!((log.file.as_str(), log.bytes), (file.as_str(), bytes.len() as u64));
    match &log.truncated {
        Some((offset, reason)) => assert!(*offset <= bytes.len() as u64 && !reason.is_empty(), "{offset}: {reason}"),
        // Every byte is under a CRC or is the magic: damage cannot pass as a complete file.
        None if bytes != original.as_slice() => {
            let same = log.sequence.len() == good.sequence.len()
                && log.sequence.iter().zip(&good.sequence).all(|(a, b)| a.topic == b.topic && a.value == b.value);
            assert!(same && log.metadata == good.metadata, "a damaged file read as complete and different");
        }
        None => {}
    }
    let check = |result: Result<(), Error>| {
        if let Err(e) = result {
            assert_located_run_error(&e, &file, bytes.len());
        }
    };
    let _ = (log.digests(), log.incomplete());
    check(log.level().map(drop));
    for name in log.names(Kind::JtableRow) {
        check(log.jtable(name).map(drop));
    }
    for name in log.names(Kind::Tally) {
        check(log.tally(name).map(drop));
    }
    for name in log.names(Kind::Policy) {
        check(log.policy(name).map(drop));
    }
    check(log.scenario().map(|scenario| {
        let states = tenon::model::describe(&scenario).num_states();
        let names: BTreeSet<&str> = scenario.trees.keys().map(String::as_str).chain(log.names(Kind::Node)).collect();
        for name in names {
            check(log.tree(&scenario, states, name).map(drop));
        }
    }));
    if log.truncated.is_some() { "partial" } else { "complete" }
}

#[test]
fn the_reader_takes_any_damage_to_a_run_file() {
    let seen = property(2000, raw_run(), |raw| {
        let bytes = run_bytes(&raw);
        Ok(bounded("reading a damaged run file", LOAD_BOUND, move || read_and_check(&bytes)).to_string())
    });
    if default_cases() {
        assert!(times(&seen, "refused") >= 1000 && times(&seen, "partial") >= 200, "{seen:?}");
    }
}

#[test]
fn commands_on_a_damaged_run_file_exit_with_a_documented_code() {
    // A cut first, so that some files read as partial (`tree` shows them, `replay` exits 4).
    let damage = (pos(), prop::collection::vec(file_damage(), 0..=1));
    let seen = property(12, damage, |(cut, damage)| {
        let bytes = run_bytes(&RawRun::Damaged(std::iter::once(Damage::Truncate(cut)).chain(damage).collect()));
        let file = scratch("damaged.mcap");
        std::fs::write(&file, &bytes).unwrap();
        let mut codes = Vec::new();
        for command in ["tree", "report", "replay"] {
            let (code, err) = tenon_bounded(&[command, file.to_str().unwrap()], LOAD_BOUND);
            prop_assert!([0, 2, 3, 4].contains(&code), "tenon {command}: exit {code}: {err}");
            codes.push(format!("{command} {code}"));
        }
        let _ = std::fs::remove_file(&file);
        Ok(codes.join(", "))
    });
    assert!(seen.values().sum::<u32>() >= config(12).cases, "every case ran: {seen:?}");
}
