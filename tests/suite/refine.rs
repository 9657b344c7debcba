//! The J tables' refinement along the trees (`jtables.refine`): its first round's pilots are
//! exactly the trees an unrefined run grows, its episodes join those tables, and the result is the
//! same for any thread count; and the J episodes' common draws (`jtables.common_draws`).

use super::common::{root, run, scenario};
use std::collections::BTreeMap;
use tenon::Scenario;
use tenon::grid::ThetaGrid;
use tenon::learn::{CellRow, JTable};
use tenon::model::{Model, WithModel, with_model};
use tenon::pipeline::RunOutput;
use tenon::plan::{RefineInput, refine_cell};
use tenon::scenario::{Follow, Leaf, RefineSpec};

fn refined(rounds: u32, follow: Follow) -> Scenario {
    let mut s = scenario("chain", Some("ci"));
    s.jtables.refine = Some(RefineSpec { rounds, episodes: 25, follow, pilot_simulations: None, replace_from: 0, pilots: None });
    s
}

/// The unrefined run's J tables with one refinement round along its own trees, joined by hand.
struct ByHand<'a> {
    scenario: &'a Scenario,
    plain: &'a RunOutput,
}

impl WithModel for ByHand<'_> {
    type Output = BTreeMap<String, JTable>;
    fn call<M: Model>(self, model: &M) -> BTreeMap<String, JTable> {
        let (s, plain) = (self.scenario, self.plain);
        let grid = ThetaGrid::of(&s.theta);
        let refine = s.jtables.refine.as_ref().unwrap();
        let pilots = |name: &str| refine.pilots.as_ref().is_none_or(|p| p.iter().any(|n| n == name));
        let bayes: Vec<_> = plain.names.trees().filter(|(_, t)| matches!(t.leaf, Leaf::Bayes) && pilots(&t.name)).collect();
        let mut tables = BTreeMap::new();
        for id in plain.names.in_policy_sets() {
            let input = RefineInput {
                model,
                policy: &plain.policies[&id],
                pilots: bayes.iter().filter(|(_, t)| t.set.contains(&id)).map(|(tree, t)| (t.name.as_str(), &plain.trees[tree])).collect(),
                prior: &s.theta.prior,
                theta_grid: &grid,
                start: s.evaluation.start,
                episodes: refine.episodes,
                follow: refine.follow,
                step_cap: s.jtables.step_cap,
                common_draws: s.jtables.common_draws,
                truncated_cost: s.jtables.truncated_cost,
                round: 0,
                seed: s.seed,
            };
            let rows: Vec<CellRow> = (0..grid.cells()).map(|cell| refine_cell(&input, cell)).collect();
            let mut table = plain.jtables[&id].clone();
            table.join(&rows);
            tables.insert(plain.names.policy_name(id).to_string(), table);
        }
        tables
    }
}

#[test]
fn one_round_joins_episodes_along_the_unrefined_trees_to_the_tables() {
    let plain = run(&scenario("chain", Some("ci")));
    for follow in [Follow::Deployment, Follow::Visits] {
        let s = refined(1, follow);
        let out = run(&s);
        let expected = with_model(&s, ByHand { scenario: &s, plain: &plain });
        for (name, table) in &expected {
            let got = out.jtable(name);
            assert_eq!(got, table, "{name}, {follow:?}: the stage's table is not the unrefined one joined with its trees' episodes");
            let before = plain.jtable(name);
            let added: u64 = got.visits.iter().zip(&before.visits).map(|(a, b)| u64::from(a - b)).sum();
            assert!(added > 0, "{name}, {follow:?}: the refinement added no visit");
        }
        // The trees then grow on the refined tables, so they (and everything after) may differ;
        // the learners' stages cannot.
        assert_eq!(out.digests["learn/robust"], plain.digests["learn/robust"]);
    }
}

/// `pilot_simulations` is the pilots' budget and nothing else: a round's pilots are then the
/// trees an unrefined run grows at that budget, while the deployed trees keep their own.
#[test]
fn pilots_search_with_their_own_budget_and_the_trees_keep_theirs() {
    let budget = 3000;
    let mut small_trees = scenario("chain", Some("ci"));
    for tree in small_trees.trees.values_mut() {
        assert!(tree.simulations > budget, "the ci trees search more than the pilots' budget");
        tree.simulations = budget;
    }
    let plain = run(&small_trees);
    let mut s = refined(1, Follow::Visits);
    s.jtables.refine.as_mut().unwrap().pilot_simulations = Some(budget);
    let out = run(&s);
    let expected = with_model(&s, ByHand { scenario: &s, plain: &plain });
    for (name, table) in &expected {
        assert_eq!(out.jtable(name), table, "{name}: the pilots are not the trees at pilot_simulations");
    }
    let full = scenario("chain", Some("ci"));
    for (id, tree) in &out.trees {
        let name = &out.names.tree_of(*id).name;
        assert_eq!(tree.visits(tenon::plan::ROOT), full.trees[name].simulations, "{name}: a deployed tree keeps its own budget");
    }
    // Left out, the pilots search with the trees' budgets: the scenario of `refined` exactly.
    let mut same = refined(1, Follow::Visits);
    same.jtables.refine.as_mut().unwrap().pilot_simulations = None;
    assert_eq!(same.digest(), refined(1, Follow::Visits).digest());
}

