//! J tables: J[π][i][s], the expected cost-to-go of stationary policy π from discrete state s
//! when θ lies in cell i.
//!
//! Method: every-visit Monte Carlo per θ cell. For each cell, `episodes_per_cell` episodes draw θ
//! from the prior restricted to the cell and a start from the model's `initial` distribution,
//! take up to `random_prefix` random actions (uncounted), run π to the step cap, and every visit
//! of s adds the cost that followed it. A state never
//! visited under (π, i) gets the scenario's fallback: `cap` (step cap × step cost, the cost of
//! an episode that never ends) or `q` (min_u Q^π(s, u) from the policy's own table, the paper's
//! reconstruction, §2.11). Q^π estimates the cost under the learner's own belief, so it stands in
//! only for cells that belief covers; in the others an unknown entry costs what a run cut at the
//! cap costs (`truncated_cost` + step cap × step cost). Otherwise the tree steers to states J
//! never saw, where a policy learned for θ ∈ [−2, −1] mm claims its ~20 steps for every θ
//! (the first `paper` run, docs/calibration.md). An episode cut at the step cap adds
//! `truncated_cost` to every cost-to-go in it. `fallback_visits` pseudo-visits at the fallback
//! value lean an entry of few visits toward it. The visit count behind every entry is kept and logged.

use super::Prefix;
use super::policy::Policy;
use crate::grid::{self, ThetaGrid};
use crate::model::{Driver, Model, Outcome, Step, simulate};
use crate::rng::Stream;
use crate::scenario::{Fallback, JTableSpec, Prior};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JTable {
    pub policy: String,
    pub cells: u32,
    pub states: u32,
    /// Row-major [cell][state].
    pub value: Vec<f64>,
    pub visits: Vec<u32>,
    /// The cap fallback (per-state fallbacks from Q, when used, are not stored).
    pub fallback: f64,
    pub transitions: u64,
}

impl JTable {
    pub fn get(&self, cell: usize, s: u32) -> f64 {
        self.value[cell * self.states as usize + s as usize]
    }

    /// The J-episode visits behind `get(cell, s)`.
    pub fn visits_at(&self, cell: usize, s: u32) -> u32 {
        self.visits[cell * self.states as usize + s as usize]
    }

    /// Joins more episodes' sums of costs-to-go and visits (one [`CellRow`] per cell, in cell
    /// order) to the table: an entry they visited becomes the mean over its old visits and the
    /// new ones, (value·n + Σ) / (n + m), which is the fallback-free mean since the old value of
    /// a visited entry is its sum / n (scenario checks refuse `fallback_visits` with
    /// `refine`); an entry they did not visit keeps its value, fallback included.
    pub fn join(&mut self, rows: &[CellRow]) {
        let states = self.states as usize;
        for (cell, (sums, visits, transitions)) in rows.iter().enumerate() {
            for s in (0..states).filter(|s| visits[*s] > 0) {
                let i = cell * states + s;
                let (n, m) = (f64::from(self.visits[i]), f64::from(visits[s]));
                let old = if self.visits[i] > 0 { self.value[i] * n } else { 0.0 };
                self.value[i] = (old + sums[s]) / (n + m);
                self.visits[i] += visits[s];
            }
            self.transitions += transitions;
        }
    }

    /// Where `rows` (one [`CellRow`] per cell) hold at least `min` visits of an entry, its value
    /// becomes their mean alone, Σ / m; every other entry, and every visit count, is left as it
    /// is (`jtables.refine.replace_from`).
    pub fn replace_where_visited(&mut self, rows: &[CellRow], min: u32) {
        let states = self.states as usize;
        for (cell, (sums, visits, _)) in rows.iter().enumerate() {
            for s in (0..states).filter(|s| visits[*s] >= min.max(1)) {
                self.value[cell * states + s] = sums[s] / f64::from(visits[s]);
            }
        }
    }

    /// One record per θ cell (`edges` are the θ grid's), as logged.
    pub fn rows(&self, edges: &[f64]) -> Vec<JTableRow> {
        let states = self.states as usize;
        (0..self.cells as usize)
            .map(|cell| {
                let row = cell * states..(cell + 1) * states;
                JTableRow {
                    cell: cell as u32,
                    low: edges[cell],
                    high: edges[cell + 1],
                    value: self.value[row.clone()].to_vec(),
                    visits: self.visits[row].to_vec(),
                }
            })
            .collect()
    }

