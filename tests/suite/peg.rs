//! Calibration acceptance of the peg-in-hole model (issue 3), at the scenario's settings.

use super::common::scenario;
use tenon::eval::{EvalJob, evaluate_rows};
use tenon::grid::ThetaGrid;
use tenon::learn::fixed_policy;
use tenon::model::peg_in_hole::{DOWN, UP, force_feedback};
use tenon::model::{Describe, Driver, Model, Outcome, PegInHole, PegState, Step, simulate};
use tenon::record::NullRecorder;
use tenon::rng::Stream;
use tenon::scenario::{EvalSpec, Initial, ModelSpec};

fn model() -> PegInHole {
    let s = scenario("peg_in_hole", Some("ci"));
    let ModelSpec::PegInHole(p) = &s.model else { panic!("the peg scenario names the peg model") };
    PegInHole::new(p, s.state_grid.as_ref().unwrap(), &s.costs)
}

/// θ from −2 to 2 mm in 0.1 mm steps.
fn theta_grid() -> Vec<f64> {
    (-20..=20).map(|k| f64::from(k) * 1e-4).collect()
}

fn s0(m: &PegInHole) -> PegState {
    m.initial(Initial::Start, 0.0, &mut Stream::derive(0, "test", "s0", 0))
}

/// Runs `policy` (on the continuous state) from s0 for at most `cap` steps.
fn episode(m: &PegInHole, theta: f64, cap: u32, policy: impl Fn(&PegState) -> u32) -> (Outcome, u32, Vec<PegState>) {
    let mut rng = Stream::derive(0, "test", "episode", 0);
    let mut x = s0(m);
    let mut states = vec![x.clone()];
    for t in 0..cap {
        let tr = m.step(theta, &x, policy(&x), &mut rng);
        states.push(tr.next.clone());
        if tr.outcome != Outcome::Running {
            return (tr.outcome, t + 1, states);
        }
        x = tr.next;
    }
    (Outcome::Running, cap, states)
}

#[test]
fn straight_down_reaches_goal_only_inside_a_capture_band_around_zero() {
    let m = model();
    let mut captured = Vec::new();
    for theta in theta_grid() {
        let (outcome, steps, states) = episode(&m, theta, 20, |_| DOWN);
        if outcome == Outcome::Goal {
            captured.push(theta);
            assert!(steps <= 13, "θ = {theta}: straight in takes about 12 steps, took {steps}");
        } else {
            // Beside the hole: the tip rests on the surface and the wrist reads a push.
            let landed = &states[3];
            assert!(landed.peg[1] > -0.001 && landed.wrench[1] > 0.5, "θ = {theta}: {landed:?}");
        }
    }
    let (low, high) = (captured[0], captured[captured.len() - 1]);
    assert_eq!(captured.len() as f64, ((high - low) / 1e-4).round() + 1.0, "the band is contiguous: {captured:?}");
    eprintln!("capture band of straight down: [{:.1}, {:.1}] mm", low * 1e3, high * 1e3);
    assert!((-0.0005..=-0.0002).contains(&low) && (0.0007..=0.0009).contains(&high), "expected about [-0.4, 0.8] mm, got [{low}, {high}]");
}

#[test]
fn first_transitions_carry_no_information_and_contact_reveals_the_side() {
    let m = model();
    let start = s0(&m);
    let mut rng = Stream::derive(0, "test", "t0", 0);
    for action in 0..6 {
        let outcomes: Vec<u32> = theta_grid().iter().map(|t| tenon::model::observe(&m, &m.step(*t, &start, action, &mut rng))).collect();
        assert!(outcomes.iter().all(|o| *o == outcomes[0]), "action {action} at t = 0 depends on θ: {outcomes:?}");
    }
    // After touching and pushing (down ×3), the torque bin tells the side of the hole.
    for theta in theta_grid() {
        let (outcome, _, states) = episode(&m, theta, 3, |_| DOWN);
        if outcome == Outcome::Running && states[3].wrench[1] > 0.5 {
            let bins = m.grid().decode(m.discretize(&states[3]));
            let expected = if theta < 0.0 { 3 } else { 1 };
            assert_eq!(bins[5], expected, "θ = {theta}: torque bin after three pushes, state {bins:?}");
        }
    }
}

