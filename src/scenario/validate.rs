//! Semantic checks that serde cannot make: positive budgets, increasing edges, a θ grid that
//! covers the prior, names that refer to things that exist.

use super::types::*;
use std::collections::BTreeSet;

/// One failed check: the dotted path of the field, what was expected, what was found.
#[derive(Clone, Debug, PartialEq)]
pub struct Invalid {
    pub path: Vec<String>,
    pub expected: String,
    pub found: String,
}

impl Invalid {
    pub fn new(path: Vec<String>, expected: impl Into<String>, found: impl Into<String>) -> Invalid {
        Invalid { path, expected: expected.into(), found: found.into() }
    }

    /// Convenience for a path written as `"a.b.c"`.
    pub fn at(path: &str, expected: impl Into<String>, found: impl Into<String>) -> Invalid {
        Invalid::new(path.split('.').map(String::from).collect(), expected, found)
    }
}

type Check = Result<(), Invalid>;

fn positive(path: &str, value: u32) -> Check {
    if value == 0 {
        return Err(Invalid::at(path, "a positive count", "0"));
    }
    Ok(())
}

/// Upper bounds on the sizes a scenario may ask for: far above any run in the paper's range, low
/// enough that no allocation or loop they imply can exhaust a machine or run for days.
pub mod limits {
    /// Episodes of a learner, a J-table cell or the evaluation; simulations of a tree.
    pub const EPISODES: u32 = 100_000_000;
    /// Transitions of one episode (learning, J tables, evaluation, rollouts).
    pub const STEP_CAP: u32 = 100_000;
    /// Depth of a search tree.
    pub const DEPTH: u32 = 100;
    /// Simulations of a tree that descend before their backups (`trees.<t>.batch`).
    pub const BATCH: u32 = 65_536;
    /// Re-solves and sweeps of certainty equivalence.
    pub const SWEEPS: u32 = 1_000_000;
    /// Discrete states × actions of a model (the Q tables' size: 16 M entries, 128 MB of f64).
    pub const STATE_ACTIONS: u64 = 1 << 24;
}

/// A count from 1 to `max`.
fn count(path: &str, value: u32, max: u32) -> Check {
    positive(path, value)?;
    if value > max {
        return Err(Invalid::at(path, format!("a count from 1 to {max}"), value.to_string()));
    }
    Ok(())
}

/// A count from 0 to `max`, for the keys where 0 switches a feature off.
fn count_or_zero(path: &str, value: u32, max: u32) -> Check {
    if value > max {
        return Err(Invalid::at(path, format!("a count from 0 to {max}"), value.to_string()));
    }
    Ok(())
}

fn probability(path: &str, value: f64) -> Check {
    if !(0.0..=1.0).contains(&value) {
        return Err(Invalid::at(path, "a probability in [0, 1]", value.to_string()));
    }
    Ok(())
}

fn finite(path: &str, value: f64) -> Check {
    if !value.is_finite() {
        return Err(Invalid::at(path, "a finite number", value.to_string()));
    }
    Ok(())
}

/// Edges must be finite and strictly increasing, with at least `min_len` of them.
pub fn increasing(path: &str, edges: &[f64], min_len: usize) -> Check {
    if edges.len() < min_len {
        return Err(Invalid::at(path, format!("at least {min_len} bin edges"), format!("{} edges", edges.len())));
    }
    for (i, pair) in edges.windows(2).enumerate() {
        if !(pair[0].is_finite() && pair[1].is_finite() && pair[0] < pair[1]) {
            return Err(Invalid::at(&format!("{path}.{}", i + 1), format!("an edge greater than {}", pair[0]), pair[1].to_string()));
        }
    }
    Ok(())
}