    /// The table of `policy` its logged rows describe (the cap fallback and the transition count
    /// are not logged: NaN and 0).
    pub fn from_rows(policy: &str, rows: &[JTableRow]) -> Result<JTable, String> {
        let states = rows.first().map_or(0, |r| r.value.len());
        let mut table = JTable {
            policy: policy.to_string(),
            cells: rows.len() as u32,
            states: states as u32,
            value: Vec::new(),
            visits: Vec::new(),
            fallback: f64::NAN,
            transitions: 0,
        };
        for (i, row) in rows.iter().enumerate() {
            if row.cell != i as u32 || row.value.len() != states || row.visits.len() != states {
                return Err(format!(
                    "row {i}: cell {} with {} values and {} visits, expected cell {i} with {states} of each",
                    row.cell,
                    row.value.len(),
                    row.visits.len()
                ));
            }
            table.value.extend(&row.value);
            table.visits.extend(&row.visits);
        }
        Ok(table)
    }
}

/// One θ cell of a J table, as logged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JTableRow {
    pub cell: u32,
    /// The cell's θ range [low, high).
    pub low: f64,
    pub high: f64,
    /// J per discrete state.
    pub value: Vec<f64>,
    /// J-table episodes' visits behind each value (0: a fallback value).
    pub visits: Vec<u32>,
}

/// What a J table is estimated from.
pub struct JTableInput<'a, M: Model> {
    pub model: &'a M,
    pub policy: &'a Policy,
    pub prior: &'a Prior,
    pub theta_grid: &'a ThetaGrid,
    pub spec: &'a JTableSpec,
    /// The scenario's step cost (sets the cap fallback).
    pub step_cost: f64,
    /// Per-state fallback values (min_u Q(s, u)) when the scenario asks for `q` and the policy
    /// has a Q table; `None` uses the cap fallback.
    pub q_fallback: Option<QFallback<'a>>,
    /// Called with 1 after each θ cell.
    pub tick: super::Tick<'a>,
    pub seed: u64,
}

/// min_u Q(s, u) per state, and the θ cells where the learner's belief has mass (where Q is an
/// estimate of the cost at all).
#[derive(Clone, Copy)]
pub struct QFallback<'a> {
    pub values: &'a [f64],
    pub covers: &'a [bool],
}

/// Takes `prefix` uniformly random actions, then follows the policy; keeps (state, cost) of every
/// step after the prefix.
struct Visits<'a> {
    policy: &'a Policy,
    prefix: Prefix,
    visited: Vec<(u32, f64)>,
}

impl<M: Model> Driver<M> for Visits<'_> {
    fn act(&mut self, model: &M, s: u32, _x: &M::State, rng: &mut Stream) -> u32 {
        if self.prefix.take() { rng.below(model.actions().len() as u32) } else { self.policy.act(s) }
    }
    fn after(&mut self, step: &Step<'_, M::State>) {
        if step.t >= self.prefix.length {
            self.visited.push((step.s, step.transition.cost));
        }
    }
}