/// `pilots` names the trees whose paths refine: the episodes follow those pilots only, and a
/// member no pilot's set holds keeps its unrefined table. Naming every Bayesian-leaf tree is the
/// default's refinement exactly.
#[test]
fn pilots_restrict_the_refinement_to_the_trees_they_name() {
    let plain = run(&scenario("chain", Some("ci")));
    let mut s = refined(1, Follow::Visits);
    s.jtables.refine.as_mut().unwrap().pilots = Some(vec!["tree-d3".into()]);
    let out = run(&s);
    let expected = with_model(&s, ByHand { scenario: &s, plain: &plain });
    for (name, table) in &expected {
        assert_eq!(out.jtable(name), table, "{name}: the refinement did not follow tree-d3 alone");
    }
    let all = run(&refined(1, Follow::Visits));
    assert_ne!(out.digests["jtable/robust"], all.digests["jtable/robust"], "one pilot of two refines less");
    let mut every = refined(1, Follow::Visits);
    every.jtables.refine.as_mut().unwrap().pilots = Some(vec!["tree-d2".into(), "tree-d3".into()]);
    assert_eq!(run(&every).digests["jtable/robust"], all.digests["jtable/robust"]);
}

#[test]
fn refined_tables_do_not_depend_on_the_thread_count() {
    let s = refined(2, Follow::Visits);
    let digests = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run(&s).digests)
    };
    let one = digests(1);
    assert_eq!(one, digests(2));
    assert_ne!(one["jtable/robust"], run(&scenario("chain", Some("ci"))).digests["jtable/robust"]);
}

/// The peg scenario refines in its base and switches it off in `ci` and `quick` with
/// `rounds = 0`: those profiles must resolve, and hash, as if the table were not there (so
/// their goldens and published digests do not move with the paper profile's refinement).
#[test]
fn zero_rounds_in_a_profile_is_the_scenario_without_refinement() {
    let text = std::fs::read_to_string(super::common::root().join("scenarios/peg_in_hole.toml")).unwrap();
    let load = |text: &str, profile| tenon::load_scenario_str(text, "peg_in_hole.toml", Some(profile)).unwrap();
    let paper = load(&text, "paper");
    assert!(paper.jtables.refine.as_ref().is_some_and(|r| r.rounds > 0), "the paper profile refines");
    let table = text.find("[jtables.refine]").expect("the base sets a refinement");
    let end = table + text[table..].find("\n\n").unwrap();
    let without = format!("{}{}", &text[..table], &text[end + 1..]).replace("jtables.refine.rounds = 0", "");
    for profile in ["ci", "quick"] {
        let off = load(&text, profile);
        assert_eq!(off.jtables.refine, None, "{profile}");
        assert_eq!(off.digest(), load(&without, profile).digest(), "{profile}: zero rounds hashes as no table");
    }
}

/// `jtables.common_draws`: every member's J episodes, and its refinement walks along the pilots,
/// draw from one stream per (θ cell, episode), so two members that act alike get the same table
/// to the bit. With one stream per member (the default) the same two tables differ.
#[test]
fn common_draws_give_members_that_act_alike_the_same_table() {
    let text = std::fs::read_to_string(root().join("scenarios/chain.toml")).unwrap();
    let header = "[fixed_policies.fast-0]\n";
    let actions = text[text.find(header).unwrap() + header.len()..].lines().next().unwrap();
    let set = "M = [\"robust\", \"fast-0\", \"fast-1\", \"fast-2\"]";
    assert!(text.contains(set), "chain.toml's policy set");
    let twin = format!("[fixed_policies.twin-0]\n{actions}\n\n[policy_sets]");
    let text = text.replace("[policy_sets]", &twin).replace(set, "M = [\"robust\", \"fast-0\", \"fast-1\", \"fast-2\", \"twin-0\"]");
    for common in [false, true] {
        let mut s = tenon::load_scenario_str(&text, "chain.toml", Some("ci")).unwrap();
        s.jtables.refine =
            Some(RefineSpec { rounds: 1, episodes: 25, follow: Follow::Visits, pilot_simulations: None, replace_from: 0, pilots: None });
        s.jtables.common_draws = common;
        let out = run(&s);
        let (fast, twin) = (out.jtable("fast-0"), out.jtable("twin-0"));
        let same = fast.value == twin.value && fast.visits == twin.visits && fast.transitions == twin.transitions;
        assert_eq!(
            same,
            common,
            "common_draws = {common}: fast-0 and its twin {} the same J table",
            if same { "got" } else { "did not get" }
        );
    }
    // On, it is part of the scenario's digest (off, it is left out: the ci goldens did not move).
    let plain = scenario("chain", Some("ci"));
    let mut on = plain.clone();
    on.jtables.common_draws = true;
    assert_ne!(on.digest(), plain.digest());
}