fn prior(path: &str, prior: &Prior) -> Check {
    match prior {
        Prior::Uniform { low, high } => {
            finite(&format!("{path}.low"), *low)?;
            if !(high.is_finite() && low < high) {
                return Err(Invalid::at(&format!("{path}.high"), format!("a number greater than low = {low}"), high.to_string()));
            }
        }
        Prior::Points { points, weights } => {
            if points.is_empty() {
                return Err(Invalid::at(&format!("{path}.points"), "at least one point", "none"));
            }
            if weights.len() != points.len() {
                return Err(Invalid::at(
                    &format!("{path}.weights"),
                    format!("{} weights, one per point", points.len()),
                    format!("{} weights", weights.len()),
                ));
            }
            for (i, w) in weights.iter().enumerate() {
                if !(w.is_finite() && *w >= 0.0) {
                    return Err(Invalid::at(&format!("{path}.weights.{i}"), "a non-negative weight", w.to_string()));
                }
            }
            if weights.iter().sum::<f64>() <= 0.0 {
                return Err(Invalid::at(&format!("{path}.weights"), "a positive total weight", "0"));
            }
            for (i, p) in points.iter().enumerate() {
                finite(&format!("{path}.points.{i}"), *p)?;
            }
        }
    }
    Ok(())
}

/// The θ grid must cover every value `prior` can produce.
fn covered(path: &str, prior: &Prior, edges: &[f64]) -> Check {
    let (lo, hi) = (edges[0], edges[edges.len() - 1]);
    let outside = match prior {
        Prior::Uniform { low, high } => (*low < lo || *high > hi).then(|| format!("[{low}, {high}]")),
        Prior::Points { points, .. } => points.iter().find(|p| **p < lo || **p >= hi).map(|p| p.to_string()),
    };
    match outside {
        Some(found) => Err(Invalid::at(path, format!("a distribution inside the θ grid [{lo}, {hi})"), found)),
        None => Ok(()),
    }
}

fn known(path: &str, name: &str, what: &str, names: &BTreeSet<&str>) -> Check {
    if !names.contains(name) {
        let list = names.iter().copied().collect::<Vec<_>>().join(", ");
        return Err(Invalid::at(path, format!("the name of a {what} ({list})"), format!("`{name}`")));
    }
    Ok(())
}

