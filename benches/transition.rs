//! Peg-in-hole transitions per second on one core, from realistic states (`PegInHole::random_walk`:
//! training starts, P(down) = 0.4, as in PEG_IN_HOLE.md Appendix A). Prints physics steps per
//! transition too.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;
use tenon::model::{Model, PegInHole, PegState};
use tenon::rng::Stream;
use tenon::scenario::ModelSpec;

const SAMPLES: usize = 200;

fn workload(m: &PegInHole) -> Vec<(f64, PegState, u32)> {
    m.random_walk(SAMPLES, 11).into_iter().map(|(theta, x, action, _)| (theta, x, action)).collect()
}

fn transition(c: &mut Criterion) {
    let s = tenon::load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/peg_in_hole.toml"), None).unwrap();
    let ModelSpec::PegInHole(p) = &s.model else { unreachable!() };
    let m = PegInHole::new(p, s.state_grid.as_ref().unwrap(), &s.costs);
    let work = workload(&m);
    let mut rng = Stream::derive(0, "bench", "step", 0);
    let before = m.work().physics_steps;
    for (theta, x, action) in &work {
        m.step(*theta, x, *action, &mut rng);
    }
    let steps = (m.work().physics_steps - before) as f64 / SAMPLES as f64;
    eprintln!("peg_in_hole: {steps:.1} physics steps per transition over {SAMPLES} transitions");
    let mut group = c.benchmark_group("transition");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.sample_size(10);
    group.bench_function("peg_in_hole (transitions)", |b| {
        b.iter(|| {
            for (theta, x, action) in &work {
                std::hint::black_box(m.step(*theta, x, *action, &mut rng));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, transition);
criterion_main!(benches);
