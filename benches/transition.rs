//! Peg-in-hole transitions per second on one core, from realistic states (`PegInHole::random_walk`:
//! training starts, P(down) = 0.4, as in PEG_IN_HOLE.md Appendix A), always by fresh physics
//! (`settle_fresh`: criterion repeats the same workload, which the free-space memo would
//! otherwise answer from memory). Prints physics steps per transition and µs per physics step,
//! split into transitions clear of the workpiece (the memo's) and those near or in contact.
//! Measured twice in one process, so that this shared host's drift cannot split them: as the
//! model runs (`Engine::FreeWhenClear`: a clear peg stepped without rapier, the same bits) and
//! with rapier for every step (`Engine::Rapier`, the model before stop 44).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;
use std::time::Instant;
use tenon::model::peg_in_hole::Engine;
use tenon::model::{PegInHole, PegState};

const SAMPLES: usize = 200;

fn workload(m: &PegInHole) -> Vec<(f64, PegState, u32)> {
    m.random_walk(SAMPLES, 11).into_iter().map(|(theta, x, action, _)| (theta, x, action)).collect()
}

/// Physics steps, transitions and seconds of one pass over `work`, for the clear and the other
/// transitions.
fn split(m: &PegInHole, engine: Engine, work: &[(f64, PegState, u32)]) {
    // One untimed pass first: the first pass of a process is up to twice as slow per step
    // (caches, allocator, clock ramp), which made this printout disagree with criterion's.
    for (theta, x, action) in work {
        std::hint::black_box(m.settle_by(engine, *theta, x, *action));
    }
    let mut totals = [(0u64, 0u64, 0.0f64); 2];
    for (theta, x, action) in work {
        let start = Instant::now();
        let (next, clear) = m.settle_by(engine, *theta, x, *action);
        let t = &mut totals[usize::from(clear)];
        *t = (t.0 + u64::from(next.physics_steps), t.1 + 1, t.2 + start.elapsed().as_secs_f64());
    }
    for (label, (steps, n, seconds)) in ["near or in contact", "clear of the workpiece"].iter().zip(totals) {
        if n > 0 {
            eprintln!(
                "peg_in_hole ({engine:?}), {label}: {n} transitions, {:.1} physics steps per transition, {:.2} µs per physics step, {:.0} transitions/s",
                steps as f64 / n as f64,
                1e6 * seconds / steps as f64,
                n as f64 / seconds
            );
        }
    }
}

fn transition(c: &mut Criterion) {
    let s = tenon::load_scenario(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/peg_in_hole.toml"), None).unwrap();
    let m = PegInHole::of(&s).unwrap();
    let work = workload(&m);
    for engine in [Engine::FreeWhenClear, Engine::Rapier] {
        split(&m, engine, &work);
    }
    let mut group = c.benchmark_group("transition");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.sample_size(10);
    for (name, engine) in [
        ("peg_in_hole (transitions, fresh physics)", Engine::FreeWhenClear),
        ("peg_in_hole (transitions, rapier for every step)", Engine::Rapier),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                for (theta, x, action) in &work {
                    std::hint::black_box(m.settle_by(engine, *theta, x, *action));
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, transition);
criterion_main!(benches);
