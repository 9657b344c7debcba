//! The algorithms against ground truth on the two exact domains. The exact solvers here are
//! written from the domains' definitions, independently of `tenon::model`.

// Index loops read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use super::common::{run, scenario};
use tenon::plan::{Action, Obs, ROOT, Tree};

/// Root Q values of a tree: (action, visits, Q).
fn root_q(tree: &Tree) -> Vec<(u32, u32, f64)> {
    tree.all_actions().map(|u| (u.0, tree.edge_n[tree.edge(ROOT, u)], tree.edge_q[tree.edge(ROOT, u)])).collect()
}

// ---------------------------------------------------------------- tiger
// θ ∈ {L, R}; states 0 start, 1 heard-left, 2 heard-right; actions 0 listen, 1 open-left,
// 2 open-right. Listening hears the true side w.p. 0.85 and costs 1; the tiger's door costs
// 100, the other -10; opening ends the episode.

const ACC: f64 = 0.85;

/// (probability, cost, next state or None if terminal) for θ (0 = left) in state s, action u.
fn tiger_outcomes(theta: usize, u: usize) -> Vec<(f64, f64, Option<usize>)> {
    match u {
        0 => {
            let p_left = if theta == 0 { ACC } else { 1.0 - ACC };
            vec![(p_left, 1.0, Some(1)), (1.0 - p_left, 1.0, Some(2))]
        }
        1 => vec![(1.0, if theta == 0 { 100.0 } else { -10.0 }, None)],
        _ => vec![(1.0, if theta == 1 { 100.0 } else { -10.0 }, None)],
    }
}

/// J of a stationary tiger policy, by finite-horizon evaluation to the J tables' step cap.
fn tiger_j(policy: &[u32], theta: usize, cap: u32) -> [f64; 3] {
    let mut j = [0.0; 3];
    for _ in 0..cap {
        let mut next = [0.0; 3];
        for s in 0..3 {
            next[s] = tiger_outcomes(theta, policy[s] as usize).iter().map(|(p, c, n)| p * (c + n.map_or(0.0, |n| j[n]))).sum();
        }
        j = next;
    }
    j
}

/// Exact depth-D Q values at the root: belief b = P(tiger left), leaf = min over M of E_b[J].
fn tiger_q(belief: f64, _s: usize, depth: u32, limit: u32, js: &[[[f64; 3]; 2]]) -> [f64; 3] {
    let mut q = [0.0; 3];
    for (u, qu) in q.iter_mut().enumerate() {
        let mut outcomes: Vec<(Option<usize>, f64, f64, f64)> = Vec::new(); // (next, p, cost·p, p_left_joint)
        for theta in 0..2 {
            let prior = if theta == 0 { belief } else { 1.0 - belief };
            for (p, c, n) in tiger_outcomes(theta, u) {
                let joint = prior * p;
                match outcomes.iter_mut().find(|o| o.0 == n && n.is_some()) {
                    Some(o) => {
                        o.1 += joint;
                        o.2 += joint * c;
                        o.3 += if theta == 0 { joint } else { 0.0 };
                    }
                    None => outcomes.push((n, joint, joint * c, if theta == 0 { joint } else { 0.0 })),
                }
            }
        }
        *qu = outcomes
            .iter()
            .map(|(n, p, pc, pl)| {
                let future = match n {
                    None => 0.0,
                    Some(s2) => p * tiger_v(pl / p, *s2, depth + 1, limit, js),
                };
                pc + future
            })
            .sum();
    }
    q
}

fn tiger_v(belief: f64, s: usize, depth: u32, limit: u32, js: &[[[f64; 3]; 2]]) -> f64 {
    if depth >= limit {
        return js.iter().map(|j| belief * j[0][s] + (1.0 - belief) * j[1][s]).fold(f64::INFINITY, f64::min);
    }
    tiger_q(belief, s, depth, limit, js).into_iter().fold(f64::INFINITY, f64::min)
}

