//! Tree simulations per second on `tiger` and `chain` (one core): the search's own cost, with
//! the leaf rule and count updates, apart from any physics.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;
use tenon::grid::ThetaGrid;
use tenon::learn::{JTable, JTableInput, Policy, estimate_jtable, fixed_policy};
use tenon::model::{Chain, Model, Tiger};
use tenon::plan::{SearchInput, search};
use tenon::record::NullRecorder;
use tenon::rng::Stream;
use tenon::scenario::{ModelSpec, Scenario};

const SIMULATIONS: u32 = 20_000;

fn scenario(name: &str) -> Scenario {
    tenon::load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml")), Some("ci")).unwrap()
}

fn bench_tree<M: Model>(c: &mut Criterion, label: &str, model: &M, s: &Scenario, tree: &str) {
    let grid = ThetaGrid::new(&s.theta.grid.edges, &s.theta.prior);
    let spec = s.trees[tree].clone();
    let policies: Vec<Policy> = s.policy_sets[&spec.policy_set]
        .iter()
        .map(|p| match s.fixed_policies.get(p) {
            Some(f) => fixed_policy(model, p, f, s.state_grid.as_ref()),
            // A learned policy: the bench stands in "always crawl" (action 3), a safe choice.
            None => Policy { name: p.clone(), source: tenon::learn::PolicySource::Fixed, actions: vec![3; model.num_states() as usize] },
        })
        .collect();
    let jtables: Vec<JTable> = policies
        .iter()
        .map(|policy| {
            estimate_jtable(&JTableInput {
                model,
                policy,
                prior: &s.theta.prior,
                theta_grid: &grid,
                spec: &s.jtables,
                step_cost: s.costs.step,
                q_fallback: None,
                tick: &|_| {},
                seed: s.seed,
            })
        })
        .collect();
    let mut spec = spec;
    spec.simulations = SIMULATIONS;
    let mut group = c.benchmark_group("uct");
    group.throughput(Throughput::Elements(u64::from(SIMULATIONS)));
    group.sample_size(20);
    group.bench_function(label, |b| {
        b.iter(|| {
            let input = SearchInput {
                model,
                name: tree,
                spec: &spec,
                prior: &s.theta.prior,
                theta_grid: &grid,
                jtables: jtables.iter().collect(),
                rollout: None,
                root: model.initial(s.evaluation.start, 0.0, &mut Stream::derive(0, "bench", "root", 0)),
                seed: s.seed,
                tick: &|_| {},
            };
            search(&input, &mut NullRecorder)
        })
    });
    group.finish();
}

fn uct(c: &mut Criterion) {
    let tiger = scenario("tiger");
    let ModelSpec::Tiger { listen_accuracy } = tiger.model else { unreachable!() };
    bench_tree(c, "tiger tree-d3 (simulations)", &Tiger::new(listen_accuracy, &tiger.costs), &tiger, "tree-d3");
    let chain = scenario("chain");
    let ModelSpec::Chain { length, crawl_success, probe_cost } = chain.model else { unreachable!() };
    bench_tree(c, "chain tree-d3 (simulations)", &Chain::new(length, crawl_success, probe_cost, &chain.costs), &chain, "tree-d3");
}

criterion_group!(benches, uct);
criterion_main!(benches);