#[test]
fn a_force_feedback_policy_reaches_the_goal_for_every_theta() {
    let m = model();
    for theta in theta_grid() {
        let (outcome, steps, _) = episode(&m, theta, 50, force_feedback);
        assert_eq!(outcome, Outcome::Goal, "θ = {theta}");
        assert!(steps <= 20, "θ = {theta}: {steps} steps");
    }
}

fn random_transitions(m: &PegInHole, n: usize) -> Vec<(f64, PegState, u32, PegState)> {
    m.random_walk(n, 7)
}

fn bits(x: &PegState) -> Vec<u64> {
    x.peg.iter().chain(&x.hand).chain(&x.wrench).map(|v| v.to_bits()).collect()
}

#[test]
fn logged_transitions_rerun_bit_identical_and_the_trajectory_digest_is_pinned() {
    let m = model();
    let walk = random_transitions(&m, 1000);
    let mut rng = Stream::derive(0, "test", "rerun", 0);
    // Through the log's own encoding: JSON out, JSON back in, re-run.
    for (theta, x, action, next) in &walk {
        let logged: PegState = serde_json::from_value(serde_json::to_value(x).unwrap()).unwrap();
        let again = m.step(*theta, &logged, *action, &mut rng).next;
        assert_eq!(bits(&again), bits(next), "θ = {theta}, action {action}, from {x:?}");
        assert_eq!(again.physics_steps, next.physics_steps);
    }
    let capped = walk.iter().filter(|w| w.3.hold_capped).count();
    let steps: u64 = walk.iter().map(|w| u64::from(w.3.physics_steps)).sum();
    eprintln!("1000 transitions: {capped} hit the hold cap, {:.1} physics steps per transition", steps as f64 / 1000.0);
    // Same bytes in every process and build of this target: a pinned digest of the walk.
    let digest = tenon::codec::digest(&walk.iter().map(|w| (w.0, &w.1, w.2, &w.3)).collect::<Vec<_>>());
    assert_eq!(digest, PINNED_WALK_DIGEST, "the physics moved: a rapier, parry or model change must be deliberate");
}

/// The free-space memo's premise, against fresh physics: a transition the model calls clear of
/// the workpiece gives the same bits for every θ of the grid, and a remembered result is exactly
/// the fresh one. States: s0, everything one and two steps from it (at θ = 0), and a random walk.
#[test]
fn transitions_clear_of_the_workpiece_are_the_same_bits_for_every_theta_and_remembered_exactly() {
    let m = model();
    let start = s0(&m);
    let actions = 0..m.actions().len() as u32;
    let one: Vec<PegState> = actions.clone().map(|a| m.settle_fresh(0.0, &start, a).0).collect();
    let two: Vec<PegState> = one.iter().flat_map(|x| actions.clone().map(|a| m.settle_fresh(0.0, x, a).0)).collect();
    let walk: Vec<PegState> = random_transitions(&m, 40).into_iter().map(|w| w.1).collect();
    let states: Vec<&PegState> = std::iter::once(&start).chain(&one).chain(&two).chain(&walk).collect();
    let (mut clear, mut tried) = (0, 0);
    for x in &states {
        for a in actions.clone() {
            tried += 1;
            let (reference, is_clear) = m.settle_fresh(0.0, x, a);
            if !is_clear {
                continue;
            }
            clear += 1;
            for theta in theta_grid() {
                let (fresh, still_clear) = m.settle_fresh(theta, x, a);
                assert!(still_clear, "clearance may not depend on θ: θ = {theta}, action {a}, from {x:?}");
                assert_eq!(
                    (bits(&fresh), fresh.physics_steps, fresh.hold_capped),
                    (bits(&reference), reference.physics_steps, reference.hold_capped),
                    "θ = {theta}, action {a}, from {x:?}"
                );
            }
        }
    }
    eprintln!("{clear} of {tried} transitions clear of the workpiece; each the same bits for {} θ", theta_grid().len());
    // Not vacuous: from s0 every action but `down` stays clear (the hand starts 1.5 mm up).
    let from_start: Vec<bool> = actions.clone().map(|a| m.settle_fresh(0.0, &start, a).1).collect();
    assert_eq!(from_start, [true, false, true, true, true, true]);
    assert!(clear > 20, "{clear} clear transitions");
    // Through the memo: the first call simulates and remembers, the second (at another θ)
    // answers from memory with the fresh bits of that θ.
    let fresh_model = model();
    let first = fresh_model.settle(0.0015, &one[0], 0);
    let second = fresh_model.settle(-0.0015, &one[0], 0);
    assert_eq!(fresh_model.work().remembered, 1);
    assert_eq!(bits(&second), bits(&m.settle_fresh(-0.0015, &one[0], 0).0));
    assert_eq!(bits(&first), bits(&second));
}