/// At 400,000 simulations (the UCT constant of the scenario, 60), the exploited root action's Q
/// is within 0.15 of the exact depth-3 value (costs span −10…100), and each open-door action —
/// a plain mean of i.i.d. door costs with σ = 55 — within 4 standard errors of its exact value.
#[test]
fn tiger_root_values_match_the_exact_depth_3_values() {
    let mut s = scenario("tiger", Some("ci"));
    s.trees.get_mut("tree-d3").unwrap().simulations = 400_000;
    let out = run(&s);
    let set = &s.policy_sets["M"];
    let js: Vec<[[f64; 3]; 2]> = set.iter().map(|p| [0, 1].map(|t| tiger_j(&out.policy(p).actions, t, s.jtables.step_cap))).collect();
    let exact = tiger_q(0.5, 0, 0, 3, &js);
    let tree = out.tree("tree-d3");
    let got = root_q(tree);
    assert_eq!(tree.greedy(ROOT), Some(Action(0)), "listen first: {got:?}");
    assert!((got[0].2 - exact[0]).abs() < 0.15, "listen: tree {got:?} exact {exact:?}");
    for u in [1, 2] {
        let (_, n, q) = got[u];
        let tolerance = 4.0 * 55.0 / f64::from(n).sqrt();
        assert!((q - exact[u]).abs() < tolerance, "action {u}: tree {q} (n = {n}) exact {} ± {tolerance}", exact[u]);
    }
    // One level down: after hearing the tiger on the left, the best value matches too.
    let heard_left = tree.child(ROOT, Action(0), Obs(1)).expect("listen → heard-left exists");
    let b = 0.5 * ACC / (0.5 * ACC + 0.5 * (1.0 - ACC));
    let exact_v = tiger_v(b, 1, 1, 3, &js);
    let best = tree.greedy(heard_left).unwrap();
    let q = tree.edge_q[tree.edge(heard_left, best)];
    assert!((q - exact_v).abs() < 0.3, "heard-left: tree {q} exact {exact_v}");
}

// ---------------------------------------------------------------- chain
// Cells 0..4 (goal at 4), signal 0 = none or 1 + safe lane; θ ∈ {0, 1, 2} is the safe lane.
// Actions 0..=2 fast lanes, 3 crawl (moves w.p. 0.5), 4 probe (cost 2, shows the lane).

const LEN: usize = 4;
const STATES: usize = LEN * 4;

/// (probability, cost, next state index or None if terminal).
fn chain_outcomes(theta: usize, s: usize, u: usize) -> Vec<(f64, f64, Option<usize>)> {
    let cell = s / 4;
    let advance = |cost: f64| if cell + 1 >= LEN { (1.0, 1.0, None) } else { (1.0, cost, Some((cell + 1) * 4)) };
    match u {
        0..=2 if u == theta => vec![advance(1.0)],
        0..=2 => vec![(1.0, 20.0, None)],
        3 => {
            let (_, c, n) = advance(1.0);
            vec![(0.5, c, n), (0.5, 1.0, Some(cell * 4))]
        }
        _ => vec![(1.0, 2.0, Some(cell * 4 + 1 + theta))],
    }
}

fn chain_j(policy: &[u32], theta: usize, cap: u32) -> Vec<f64> {
    let mut j = vec![0.0; STATES];
    for _ in 0..cap {
        j = (0..STATES)
            .map(|s| chain_outcomes(theta, s, policy[s] as usize).iter().map(|(p, c, n)| p * (c + n.map_or(0.0, |n| j[n]))).sum())
            .collect();
    }
    j
}

/// Exact depth-D Q values with belief `b` over θ and the leaf min over M of E_b[J].
fn chain_q(b: &[f64; 3], s: usize, depth: u32, limit: u32, js: &[Vec<Vec<f64>>]) -> Vec<f64> {
    (0..5)
        .map(|u| {
            // Group outcomes by next state: (next, joint p, Σ p·cost, joint p per θ).
            let mut groups: Vec<(Option<usize>, f64, f64, [f64; 3])> = Vec::new();
            for theta in 0..3 {
                for (p, c, n) in chain_outcomes(theta, s, u) {
                    let joint = b[theta] * p;
                    if joint == 0.0 {
                        continue;
                    }
                    let g = match groups.iter().position(|g| g.0 == n && n.is_some()) {
                        Some(i) => &mut groups[i],
                        None => {
                            groups.push((n, 0.0, 0.0, [0.0; 3]));
                            groups.last_mut().unwrap()
                        }
                    };
                    g.1 += joint;
                    g.2 += joint * c;
                    g.3[theta] += joint;
                }
            }
            groups
                .iter()
                .map(|(n, p, pc, per)| {
                    pc + n.map_or(0.0, |s2| {
                        let post = [per[0] / p, per[1] / p, per[2] / p];
                        p * chain_v(&post, s2, depth + 1, limit, js)
                    })
                })
                .sum()
        })
        .collect()
}