/// One cell's row of J: (values, visits, transitions). Pure in its inputs; the stream of
/// episode k is (seed, "jtable", policy, cell·2³² + k), or with `common_draws` (seed,
/// "jtable/common", "", cell·2³² + k) for every policy alike.
fn estimate_cell_row<M: Model>(input: &JTableInput<'_, M>, cell: usize, fallback: f64) -> CellRow {
    let JTableInput { model, policy, prior, theta_grid, spec, seed, .. } = *input;
    let states = model.num_states() as usize;
    let mut sum = vec![0.0f64; states];
    let mut visits = vec![0u32; states];
    let mut transitions = 0u64;
    if theta_grid.mass[cell] > 0.0 {
        let mut visits_of = Visits { policy, prefix: Prefix::default(), visited: Vec::with_capacity(spec.step_cap as usize) };
        for k in 0..spec.episodes_per_cell {
            let index = ((cell as u64) << 32) | u64::from(k);
            let mut rng = if spec.common_draws {
                Stream::derive(seed, "jtable/common", "", index)
            } else {
                Stream::derive(seed, "jtable", &policy.name, index)
            };
            let theta = grid::sample_in_cell(prior, theta_grid, cell, &mut rng);
            let start = model.initial(spec.initial, theta, &mut rng);
            visits_of.prefix = Prefix::draw(spec.random_prefix, &mut rng);
            visits_of.visited.clear();
            let ending = simulate(model, theta, start, visits_of.prefix.length + spec.step_cap, &mut rng, &mut visits_of);
            transitions += u64::from(ending.steps);
            let mut to_go = if ending.outcome != Outcome::Running { 0.0 } else { spec.truncated_cost };
            for (s, cost) in visits_of.visited.iter().rev() {
                to_go += cost;
                sum[*s as usize] += to_go;
                visits[*s as usize] += 1;
            }
        }
    }
    let value = sum
        .iter()
        .zip(&visits)
        .enumerate()
        .map(|(state, (s, n))| {
            let unvisited = match input.q_fallback {
                Some(q) if q.covers[cell] => q.values[state],
                Some(_) => spec.truncated_cost + fallback,
                None => fallback,
            };
            with_fallback_visits(*s, *n, unvisited, spec.fallback_visits)
        })
        .collect();
    (value, visits, transitions)
}

/// An entry's value from the sum of its `visits` costs-to-go and `a` pseudo-visits at its
/// fallback: the plain mean when a = 0 (bit for bit: no term is added), the fallback when no
/// episode visited it.
fn with_fallback_visits(sum: f64, visits: u32, unvisited: f64, a: f64) -> f64 {
    match visits {
        0 => unvisited,
        n if a == 0.0 => sum / f64::from(n),
        n => (sum + a * unvisited) / (f64::from(n) + a),
    }
}

/// The value of an entry no J episode visited where no Q table stands in (the table's stored
/// `fallback`): step cap × step cost, plus `truncated_cost` under the `improper` fallback.
pub fn unvisited_value(spec: &JTableSpec, step_cost: f64) -> f64 {
    let cap = f64::from(spec.step_cap) * step_cost;
    match spec.fallback {
        Fallback::Improper => spec.truncated_cost + cap,
        Fallback::Cap | Fallback::Q => cap,
    }
}

/// One θ cell's row of a J table: what [`estimate_cell`] returns, and a work unit's result.
pub type CellRow = (Vec<f64>, Vec<u32>, u64);

/// J for the input's policy on every cell, cells in parallel, merged in cell order.
pub fn estimate_jtable<M: Model>(input: &JTableInput<'_, M>) -> JTable {
    use rayon::prelude::*;
    let rows: Vec<CellRow> = (0..input.theta_grid.cells()).into_par_iter().map(|cell| estimate_cell(input, cell)).collect();
    assemble_jtable(input, rows)
}

/// One cell of the input's J table (pure in its inputs), with a tick of the progress bar.
pub fn estimate_cell<M: Model>(input: &JTableInput<'_, M>, cell: usize) -> CellRow {
    let row = estimate_cell_row(input, cell, unvisited_value(input.spec, input.step_cost));
    (input.tick)(1);
    row
}

/// The J table of the input's policy from its cells' rows, in cell order.
pub fn assemble_jtable<M: Model>(input: &JTableInput<'_, M>, rows: Vec<CellRow>) -> JTable {
    let mut table = JTable {
        policy: input.policy.name.clone(),
        cells: input.theta_grid.cells() as u32,
        states: input.model.num_states(),
        value: Vec::new(),
        visits: Vec::new(),
        fallback: unvisited_value(input.spec, input.step_cost),
        transitions: 0,
    };
    for (value, visits, transitions) in rows {
        table.value.extend(value);
        table.visits.extend(visits);
        table.transitions += transitions;
    }
    if input.spec.borrow_adjacent {
        table.value = borrowed_from_adjacent_cells(&table);
    }
    table
}

