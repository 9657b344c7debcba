//! The J stage's refinement rounds (`jtables.refine`): pilot searches on the J tables so far, then
//! J episodes along each pilot's deployment for every member of its set ([`refine_cell`]),
//! joined to the tables. Every pilot and every (member, θ cell) is a work unit of the J stage,
//! numbered after the stage's first (estimate) units, round by round. A round reads every unit
//! before it, so no shard of the J stage owns these units: its merge computes them.

use super::stages::{search_cost, search_input, with_spec_weights};
use super::units::{UnitsOf, dearest_first};
use super::{RunOutput, StageContext};
use crate::error::Result;
use crate::learn::{CellRow, JTable};
use crate::model::Model;
use crate::plan::{RefineInput, SearchInput, Tree, refine_cell, search};
use crate::record::{NullRecorder, Recorder, Stage};
use crate::scenario::{Leaf, Names, PolicyId, RefineSpec, TreeId, TreeSpec};

/// The units the refinement adds to the J stage: per round, one pilot per Bayesian-leaf tree and
/// one per (member, θ cell).
pub fn refine_units(refine: Option<&RefineSpec>, names: &Names, members: usize, cells: usize) -> usize {
    refine.map_or(0, |r| r.rounds as usize * (pilot_trees(names, r).len() + members * cells))
}

/// The trees that pilot: those whose leaf reads J, or the ones `pilots` names, in name order.
fn pilot_trees(names: &Names, refine: &RefineSpec) -> Vec<TreeId> {
    let named = |name: &str| refine.pilots.as_ref().is_none_or(|pilots| pilots.iter().any(|p| p == name));
    names.trees().filter(|(_, t)| matches!(t.leaf, Leaf::Bayes) && named(&t.name)).map(|(id, _)| id).collect()
}

/// Refines `tables` (one per `members` entry, in that order) round by round; its units start at
/// `first` of the stage's `total`. Returns the pilots' transitions (the refinement's own are in
/// the tables' counts), `None` for a shard.
pub fn refine_tables<M: Model>(
    cx: &StageContext<'_, M>,
    out: &RunOutput,
    members: &[PolicyId],
    tables: &mut [JTable],
    (first, total): (usize, usize),
    rec: &mut (dyn Recorder + Send),
) -> Result<Option<u64>> {
    let StageContext { model, scenario, theta_grid, progress, units } = *cx;
    let Some(refine) = &scenario.jtables.refine else { return Ok(Some(0)) };
    let (names, policies) = (&out.names, &out.policies);
    let tick = |n: u64| progress.advance(n);
    let trees = pilot_trees(names, refine);
    let cells = theta_grid.cells();
    let table_of = |id: &PolicyId| members.iter().position(|m| m == id).expect("every member of a policy set has a J table");
    let mut transitions = 0;
    let mut next = first;
    let pilot_specs: Vec<TreeSpec> = trees.iter().map(|t| pilot_spec(&names.tree_of(*t).spec, refine)).collect();
    let mut refined = Refined::new(refine.replace_from, tables, cells);
    let pilot_costs: Vec<f64> = trees.iter().zip(&pilot_specs).map(|(t, spec)| search_cost(names.tree_of(*t), spec)).collect();
    for round in 0..refine.rounds {
        progress.stage(&format!("jtable pilots, round {}", round + 1), pilot_specs.iter().map(|s| u64::from(s.simulations)).sum());
        let order = dearest_first(next, &pilot_costs);
        let pilots: Option<Vec<(Tree, u64)>> = units.run(UnitsOf::merge(Stage::Jtable), order, total, rec, |i, _lane| {
            let tree = names.tree_of(trees[i - next]);
            let jtables = tree.set.iter().map(|p| &tables[table_of(p)]).collect();
            let input = SearchInput { spec: &pilot_specs[i - next], ..search_input(cx, tree, jtables, policies, &tick) };
            search(&input, &mut NullRecorder)
        })?;
        progress.finish_stage();
        next += trees.len();
        let Some(pilots) = pilots else { return Ok(None) };
        let pilots: Vec<Tree> = trees
            .iter()
            .zip(pilots)
            .map(|(id, (tree, n))| {
                transitions += n;
                with_spec_weights(tree, &names.tree_of(*id).spec)
            })
            .collect();
        let inputs: Vec<RefineInput<'_, M>> = members
            .iter()
            .map(|id| RefineInput {
                model,
                policy: &policies[id],
                pilots: trees
                    .iter()
                    .zip(&pilots)
                    .filter(|(t, _)| names.tree_of(**t).set.contains(id))
                    .map(|(t, p)| (names.tree_of(*t).name.as_str(), p))
                    .collect(),
                prior: &scenario.theta.prior,
                theta_grid,
                start: scenario.evaluation.start,
                episodes: refine.episodes,
                follow: refine.follow,
                step_cap: scenario.jtables.step_cap,
                common_draws: scenario.jtables.common_draws,
                truncated_cost: scenario.jtables.truncated_cost,
                round,
                seed: scenario.seed,
            })
            .collect();
        progress.stage(&format!("jtable refine, round {}", round + 1), (members.len() * cells) as u64);
        let rows: Option<Vec<CellRow>> =
            units.run(UnitsOf::merge(Stage::Jtable), next..next + members.len() * cells, total, rec, |i, _lane| {
                let j = i - next;
                let row = refine_cell(&inputs[j / cells], j % cells);
                tick(1);
                row
            })?;
        progress.finish_stage();
        next += members.len() * cells;
        let Some(rows) = rows else { return Ok(None) };
        refined.add(tables, &rows);
    }
    Ok(Some(transitions))
}

