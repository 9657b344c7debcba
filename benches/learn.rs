//! Peg learning episodes per second on one core: the base scenario's robust certainty-equivalence
//! learner (π^r_b0's settings: ε 0.1, cap 100, a re-solve every 250 episodes) for 500 episodes,
//! physics and re-solves together, each pass on a fresh model (the free-space memo starts empty,
//! as in a run's learn stage) and in a one-thread pool (its frozen blocks would otherwise take
//! both cores). Prints transitions per episode and µs per transition once before criterion runs.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;
use std::time::{Duration, Instant};
use tenon::learn::learn;
use tenon::model::PegInHole;
use tenon::record::NullRecorder;

const EPISODES: u32 = 500;

fn learning(c: &mut Criterion) {
    let s = tenon::load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/peg_in_hole.toml"), None).unwrap();
    let mut spec = s.learners["robust"].clone();
    spec.episodes = EPISODES;
    let one_core = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let run = |m: PegInHole| one_core.install(|| learn(&m, "robust", &spec, s.seed, &mut NullRecorder, &|_| {}));
    let start = Instant::now();
    let out = run(PegInHole::of(&s).unwrap());
    let seconds = start.elapsed().as_secs_f64();
    eprintln!(
        "peg_in_hole robust CE learner: {EPISODES} episodes, {:.1} transitions per episode, {:.1} µs per transition (physics, memo and re-solves), {:.0} episodes/s",
        out.transitions as f64 / f64::from(EPISODES),
        1e6 * seconds / out.transitions as f64,
        f64::from(EPISODES) / seconds
    );
    let mut group = c.benchmark_group("learn");
    group.throughput(Throughput::Elements(u64::from(EPISODES)));
    group.sample_size(10);
    // Ten passes of ≈ 2 s each.
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("peg_in_hole robust CE (episodes)", |b| {
        b.iter_batched(|| PegInHole::of(&s).unwrap(), run, BatchSize::PerIteration)
    });
    group.finish();
}

criterion_group!(benches, learning);
criterion_main!(benches);
