//! Peg transitions that never come near the workpiece, remembered exactly.
//!
//! θ only moves the workpiece, and the workpiece's highest point is its top surface, y = 0, for
//! every θ. A transition during which the peg stays more than [`FreeSpace::margin`] above that
//! surface at every physics step never forms a broad-phase pair with any workpiece collider, so
//! no contact, no constraint and nothing else in the world reads θ: its result is the same bits
//! for every θ (`tests/suite/peg.rs` checks this against fresh physics over a θ grid). Such a
//! transition is a pure function of (peg pose, hand pose, action) alone, and is kept under those
//! bits. Every episode and tree simulation starts at s0, hanging above the surface, so the
//! first transitions of nearly all of them are found here; they are also the dearest ones, since
//! a free peg swings before it settles.
//!
//! The memo changes no result: a hit returns exactly what the physics would have computed, so
//! which thread filled an entry first, and which entries a full memo turned away, do not matter.

use super::ExactKey;
use super::peg_in_hole::PegState;
use std::collections::BTreeMap;
use std::sync::RwLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// Entries at most (each ≈ 200 bytes: a bound of ≈ 26 MB); later free transitions are computed
/// as usual.
const CAPACITY: usize = 1 << 17;

pub struct FreeSpace {
    /// Clearance above y = 0 (metres) that keeps every broad-phase AABB of the peg apart from
    /// every workpiece AABB: each is loosened by half the prediction distance and kept inside a
    /// change-detection box of at most 0.25 length units, so 2 × 0.25 + 0.02 length units, and
    /// some room for one step's motion.
    margin: f64,
    entries: RwLock<BTreeMap<ExactKey, PegState>>,
    hits: AtomicU64,
}

impl FreeSpace {
    pub fn new(length_unit_m: f64) -> FreeSpace {
        FreeSpace { margin: 0.6 * length_unit_m, entries: RwLock::new(BTreeMap::new()), hits: AtomicU64::new(0) }
    }

    /// Whether the peg with these corners is clear of the workpiece for every θ.
    pub fn is_clear(&self, corners: &[[f64; 2]; 4]) -> bool {
        corners.iter().all(|[_, y]| *y > self.margin)
    }

    /// The exact bits of (peg pose, hand pose, action): all a transition reads from its state.
    pub fn key(x: &PegState, action: u32) -> ExactKey {
        let [a, b, c] = x.peg.map(f64::to_bits);
        let [d, e, f] = x.hand.map(f64::to_bits);
        [a, b, c, d, e, f, u64::from(action)]
    }

    /// The remembered result of a free transition, if there is one.
    pub fn get(&self, key: &ExactKey) -> Option<PegState> {
        let found = self.entries.read().expect("the memo lock is never poisoned").get(key).cloned();
        if found.is_some() {
            self.hits.fetch_add(1, Ordering::Relaxed);
        }
        found
    }

    /// Remembers the result of a transition that stayed clear throughout.
    pub fn insert(&self, key: ExactKey, next: &PegState) {
        let mut entries = self.entries.write().expect("the memo lock is never poisoned");
        if entries.len() < CAPACITY {
            entries.entry(key).or_insert_with(|| next.clone());
        }
    }

    /// Transitions answered from the memo so far.
    pub fn hits(&self) -> u64 {
        self.hits.load(Ordering::Relaxed)
    }
}