/// The free body's premise, against rapier: a transition or a hang that `FreeBody` takes while
/// the peg is clear of the workpiece gives the bits rapier gives, step count, cap and clearance
/// included, and one that leaves the clearance goes on in a rapier world built around the
/// moving peg at that step, with the bits of a world built at the transition's start. States: s0,
/// everything one and two steps from it, and a random walk under varied θ; hangs: every hand
/// pose of a grid over the training box, under three θ.
#[test]
fn a_peg_clear_of_the_workpiece_steps_the_same_bits_alone_as_in_rapier() {
    use tenon::model::peg_in_hole::Engine;
    let m = model();
    let start = s0(&m);
    let actions = 0..m.actions().len() as u32;
    let one: Vec<PegState> = actions.clone().map(|a| m.settle_by(Engine::Rapier, 0.0, &start, a).0).collect();
    let two: Vec<PegState> = one.iter().flat_map(|x| actions.clone().map(|a| m.settle_by(Engine::Rapier, 0.0, x, a).0)).collect();
    let mut cases: Vec<(f64, PegState, u32)> =
        std::iter::once(&start).chain(&one).chain(&two).flat_map(|x| actions.clone().map(|a| (0.0011, x.clone(), a))).collect();
    cases.extend(m.random_walk(600, 13).into_iter().map(|(theta, x, a, _)| (theta, x, a)));
    let before = m.free_body_steps();
    let mut clear = 0;
    for (theta, x, a) in &cases {
        let (rapier, rapier_clear) = m.settle_by(Engine::Rapier, *theta, x, *a);
        let (alone, alone_clear) = m.settle_by(Engine::FreeWhenClear, *theta, x, *a);
        assert_eq!(
            (bits(&alone), alone.physics_steps, alone.hold_capped, alone_clear),
            (bits(&rapier), rapier.physics_steps, rapier.hold_capped, rapier_clear),
            "θ = {theta}, action {a}, from {x:?}"
        );
        clear += usize::from(rapier_clear);
    }
    let transition_steps = m.free_body_steps() - before;
    let b = m.params().train_box_m_m_rad;
    let mut hangs = 0;
    for i in 0..=4 {
        for j in 0..=4 {
            for k in 0..=2 {
                let at = |lo: f64, hi: f64, t: f64| lo + (hi - lo) * t;
                let hand = [at(b[0], b[1], f64::from(i) / 4.0), at(b[2], b[3], f64::from(j) / 4.0), at(b[4], b[5], f64::from(k) / 2.0)];
                for theta in [-0.0017, 0.0, 0.0013] {
                    let (rapier, alone) = (m.hang_by(Engine::Rapier, theta, hand), m.hang_by(Engine::FreeWhenClear, theta, hand));
                    assert_eq!(bits(&alone), bits(&rapier), "hang at {hand:?}, θ = {theta}");
                    hangs += 1;
                }
            }
        }
    }
    let hang_steps = m.free_body_steps() - before - transition_steps;
    eprintln!(
        "{clear} of {} transitions clear ({transition_steps} physics steps taken alone); {hangs} hangs ({hang_steps} steps alone)",
        cases.len()
    );
    // Not vacuous: the clear transitions and most hangs were taken alone.
    assert!(clear > 100 && transition_steps > 50 * clear as u64, "{clear} clear, {transition_steps} steps alone");
    assert!(hang_steps > 300 * 100, "{hang_steps} hang steps alone");
}

/// Plays a fixed cycle of actions and keeps every state it reaches.
struct Cycle {
    actions: Vec<u32>,
    states: Vec<PegState>,
}

impl Driver<PegInHole> for Cycle {
    fn act(&mut self, _m: &PegInHole, _s: u32, _x: &PegState, _rng: &mut Stream) -> u32 {
        self.actions[self.states.len() % self.actions.len()]
    }
    fn after(&mut self, step: &Step<'_, PegState>) {
        self.states.push(step.transition.next.clone());
    }
}

