//! The best any depth-D tree over a policy set could do on the peg (issue 10, targets 6 and 7).
//! A Bayesian-leaf tree takes D actions, each chosen from the discrete history so far, and then
//! hands over to one member of its set. The peg draws no noise, so for θ on a grid of points
//! (the centres of Figure 2's 0.1 mm bins, equally likely) every action prefix leads each θ along
//! one path, and two bounds can be computed exactly with the run's own learned policies:
//!
//! - θ known: per θ, the best of the 6^D prefixes followed by the best member;
//! - θ unknown (the tree's own problem): the Bayes-optimal depth-D plan over discrete histories
//!   on that prior — at each history the action, and at each leaf the member, with the fewest
//!   expected steps, an episode the step cap or S ends counting the scenario's outside cost.
//!
//! No depth-D tree over the set, whatever its search or J tables, beats the second on this
//! prior; the gap from it to the tree's realised row is the planner's, not the members'.
//!
//!   cargo run --release --example prefix_bound -- <run dir> [set] [depth]     (default M2, 4)

use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;
use tenon::learn::{Policy, rollout};
use tenon::model::{Describe, Model, Outcome, PegInHole, PegState, observe};
use tenon::rng::Stream;
use tenon::scenario::Initial;

/// One θ's view of the depth-D action tree: for each prefix (actions in base 6, first action
/// most significant), the observations along it and either where it ended early or every
/// member's rest in steps (`None`: no GOAL within the cap).
struct Paths {
    leaves: Vec<Leaf>,
}

struct Leaf {
    observed: Vec<u32>,
    /// GOAL (Some(steps)) or OUT (None) before depth D.
    ended: Option<Option<u32>>,
    rests: Vec<Option<u32>>,
}

fn paths(m: &PegInHole, members: &[Policy], theta: f64, depth: u32, cap: u32) -> Paths {
    let actions = m.actions().len() as u32;
    let mut rng = Stream::derive(0, "prefix_bound", "rest", 0);
    let x0 = m.initial(Initial::Start, theta, &mut Stream::derive(0, "prefix_bound", "s0", 0));
    let mut leaves = Vec::new();
    for code in 0..actions.pow(depth) {
        let (mut x, mut observed, mut ended) = (x0.clone(), Vec::new(), None);
        for d in 0..depth {
            let action = code / actions.pow(depth - 1 - d) % actions;
            let t = m.step(theta, &x, action, &mut rng);
            observed.push(observe(m, &t));
            match t.outcome {
                Outcome::Running => x = t.next,
                Outcome::Goal => ended = Some(Some(d + 1)),
                Outcome::Outside => ended = Some(None),
            }
            if ended.is_some() {
                break;
            }
        }
        let rests = match ended {
            Some(_) => Vec::new(),
            None => members.iter().map(|p| rest(m, p, theta, &x, cap - depth, &mut rng)).collect(),
        };
        leaves.push(Leaf { observed, ended, rests });
    }
    Paths { leaves }
}

fn rest(m: &PegInHole, policy: &Policy, theta: f64, x: &PegState, cap: u32, rng: &mut Stream) -> Option<u32> {
    let end = rollout(m, policy, theta, x, cap, rng);
    (end.outcome == Outcome::Goal).then_some(end.steps)
}

/// Cost of a finished episode for the plan's objective: steps, or the outside cost on failure.
fn cost(steps: Option<u32>, fail: f64) -> f64 {
    steps.map_or(fail, f64::from)
}