/// How a round's rows reach the tables. Without `replace_from` each round is joined to the
/// tables as they stand (the mean over every visit). With it the rounds' rows are summed, and
/// after each round a table is its estimate joined to all of them, with the entries the rounds
/// visited `replace_from` times or more set to the rounds' own mean.
struct Refined {
    replace_from: u32,
    cells: usize,
    estimates: Vec<JTable>,
    sums: Vec<Vec<CellRow>>,
}

impl Refined {
    fn new(replace_from: u32, tables: &[JTable], cells: usize) -> Refined {
        if replace_from == 0 {
            return Refined { replace_from, cells, estimates: Vec::new(), sums: Vec::new() };
        }
        let empty = |t: &JTable| vec![(vec![0.0; t.states as usize], vec![0; t.states as usize], 0); cells];
        Refined { replace_from, cells, estimates: tables.to_vec(), sums: tables.iter().map(empty).collect() }
    }

    /// Adds one round's rows (per table, one per θ cell, in the tables' order).
    fn add(&mut self, tables: &mut [JTable], rows: &[CellRow]) {
        let chunks = rows.chunks(self.cells.max(1));
        if self.replace_from == 0 {
            tables.iter_mut().zip(chunks).for_each(|(table, rows)| table.join(rows));
            return;
        }
        for (k, (table, rows)) in tables.iter_mut().zip(chunks).enumerate() {
            for ((sum, visits, transitions), (more_sum, more_visits, more)) in self.sums[k].iter_mut().zip(rows) {
                sum.iter_mut().zip(more_sum).for_each(|(a, b)| *a += b);
                visits.iter_mut().zip(more_visits).for_each(|(a, b)| *a += b);
                *transitions += more;
            }
            *table = self.estimates[k].clone();
            table.join(&self.sums[k]);
            table.replace_where_visited(&self.sums[k], self.replace_from);
        }
    }
}

/// A pilot is its tree's own search, with `pilot_simulations` in place of the tree's budget.
fn pilot_spec(tree: &TreeSpec, refine: &RefineSpec) -> TreeSpec {
    TreeSpec { simulations: refine.pilot_simulations.unwrap_or(tree.simulations), ..tree.clone() }
}