/// Every check that needs no model knowledge; the first failure wins.
pub fn validate(s: &Scenario) -> Check {
    let name_ok =
        !s.name.is_empty() && !s.name.starts_with('.') && s.name.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !name_ok {
        return Err(Invalid::at(
            "name",
            "a name of letters, digits, `-`, `_` and `.` (it names the run directory)",
            format!("`{}`", s.name),
        ));
    }
    for (field, value) in [("costs.step", s.costs.step), ("costs.goal", s.costs.goal), ("costs.outside", s.costs.outside)] {
        // Sums of a step cap's worth of costs must stay far from overflow and keep precision.
        if !(value.is_finite() && value.abs() <= 1e12) {
            return Err(Invalid::at(field, "a cost of at most 1e12 in size", value.to_string()));
        }
    }
    prior("theta.prior", &s.theta.prior)?;
    increasing("theta.grid.edges", &s.theta.grid.edges, 2)?;
    covered("theta.prior", &s.theta.prior, &s.theta.grid.edges)?;
    if let Some(grid) = &s.state_grid {
        for (i, axis) in grid.axes.iter().enumerate() {
            let path = format!("state_grid.axes.{i}.edges");
            increasing(&path, &axis.edges, 1)?;
            let n = axis.edges.len();
            if let Some(j) = (0..n).find(|j| axis.mirror && axis.edges[*j] != -axis.edges[n - 1 - *j]) {
                return Err(Invalid::at(
                    &format!("{path}.{j}"),
                    format!("{} (edges of a mirrored axis are symmetric about 0)", -axis.edges[n - 1 - j]),
                    axis.edges[j].to_string(),
                ));
            }
        }
    }
    let mut policies: BTreeSet<&str> = BTreeSet::new();
    for name in s.policy_names() {
        if !policies.insert(name) {
            return Err(Invalid::at(&format!("mirrors.{name}"), "a policy name used once", format!("`{name}` twice")));
        }
    }
    for (name, l) in &s.learners {
        let p = format!("learners.{name}");
        prior(&format!("{p}.belief"), &l.belief)?;
        covered(&format!("{p}.belief"), &l.belief, &s.theta.grid.edges)?;
        count(&format!("{p}.episodes"), l.episodes, limits::EPISODES)?;
        count(&format!("{p}.step_cap"), l.step_cap, limits::STEP_CAP)?;
        probability(&format!("{p}.epsilon.start"), l.epsilon.start)?;
        probability(&format!("{p}.epsilon.end"), l.epsilon.end)?;
        count_or_zero(&format!("{p}.random_prefix"), l.random_prefix, limits::DEPTH)?;
        if let LearnMethod::Ce { resolve_every, max_sweeps, tolerance, .. } = &l.method {
            count(&format!("{p}.method.resolve_every"), *resolve_every, limits::SWEEPS)?;
            count(&format!("{p}.method.max_sweeps"), *max_sweeps, limits::SWEEPS)?;
            if !(tolerance.is_finite() && *tolerance > 0.0) {
                return Err(Invalid::at(&format!("{p}.method.tolerance"), "a positive tolerance", tolerance.to_string()));
            }
        }
        for (end, v) in [("start", l.alpha.start), ("end", l.alpha.end)] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(Invalid::at(&format!("{p}.alpha.{end}"), "a learning rate in (0, 1]", v.to_string()));
            }
        }
    }
    for (name, m) in &s.mirrors {
        known(&format!("mirrors.{name}.of"), &m.of, "policy", &policies)?;
        if s.mirrors.contains_key(&m.of) {
            return Err(Invalid::at(&format!("mirrors.{name}.of"), "a learned or fixed policy", format!("the mirror `{}`", m.of)));
        }
    }
    for (name, members) in &s.policy_sets {
        if members.is_empty() {
            return Err(Invalid::at(&format!("policy_sets.{name}"), "at least one policy", "an empty set"));
        }
        for (i, member) in members.iter().enumerate() {
            known(&format!("policy_sets.{name}.{i}"), member, "policy", &policies)?;
        }
    }
    count("jtables.episodes_per_cell", s.jtables.episodes_per_cell, limits::EPISODES)?;
    finite("jtables.truncated_cost", s.jtables.truncated_cost)?;
    count("jtables.step_cap", s.jtables.step_cap, limits::STEP_CAP)?;
    if s.jtables.random_prefix > limits::DEPTH {
        return Err(Invalid::at(
            "jtables.random_prefix",
            format!("at most {} random actions", limits::DEPTH),
            s.jtables.random_prefix.to_string(),
        ));
    }
    let a = s.jtables.fallback_visits;
    if !(a.is_finite() && a >= 0.0) {
        return Err(Invalid::at("jtables.fallback_visits", "a finite number ≥ 0 of pseudo-visits", a.to_string()));
    }
    if let Some(refine) = &s.jtables.refine {
        // 0 rounds is no refinement: how a profile leaves out the base's (see `load`).
        count_or_zero("jtables.refine.rounds", refine.rounds, limits::DEPTH)?;
        count("jtables.refine.episodes", refine.episodes, limits::EPISODES)?;
        if let Some(n) = refine.pilot_simulations {
            count("jtables.refine.pilot_simulations", n, limits::EPISODES)?;
        }
        if let Some(pilots) = &refine.pilots {
            let bayes: BTreeSet<&str> =
                s.trees.iter().filter(|(_, t)| matches!(t.leaf, LeafSpec::Bayes)).map(|(name, _)| name.as_str()).collect();
            if pilots.is_empty() {
                return Err(Invalid::at("jtables.refine.pilots", "at least one tree (or leave the key out: every tree pilots)", "[]"));
            }
            for (i, name) in pilots.iter().enumerate() {
                let path = format!("jtables.refine.pilots.{i}");
                known(&path, name, "tree with a Bayesian leaf", &bayes)?;
                if pilots[..i].contains(name) {
                    return Err(Invalid::at(&path, "each tree once", format!("`{name}` again")));
                }
            }
        }
        if refine.rounds > 0 && a != 0.0 {
            // A refined entry joins its new visits to the old by value × visits, the plain mean's sum.
            return Err(Invalid::at("jtables.fallback_visits", "0 when jtables.refine is set", a.to_string()));
        }
    }
    let sets: BTreeSet<&str> = s.policy_sets.keys().map(String::as_str).collect();
    for (name, t) in &s.trees {
        let p = format!("trees.{name}");
        known(&format!("{p}.policy_set"), &t.policy_set, "policy set", &sets)?;
        count(&format!("{p}.depth"), t.depth, limits::DEPTH)?;
        count(&format!("{p}.simulations"), t.simulations, limits::EPISODES)?;
        count(&format!("{p}.batch"), t.batch, limits::BATCH)?;
        if !(t.uct_c.is_finite() && t.uct_c >= 0.0) {
            return Err(Invalid::at(&format!("{p}.uct_c"), "a non-negative constant", t.uct_c.to_string()));
        }
        if !(t.dirichlet_e.is_finite() && t.dirichlet_e > 0.0) {
            return Err(Invalid::at(&format!("{p}.dirichlet_e"), "a positive Dirichlet weight", t.dirichlet_e.to_string()));
        }
        if !(t.dirichlet_pooled.is_finite() && t.dirichlet_pooled >= 0.0) {
            return Err(Invalid::at(
                &format!("{p}.dirichlet_pooled"),
                "a pooled prior weight ≥ 0 (0: off)",
                t.dirichlet_pooled.to_string(),
            ));
        }
        if let LeafSpec::Rollout { policy, step_cap } = &t.leaf {
            known(&format!("{p}.leaf.policy"), policy, "policy", &policies)?;
            count(&format!("{p}.leaf.step_cap"), *step_cap, limits::STEP_CAP)?;
        }
    }
    let trees: BTreeSet<&str> = s.trees.keys().map(String::as_str).collect();
    for (name, r) in &s.replanners {
        known(&format!("replanners.{name}.tree"), &r.tree, "tree", &trees)?;
    }
    let mut rows: BTreeSet<&str> = policies.clone();
    for name in s.trees.keys().chain(s.replanners.keys()) {
        if !rows.insert(name) {
            return Err(Invalid::at(&format!("trees.{name}"), "a name not used by a policy", format!("`{name}` twice")));
        }
    }
    let e = &s.evaluation;
    count("evaluation.episodes", e.episodes, limits::EPISODES)?;
    count("evaluation.step_cap", e.step_cap, limits::STEP_CAP)?;
    prior("evaluation.theta", &e.theta)?;
    covered("evaluation.theta", &e.theta, &s.theta.grid.edges)?;
    if e.policies.is_empty() {
        return Err(Invalid::at("evaluation.policies", "at least one row to evaluate", "none"));
    }
    for (i, row) in e.policies.iter().enumerate() {
        known(&format!("evaluation.policies.{i}"), row, "policy, tree or replanner", &rows)?;
        // A row evaluated twice would log two tallies on one topic and one digest for both.
        if e.policies[..i].contains(row) {
            return Err(Invalid::at(&format!("evaluation.policies.{i}"), "each row once", format!("`{row}` again")));
        }
    }
    if let Some(bins) = &e.bins {
        increasing("evaluation.bins", bins, 2)?;
    }
    let evaluated: BTreeSet<&str> = e.policies.iter().map(String::as_str).collect();
    if let Some(f) = &e.figure1 {
        for (i, row) in f.policies.iter().enumerate() {
            known(&format!("evaluation.figure1.policies.{i}"), row, "policy, tree or replanner", &rows)?;
        }
        let (lo, hi) = (s.theta.grid.edges[0], s.theta.grid.edges[s.theta.grid.edges.len() - 1]);
        for (i, t) in f.theta.iter().enumerate() {
            if !(lo..=hi).contains(t) {
                return Err(Invalid::at(
                    &format!("evaluation.figure1.theta.{i}"),
                    format!("a θ inside the θ grid [{lo}, {hi}]"),
                    t.to_string(),
                ));
            }
        }
    }
    for (row, reference) in &e.reference {
        known(&format!("evaluation.reference.{row}"), row, "evaluated row", &evaluated)?;
        let p = format!("evaluation.reference.{row}");
        for (field, pct) in
            [("success_pct", reference.success_pct), ("outside_pct", reference.outside_pct), ("over_pct", reference.over_pct)]
        {
            if !(0.0..=100.0).contains(&pct) {
                return Err(Invalid::at(&format!("{p}.{field}"), "a percentage in [0, 100]", pct.to_string()));
            }
        }
        if reference.mean_steps < 0.0 {
            return Err(Invalid::at(&format!("{p}.mean_steps"), "a non-negative number of steps", reference.mean_steps.to_string()));
        }
        if let Some(c) = &reference.colour
            && !(c.len() == 7 && c.starts_with('#') && c[1..].chars().all(|h| h.is_ascii_hexdigit()))
        {
            return Err(Invalid::at(&format!("evaluation.reference.{row}.colour"), "a colour like \"#d62728\"", format!("`{c}`")));
        }
    }
    Ok(())
}