fn chain_v(b: &[f64; 3], s: usize, depth: u32, limit: u32, js: &[Vec<Vec<f64>>]) -> f64 {
    if depth >= limit {
        return js.iter().map(|j| (0..3).map(|t| b[t] * j[t][s]).sum::<f64>()).fold(f64::INFINITY, f64::min);
    }
    chain_q(b, s, depth, limit, js).into_iter().fold(f64::INFINITY, f64::min)
}

/// The Bayes-optimal value from the start: value iteration over (state, set of θ still possible).
/// Observations are deterministic given θ, so the belief is uniform over a subset.
fn chain_bayes_value() -> f64 {
    let mut v = vec![[0.0f64; 8]; STATES];
    for _ in 0..500 {
        let mut next = v.clone();
        for s in 0..STATES {
            for set in 1..8usize {
                let members: Vec<usize> = (0..3).filter(|t| set & (1 << t) != 0).collect();
                let best = (0..5)
                    .map(|u| {
                        members
                            .iter()
                            .map(|t| {
                                chain_outcomes(*t, s, u)
                                    .iter()
                                    .map(|(p, c, n)| {
                                        let known = match u {
                                            0..=2 if u == *t => 1 << t,
                                            4 => 1 << t,
                                            _ => set,
                                        };
                                        p * (c + n.map_or(0.0, |n| v[n][known]))
                                    })
                                    .sum::<f64>()
                            })
                            .sum::<f64>()
                            / members.len() as f64
                    })
                    .fold(f64::INFINITY, f64::min);
                next[s][set] = best;
            }
        }
        v = next;
    }
    v[0][7]
}

/// The tree's best root action matches the exact depth-D optimum in action and value (within
/// 0.1 at the scenario's 400,000 simulations, UCT constant 20), and π^p_D's evaluated cost is below the
/// best robust policy's by more than 4 standard errors and consistent with the Bayes value.
#[test]
fn chain_tree_matches_exact_values_and_beats_the_robust_policy() {
    let s = scenario("chain", None);
    let mut s_ci = scenario("chain", Some("ci"));
    for name in ["tree-d2", "tree-d3"] {
        s_ci.trees.get_mut(name).unwrap().simulations = s.trees[name].simulations;
    }
    let out = run(&s_ci);
    let set = &s_ci.policy_sets["M"];
    let js: Vec<Vec<Vec<f64>>> =
        set.iter().map(|p| (0..3).map(|t| chain_j(&out.policy(p).actions, t, s_ci.jtables.step_cap)).collect()).collect();
    let prior = [1.0 / 3.0; 3];
    for (name, depth) in [("tree-d2", 2), ("tree-d3", 3)] {
        let exact = chain_q(&prior, 0, 0, depth, &js);
        let tree = out.tree(name);
        let best = tree.greedy(ROOT).unwrap();
        let exact_best = (0..5).min_by(|a, b| exact[*a].total_cmp(&exact[*b])).unwrap();
        let q = tree.edge_q[tree.edge(ROOT, best)];
        assert_eq!(best.0 as usize, exact_best, "{name}: tree {:?} exact {exact:?}", root_q(tree));
        assert!((q - exact[exact_best]).abs() < 0.1, "{name}: tree {q} exact {}", exact[exact_best]);
    }
    let bayes = chain_bayes_value();
    assert!((bayes - 6.0).abs() < 1e-9, "probe, then the safe lane: {bayes}");
    let tally = |row: &str| &out.evals.iter().find(|e| e.row == row).unwrap().tally;
    let robust = tally("robust");
    let exact_robust = (0..3).map(|t| js[0][t][0]).sum::<f64>() / 3.0;
    assert!((robust.mean_cost - exact_robust).abs() < 4.0 * robust.cost_se + 1e-9, "robust {} exact {exact_robust}", robust.mean_cost);
    for row in ["tree-d2", "tree-d3"] {
        let planned = tally(row);
        assert!(
            planned.mean_cost + 4.0 * (planned.cost_se + robust.cost_se) < robust.mean_cost,
            "{row} {} vs robust {}",
            planned.mean_cost,
            robust.mean_cost
        );
        assert!(planned.mean_cost >= bayes - 4.0 * planned.cost_se - 1e-9, "{row} cannot beat the Bayes value");
    }
}