/// The table's values with every unvisited entry replaced by the visit-weighted mean of the
/// same state's entries in the cells next to it (cell − 1 and cell + 1), where either has visits.
/// Reads only the table as estimated, so the result does not depend on the order of cells.
fn borrowed_from_adjacent_cells(table: &JTable) -> Vec<f64> {
    let (cells, states) = (table.cells as usize, table.states as usize);
    let mut value = table.value.clone();
    for cell in 0..cells {
        let neighbours = [cell.checked_sub(1), (cell + 1 < cells).then_some(cell + 1)];
        for s in 0..states {
            if table.visits[cell * states + s] > 0 {
                continue;
            }
            let (mut sum, mut n) = (0.0, 0u64);
            for j in neighbours.into_iter().flatten() {
                let visits = table.visits[j * states + s];
                if visits > 0 {
                    sum += f64::from(visits) * table.value[j * states + s];
                    n += u64::from(visits);
                }
            }
            if n > 0 {
                value[cell * states + s] = sum / n as f64;
            }
        }
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joined_visits_make_the_mean_over_old_and_new_and_leave_the_rest() {
        const F: f64 = 1e5;
        // 2 cells × 3 states: (cell 0, s0) has 2 visits at mean 10, (cell 0, s1) none (fallback).
        let mut table = JTable {
            policy: "p".into(),
            cells: 2,
            states: 3,
            value: vec![10.0, F, 4.0, F, F, 7.0],
            visits: vec![2, 0, 1, 0, 0, 3],
            fallback: F,
            transitions: 5,
        };
        let rows: Vec<CellRow> = vec![(vec![50.0, 6.0, 0.0], vec![3, 2, 0], 11), (vec![0.0, 0.0, 3.0], vec![0, 0, 1], 2)];
        table.join(&rows);
        // s0: (2·10 + 50) / 5 = 14; s1: 6 / 2 = 3 (the fallback is not a visit); s2 untouched;
        // cell 1 s2: (3·7 + 3) / 4 = 6.
        assert_eq!(table.value, vec![14.0, 3.0, 4.0, F, F, 6.0]);
        assert_eq!(table.visits, vec![5, 2, 1, 0, 0, 4]);
        assert_eq!(table.transitions, 18);
    }

    #[test]
    fn entries_visited_often_enough_take_the_refinements_own_mean() {
        const F: f64 = 1e5;
        let mut table = JTable {
            policy: "p".into(),
            cells: 1,
            states: 3,
            value: vec![30.0, 20.0, F],
            visits: vec![4, 4, 0],
            fallback: F,
            transitions: 0,
        };
        let rows: Vec<CellRow> = vec![(vec![36.0, 10.0, 9.0], vec![3, 2, 1], 6)];
        table.join(&rows);
        table.replace_where_visited(&rows, 2);
        // s0: 3 visits ≥ 2, so 36 / 3 = 12 (the joined mean was (120 + 36) / 7); s1: 10 / 2 = 5;
        // s2: 1 visit < 2 keeps the joined 9. Visit counts stay the joined ones.
        assert_eq!(table.value, vec![12.0, 5.0, 9.0]);
        assert_eq!(table.visits, vec![7, 6, 1]);
    }

    #[test]
    fn an_unvisited_entry_borrows_the_visit_weighted_mean_of_its_adjacent_cells() {
        // 4 cells × 2 states, row-major [cell][state]; F = 1e5 marks a fallback value.
        const F: f64 = 1e5;
        let table = JTable {
            policy: "p".into(),
            cells: 4,
            states: 2,
            value: vec![10.0, F, F, 30.0, 20.0, F, F, F],
            visits: vec![3, 0, 0, 1, 1, 0, 0, 0],
            fallback: F,
            transitions: 0,
        };
        // s0: cell 1 from cells 0 (3 × 10) and 2 (1 × 20): 50/4 = 12.5; cell 3 from cell 2 alone.
        // s1: cells 0 and 2 from cell 1 (30); cell 3's neighbour, cell 2, has no visits: F stays.
        // Visited entries keep their values, and cell 2's s1 borrows from cell 1's own visits
        // only, not from what cell 0 borrowed.
        assert_eq!(borrowed_from_adjacent_cells(&table), vec![10.0, 30.0, 12.5, 30.0, 20.0, 30.0, 20.0, F]);
    }
}
