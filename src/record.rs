//! What stages tell the log: plain record structs, a [`Recorder`] trait and an in-memory
//! [`Buffer`]. Stages push records; they never read them back, so a recorder cannot steer a
//! result. Parallel work fills one buffer per index and the caller drains them in index order,
//! which keeps the log's order independent of the thread count.

use serde::Serialize;

/// How much a run logs. Never changes a digest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// Stage summaries, policies, J tables, tree nodes, evaluation tallies, digests.
    Summary,
    /// Plus one record per episode and per tree simulation.
    Episodes,
    /// Plus every transition.
    Full,
}

/// A learning or evaluation episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeRecord {
    pub episode: u32,
    pub theta: f64,
    pub steps: u32,
    pub cost: f64,
    pub outcome: String,
    /// For deployed trees and replanners: the policy switched to, and at which step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switched_to: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub switch_step: Option<u32>,
}

/// One transition, in discrete terms plus the continuous state after it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TransitionRecord {
    pub episode: u32,
    pub t: u32,
    pub theta: f64,
    pub s: u32,
    pub action: u32,
    pub next: u32,
    pub cost: f64,
    /// The continuous state after the transition, as JSON.
    pub state: serde_json::Value,
}

/// One tree simulation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimulationRecord {
    pub simulation: u32,
    pub theta: f64,
    pub cell: u32,
    /// (action, outcome) pairs from the root.
    pub path: Vec<[u32; 2]>,
    pub leaf_value: f64,
    pub total: f64,
}

/// Any record, with the channel it belongs on.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Record {
    Episode(EpisodeRecord),
    Transition(TransitionRecord),
    Simulation(SimulationRecord),
    /// Already-shaped JSON for summary channels (policies, J tables, nodes, tallies).
    Json(serde_json::Value),
}

/// Receives records from a stage.
pub trait Recorder {
    /// The most detailed level this recorder keeps.
    fn level(&self) -> Level;
    /// Takes one record for `topic`.
    fn push(&mut self, topic: &str, record: Record);
    /// Whether records of `level` are kept (check before building an expensive record).
    fn wants(&self, level: Level) -> bool {
        level <= self.level()
    }
    /// An episode or iteration boundary: a file-backed recorder flushes here, so a killed
    /// run keeps every finished episode.
    fn boundary(&mut self) {}
}

/// Keeps records in memory, in push order.
#[derive(Debug, Default)]
pub struct Buffer {
    pub level: Option<Level>,
    pub items: Vec<(String, Record)>,
}

impl Buffer {
    /// A buffer that keeps records up to `level` (`None`: keeps nothing).
    pub fn new(level: Option<Level>) -> Buffer {
        Buffer { level, items: Vec::new() }
    }
}

impl Recorder for Buffer {
    fn level(&self) -> Level {
        self.level.unwrap_or(Level::Summary)
    }
    fn push(&mut self, topic: &str, record: Record) {
        if self.level.is_some() {
            self.items.push((topic.to_string(), record));
        }
    }
    fn wants(&self, level: Level) -> bool {
        self.level.is_some_and(|l| level <= l)
    }
}

/// What a lane saw, kept until the lane is at the head of the order.
#[derive(Debug)]
enum Event {
    Push(String, Record),
    Boundary,
}

#[derive(Debug, Default)]
struct LaneState {
    pending: Vec<Event>,
    done: bool,
}

struct OrderedState<'r> {
    rec: &'r mut (dyn Recorder + Send),
    head: usize,
    lanes: Vec<LaneState>,
}

/// Streams the records of parallel work to one recorder in index order while it runs. Lane
/// `i`'s records and boundaries go straight through while every lane before it has finished;
/// until then they wait in memory and are replayed, boundaries included, when it becomes the
/// head. The recorder therefore sees the same calls in the same order for any thread count and
/// any timing (so the file bytes are the same), and a killed run has already written every
/// finished episode of the head lane.
pub struct Ordered<'r> {
    state: std::sync::Mutex<OrderedState<'r>>,
    level: Option<Level>,
}

impl<'r> Ordered<'r> {
    /// `lanes` indices, to be written in order to `rec`.
    pub fn new(rec: &'r mut (dyn Recorder + Send), lanes: usize) -> Ordered<'r> {
        let level = [Level::Full, Level::Episodes, Level::Summary].into_iter().find(|l| rec.wants(*l));
        let lanes = (0..lanes).map(|_| LaneState::default()).collect();
        Ordered { state: std::sync::Mutex::new(OrderedState { rec, head: 0, lanes }), level }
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
            match event {
                Event::Push(topic, record) => st.rec.push(&topic, record),
                Event::Boundary => st.rec.boundary(),
            }
        } else {
            st.lanes[index].pending.push(event);
        }
    }

    fn finish(&self, index: usize) {
        let mut st = self.state();
        st.lanes[index].done = true;
        while st.head < st.lanes.len() && st.lanes[st.head].done {
            st.head += 1;
            let head = st.head;
            if head < st.lanes.len() {
                let pending = std::mem::take(&mut st.lanes[head].pending);
                for event in pending {
                    match event {
                        Event::Push(topic, record) => st.rec.push(&topic, record),
                        Event::Boundary => st.rec.boundary(),
                    }
                }
            }
        }
    }
}

/// One index's view of an [`Ordered`] recorder.
pub struct Lane<'o, 'r> {
    ordered: &'o Ordered<'r>,
    index: usize,
}

impl Recorder for Lane<'_, '_> {
    fn level(&self) -> Level {
        self.ordered.level.unwrap_or(Level::Summary)
    }
    fn wants(&self, level: Level) -> bool {
        self.ordered.level.is_some_and(|l| level <= l)
    }
    fn push(&mut self, topic: &str, record: Record) {
        if self.wants(Level::Summary) {
            self.ordered.event(self.index, Event::Push(topic.to_string(), record));
        }
    }
    fn boundary(&mut self) {
        if self.wants(Level::Summary) {
            self.ordered.event(self.index, Event::Boundary);
        }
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