/// `fallback = "improper"`: every J entry no episode visited costs truncated_cost + step cap ×
/// step cost, and every visited entry is the same estimate as under `cap` (the fallback is the
/// only difference).
#[test]
fn the_improper_fallback_prices_every_unvisited_entry_as_a_run_cut_at_the_cap() {
    let mut cap = scenario("chain", Some("ci"));
    cap.jtables.truncated_cost = 1000.0;
    let mut improper = cap.clone();
    improper.jtables.fallback = tenon::scenario::Fallback::Improper;
    let (a, b) = (run(&cap), run(&improper));
    let unknown = 1000.0 + f64::from(cap.jtables.step_cap) * cap.costs.step;
    let mut unvisited = 0;
    for (id, ta) in &a.jtables {
        let tb = &b.jtables[id];
        assert_eq!(ta.visits, tb.visits);
        for (k, n) in ta.visits.iter().enumerate() {
            if *n == 0 {
                assert_eq!((ta.value[k], tb.value[k]), (ta.fallback, unknown), "{} entry {k}", ta.policy);
                unvisited += 1;
            } else {
                assert_eq!(ta.value[k], tb.value[k], "{} entry {k}", ta.policy);
            }
        }
    }
    assert!(unvisited > 0, "the chain's J tables leave some entries unvisited");
}

/// `random_prefix`: J episodes from the start that first take up to 3 random actions reach states
/// a fast policy never meets from the start (the lanes a probe shows), and every entry they visit
/// is the policy's exact cost-to-go (a fast policy's outcomes are deterministic: equal to the bit).
#[test]
fn a_random_prefix_visits_more_states_and_keeps_every_visited_value_exact() {
    let mut plain = scenario("chain", Some("ci"));
    plain.jtables.initial = tenon::scenario::Initial::Start;
    plain.jtables.episodes_per_cell = 2000;
    let mut prefixed = plain.clone();
    prefixed.jtables.random_prefix = 3;
    let (a, b) = (run(&plain), run(&prefixed));
    let seen = |visits: &[u32]| visits.iter().filter(|n| **n > 0).count();
    let mut fast = 0;
    for (id, tb) in &b.jtables {
        let ta = &a.jtables[id];
        assert!(
            seen(&tb.visits) > seen(&ta.visits),
            "{}: {} entries seen, {} without the prefix",
            tb.policy,
            seen(&tb.visits),
            seen(&ta.visits)
        );
        if !tb.policy.starts_with("fast-") {
            continue;
        }
        fast += 1;
        for theta in 0..3 {
            let exact = chain_j(&b.policy(&tb.policy).actions, theta, plain.jtables.step_cap);
            for s in 0..STATES {
                if tb.visits[theta * STATES + s] > 0 {
                    assert_eq!(tb.get(theta, s as u32), exact[s], "{} θ {theta} state {s}", tb.policy);
                }
            }
        }
    }
    assert_eq!(fast, 3);
}

/// `fallback_visits`: with a pseudo-visits at the fallback, every visited entry is
/// (n·mean + a·fallback)/(n + a) of the plain table's mean (same episodes, same streams), an
/// unvisited one stays the fallback, and the counts are logged as counted.
#[test]
fn fallback_visits_lean_entries_of_few_visits_toward_the_fallback() {
    let mut plain = scenario("chain", Some("ci"));
    plain.jtables.initial = tenon::scenario::Initial::Start;
    plain.jtables.random_prefix = 3;
    plain.jtables.episodes_per_cell = 2000;
    let mut leaning = plain.clone();
    leaning.jtables.fallback_visits = 0.5;
    let (a, b) = (run(&plain), run(&leaning));
    let (mut few, mut visited) = (0, 0);
    for (id, tb) in &b.jtables {
        let ta = &a.jtables[id];
        assert_eq!(ta.visits, tb.visits, "{}: pseudo-visits change no count", tb.policy);
        for (k, n) in tb.visits.iter().enumerate() {
            if *n == 0 {
                assert_eq!(tb.value[k].to_bits(), tb.fallback.to_bits(), "{} entry {k}", tb.policy);
                continue;
            }
            visited += 1;
            few += usize::from(*n < 10);
            let n = f64::from(*n);
            let want = (n * ta.value[k] + 0.5 * tb.fallback) / (n + 0.5);
            assert!((tb.value[k] - want).abs() <= 1e-9 * want.abs(), "{} entry {k}: {} vs {want}", tb.policy, tb.value[k]);
            assert!(tb.value[k] >= ta.value[k] - 1e-9, "{} entry {k} leans toward the (larger) fallback", tb.policy);
        }
    }
    assert!(few > 0 && visited > few, "entries of few and of many visits: {few} of {visited}");
}