/// The Bayes-optimal plan's expected cost (summed over `thetas`) from the history node that
/// `thetas` share after `prefix` (its first `d` actions), and each θ's outcome under it.
fn plan(all: &[Paths], thetas: &[usize], prefix: u32, d: u32, depth: u32, fail: f64, out: &mut [Option<u32>]) -> f64 {
    let actions = 6u32;
    if d == depth {
        let leaf = |k: usize| &all[k].leaves[prefix as usize];
        let members = leaf(thetas[0]).rests.len();
        let total = |j: usize| thetas.iter().map(|&k| cost(leaf(k).rests[j].map(|r| depth + r), fail)).sum::<f64>();
        let best = (0..members).min_by(|a, b| total(*a).total_cmp(&total(*b))).unwrap();
        for &k in thetas {
            out[k] = leaf(k).rests[best].map(|r| depth + r);
        }
        return total(best);
    }
    let mut best: Option<(f64, Vec<Option<u32>>)> = None;
    for a in 0..actions {
        let child = prefix + a * actions.pow(depth - 1 - d);
        // Split by what step d shows; a θ whose prefix ended here is finished.
        let mut groups: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        let mut here = 0.0;
        let mut outcome = out.to_vec();
        for &k in thetas {
            let leaf = &all[k].leaves[child as usize];
            match leaf.ended {
                Some(end) if leaf.observed.len() as u32 == d + 1 => {
                    here += cost(end, fail);
                    outcome[k] = end;
                }
                _ => groups.entry(leaf.observed[d as usize]).or_default().push(k),
            }
        }
        for group in groups.values() {
            here += plan(all, group, child, d + 1, depth, fail, &mut outcome);
        }
        if best.as_ref().is_none_or(|(c, _)| here < *c) {
            best = Some((here, outcome));
        }
    }
    let (c, outcome) = best.unwrap();
    for &k in thetas {
        out[k] = outcome[k];
    }
    c
}

fn summary(label: &str, steps: &[Option<u32>]) {
    let ok: Vec<u32> = steps.iter().flatten().copied().collect();
    println!(
        "{label}: {} of {} θ succeed, mean steps {:.2}",
        ok.len(),
        steps.len(),
        f64::from(ok.iter().sum::<u32>()) / ok.len().max(1) as f64
    );
}

fn main() -> tenon::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().map_or("runs/peg_in_hole-paper-20180625", String::as_str));
    let set = args.get(1).map_or("M2", String::as_str);
    let depth: u32 = match args.get(2) {
        None => 4,
        Some(d) => d.parse().map_err(|_| tenon::Error::Usage(format!("depth: expected a whole number, found {d:?}")))?,
    };
    let log = tenon::log::read_run(&dir.join("run.mcap"))?;
    let s = log.scenario()?;
    let Some(m) = PegInHole::of(&s) else {
        return Err(tenon::Error::Usage(format!("{}: expected a peg-in-hole run", dir.display())));
    };
    let Some(set_members) = s.policy_sets.get(set) else {
        let known: Vec<&str> = s.policy_sets.keys().map(String::as_str).collect();
        return Err(tenon::Error::Usage(format!("set {set:?}: expected one of the run's policy sets ({})", known.join(", "))));
    };
    let members: Vec<Policy> = set_members.iter().map(|n| log.policy(n)).collect::<tenon::Result<_>>()?;
    let (cap, fail) = (s.evaluation.step_cap, s.costs.outside);
    let thetas: Vec<f64> = (0..40).map(|k| -0.00195 + 1e-4 * f64::from(k)).collect();
    let all: Vec<Paths> = thetas.par_iter().map(|&theta| paths(&m, &members, theta, depth, cap)).collect();
    let known: Vec<Option<u32>> = all
        .iter()
        .map(|p| {
            let leaf_best = |l: &Leaf| match l.ended {
                Some(end) => end,
                None => l.rests.iter().flatten().min().map(|r| depth + r),
            };
            p.leaves.iter().filter_map(leaf_best).min()
        })
        .collect();
    let mut unknown = vec![None; thetas.len()];
    let everyone: Vec<usize> = (0..thetas.len()).collect();
    plan(&all, &everyone, 0, 0, depth, fail, &mut unknown);
    println!("depth {depth} over {set} ({}), step cap {cap}, θ at the 40 bin centres on [−2, 2] mm:", set_members.join(", "));
    println!("  θ mm    known  unknown (Bayes-optimal plan)");
    let show = |v: Option<u32>| v.map_or_else(|| "fail".to_string(), |v| v.to_string());
    for (k, theta) in thetas.iter().enumerate() {
        println!("  {:+.2}  {:>5}  {:>5}", theta * 1e3, show(known[k]), show(unknown[k]));
    }
    summary("θ known", &known);
    summary("θ unknown, Bayes-optimal depth-D plan", &unknown);
    Ok(())
}
