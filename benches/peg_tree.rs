//! Peg tree simulations per second on one core, physics included: the scenario's tree over the
//! hand-written policies F (feel, down), made four deep like the paper's π^p_4 trees, with J
//! tables of 20 episodes per θ cell estimated once. Each pass searches on a fresh model, so the
//! free-space memo starts empty as in a run. `cargo bench --bench uct` is the search's own cost
//! on toy models, without physics.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;
use tenon::grid::ThetaGrid;
use tenon::learn::{JTable, JTableInput, Policy, estimate_jtable, fixed_policy};
use tenon::model::{Model, PegInHole};
use tenon::plan::{SearchInput, search};
use tenon::record::NullRecorder;
use tenon::rng::Stream;

const SIMULATIONS: u32 = 1_000;
const DEPTH: u32 = 4;

fn peg_tree(c: &mut Criterion) {
    let s = tenon::load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/peg_in_hole.toml"), None).unwrap();
    let grid = ThetaGrid::new(&s.theta.grid.edges, &s.theta.prior);
    let mut spec = s.trees["p2-F"].clone();
    (spec.depth, spec.simulations) = (DEPTH, SIMULATIONS);
    let m = PegInHole::of(&s).unwrap();
    let policies: Vec<Policy> =
        s.policy_sets[&spec.policy_set].iter().map(|p| fixed_policy(&m, p, &s.fixed_policies[p], s.state_grid.as_ref())).collect();
    let mut jspec = s.jtables.clone();
    jspec.episodes_per_cell = 20;
    jspec.refine = None;
    let jtables: Vec<JTable> = policies
        .iter()
        .map(|policy| {
            estimate_jtable(&JTableInput {
                model: &m,
                policy,
                prior: &s.theta.prior,
                theta_grid: &grid,
                spec: &jspec,
                step_cost: s.costs.step,
                q_fallback: None,
                tick: &|_| {},
                seed: s.seed,
            })
        })
        .collect();
    let one_core = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut group = c.benchmark_group("peg_tree");
    group.throughput(Throughput::Elements(u64::from(SIMULATIONS)));
    group.sample_size(10);
    group.bench_function("peg_in_hole F tree, depth 4 (simulations)", |b| {
        b.iter_batched(
            || PegInHole::of(&s).unwrap(),
            |m| {
                let input = SearchInput {
                    model: &m,
                    name: "p2-F",
                    spec: &spec,
                    prior: &s.theta.prior,
                    theta_grid: &grid,
                    jtables: jtables.iter().collect(),
                    rollout: None,
                    root: m.initial(s.evaluation.start, 0.0, &mut Stream::derive(0, "bench", "root", 0)),
                    seed: s.seed,
                    tick: &|_| {},
                };
                one_core.install(|| search(&input, &mut NullRecorder))
            },
            BatchSize::PerIteration,
        )
    });
    group.finish();
}

criterion_group!(benches, peg_tree);
criterion_main!(benches);