/// An episode answers a transition it has already taken from its own memory (`simulate`'s
/// exact-key memo): the states it reports are fresh physics, bit for bit, and a loop in contact
/// really comes back to the same bits, so the memo is used (not vacuous). Checked over a θ grid
/// with down–up and down–left–right–up loops on the workpiece.
#[test]
fn an_episode_answers_a_repeated_transition_with_the_fresh_bits() {
    let m = model();
    let mut repeats = 0;
    for theta in theta_grid().into_iter().step_by(4) {
        for actions in [vec![DOWN, UP], vec![DOWN, DOWN, UP], vec![DOWN, 2, 3, UP]] {
            let before = m.work().remembered;
            let mut cycle = Cycle { actions: actions.clone(), states: Vec::new() };
            let mut rng = Stream::derive(0, "test", "cycle", 0);
            let ending = simulate(&m, theta, s0(&m), 24, &mut rng, &mut cycle);
            let remembered_here = m.work().remembered - before;
            let mut x = s0(&m);
            let mut taken = Vec::new();
            for (t, remembered) in cycle.states.iter().enumerate() {
                let action = actions[t % actions.len()];
                let key = m.exact_key(&x, action);
                if !taken.contains(&key) {
                    taken.push(key);
                }
                let fresh = m.settle_fresh(theta, &x, action).0;
                assert_eq!(
                    (bits(remembered), remembered.physics_steps, remembered.hold_capped),
                    (bits(&fresh), fresh.physics_steps, fresh.hold_capped),
                    "θ = {theta}, actions {actions:?}, step {t}"
                );
                x = fresh;
            }
            assert_eq!(ending.steps as usize, cycle.states.len());
            // Each transition that repeats an earlier (pose, hand, action) came from memory.
            let repeated_here = (cycle.states.len() - taken.len()) as u64;
            assert!(remembered_here >= repeated_here, "θ = {theta}, actions {actions:?}");
            repeats += repeated_here;
        }
    }
    eprintln!("{repeats} transitions repeated an earlier one of their episode, bit for bit");
    assert!(repeats > 100, "loops on the workpiece come back to the same bits: {repeats} repeats");
}

/// The evaluation's rows of one episode index share θ's transitions (`evaluate_rows`): every
/// row's episodes are, bit for bit, those it gets when evaluated alone, and a row that walks
/// another row's path is answered from the shared memory (the test fails if rows stop sharing).
/// `feel` and `down` share their way down to the first contact; the third row repeats `feel`.
#[test]
fn the_rows_of_one_episode_share_its_transitions_with_the_bits_of_each_row_alone() {
    let s = scenario("peg_in_hole", Some("ci"));
    let m = model();
    let policy = |name: &str| fixed_policy(&m, name, &s.fixed_policies[name], s.state_grid.as_ref());
    let (feel, down) = (policy("feel"), policy("down"));
    let rows: Vec<String> = ["feel", "down", "feel-again"].map(String::from).to_vec();
    let controllers = [&feel, &down, &feel];
    let spec = EvalSpec { episodes: 128, ..s.evaluation.clone() };
    let bins = ThetaGrid::of(&s.theta).edges;
    let job = EvalJob { spec: &spec, bins: &bins, seed: s.seed, tick: &|_| {} };
    let alone_once = |r: usize| {
        let before = m.work().remembered;
        let episodes = evaluate_rows(&m, &rows[r..=r], |_| controllers[r], &job, 0..128, &mut NullRecorder).remove(0);
        (episodes, m.work().remembered - before)
    };
    // A first pass fills the free-space memo, so the counts below differ only by sharing.
    (0..rows.len()).for_each(|r| drop(alone_once(r)));
    let (alone, remembered): (Vec<_>, Vec<u64>) = (0..rows.len()).map(alone_once).unzip();
    let before = m.work().remembered;
    let together = evaluate_rows(&m, &rows, |r| controllers[r], &job, 0..128, &mut NullRecorder);
    let shared = m.work().remembered - before - remembered.iter().sum::<u64>();
    assert_eq!(together, alone, "every row's episodes as when it is evaluated alone");
    // Every transition the third row computes when alone, it finds in the first row's.
    let third_fresh_alone = together[2].iter().map(|e| u64::from(e.steps)).sum::<u64>() - remembered[2];
    assert!(third_fresh_alone > 100, "the third row computes transitions of its own: {third_fresh_alone}");
    assert!(shared >= third_fresh_alone, "shared {shared}, the third row's own fresh transitions {third_fresh_alone}");
    eprintln!("{shared} transitions answered by an earlier row of the same episode, bit for bit");
}

/// Re-pinned at stop 35: the model's sin/cos moved from glibc's libm to the `libm` crate (the same
/// bits on every x86-64 CPU; ARCHITECTURE.md, determinism contract).
const PINNED_WALK_DIGEST: &str = "7a9c6bfffb65c55971da5e14005b82624c88f755948da88e8f107314c3ecf3f6";

fn near_edge(m: &PegInHole, x: &PegState) -> bool {
    let margins = [5e-5, 5e-5, 0.05f64.to_radians(), 0.02, 0.05, 5e-4];
    x.observed().iter().zip(&m.grid().axes).zip(margins).any(|((v, edges), margin)| edges.iter().any(|e| (v - e).abs() < margin))
}

fn mirrored(x: &PegState) -> PegState {
    PegState {
        peg: [-x.peg[0], x.peg[1], -x.peg[2]],
        hand: [-x.hand[0], x.hand[1], -x.hand[2]],
        wrench: [-x.wrench[0], x.wrench[1], -x.wrench[2]],
        physics_steps: x.physics_steps,
        hold_capped: x.hold_capped,
    }
}

#[test]
fn the_mirror_map_agrees_with_the_physics() {
    let m = model();
    let mut rng = Stream::derive(0, "test", "mirror", 0);
    let (mut agree, mut total) = (0, 0);
    for (theta, x, action, next) in random_transitions(&m, 600) {
        if near_edge(&m, &x) || near_edge(&m, &next) || m.classify(&next) != Outcome::Running {
            continue;
        }
        let there = m.step(-theta, &mirrored(&x), m.mirror_action(action).unwrap(), &mut rng);
        total += 1;
        if there.outcome == Outcome::Running && m.discretize(&there.next) == m.mirror_state(m.discretize(&next)).unwrap() {
            agree += 1;
        }
    }
    let rate = f64::from(agree) / f64::from(total);
    eprintln!("mirror agreement: {agree} of {total} sampled transitions away from bin edges ({:.1} %)", 100.0 * rate);
    assert!(total >= 200, "enough samples away from edges: {total}");
    assert!(rate >= 0.95, "mirror agreement {rate}");
}

/// The Q fallback of a J table stands in only where the learner's belief has mass: robust-left
/// (θ ∈ [−2, −1] mm) may use its Q in cells 0–1, its mirror in cells 6–7; anywhere else an entry
/// no episode visited costs what a run cut at the cap costs.
#[test]
fn q_fallback_is_used_only_inside_the_learners_belief() {
    // The shipped scenario prices unseen entries as improper runs; this test is about `q`.
    let mut scenario = scenario("peg_in_hole", Some("ci"));
    scenario.jtables.fallback = tenon::scenario::Fallback::Q;
    let out = super::common::run(&scenario);
    let unknown = scenario.jtables.truncated_cost + f64::from(scenario.jtables.step_cap) * scenario.costs.step;
    let q = &out.learned_by("robust-left").q;
    let m = model();
    for (name, covered) in [("robust-left", [0, 1]), ("robust-left-mirror", [6, 7])] {
        let table = out.jtable(name);
        let (mut outside, mut inside) = (0, 0);
        for cell in 0..table.cells as usize {
            for s in 0..table.states {
                if table.visits[cell * table.states as usize + s as usize] > 0 {
                    continue;
                }
                let own = if name == "robust-left" { s } else { m.mirror_state(s).unwrap() };
                if covered.contains(&cell) {
                    assert_eq!(table.get(cell, s), q.min_value(own), "{name} cell {cell} state {s}");
                    inside += 1;
                } else {
                    assert_eq!(table.get(cell, s), unknown, "{name} cell {cell} state {s}");
                    outside += 1;
                }
            }
        }
        assert!(inside > 0 && outside > 0);
    }
    // robust's belief is the whole prior: its Q stands in everywhere.
    let robust = out.jtable("robust");
    assert!((0..robust.cells as usize).all(|c| (0..robust.states).all(
        |s| robust.visits[c * robust.states as usize + s as usize] > 0 || robust.get(c, s) == out.learned_by("robust").q.min_value(s)
    )));
}
