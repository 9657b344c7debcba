//! How the stationarity threshold (`rest_linear_m_per_s`, `rest_angular_rad_per_s`) moves a
//! transition's end state and its cost in physics steps: the same (θ, state, action) from the
//! bench's random walk, settled by fresh physics under the scenario's thresholds and under each
//! variant. Prints steps per transition, the largest pose and wrench differences, and how many
//! end states fall into another cell of the state grid.
//!
//!     cargo run --release --example rest_probe -- <n transitions> <lin,ang> [<lin,ang> ...]
use std::path::Path;
use tenon::model::PegInHole;

fn model(lin: Option<(f64, f64)>) -> PegInHole {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/peg_in_hole.toml");
    let mut text = std::fs::read_to_string(&path).unwrap();
    if let Some((l, a)) = lin {
        let lines: Vec<String> = text
            .lines()
            .map(|line| {
                if line.starts_with("rest_linear_m_per_s") {
                    format!("rest_linear_m_per_s = {l:e}")
                } else if line.starts_with("rest_angular_rad_per_s") {
                    format!("rest_angular_rad_per_s = {a:e}")
                } else {
                    line.to_string()
                }
            })
            .collect();
        text = lines.join("\n");
    }
    let s = tenon::load_scenario_str(&text, "rest_probe", None).unwrap();
    PegInHole::of(&s).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args[1].parse().unwrap();
    let base = model(None);
    let walk = base.random_walk(n, 11);
    let base_ends: Vec<_> = walk.iter().map(|(t, x, a, _)| base.settle_fresh(*t, x, *a).0).collect();
    let steps = |v: &[tenon::model::PegState]| v.iter().map(|e| f64::from(e.physics_steps)).sum::<f64>() / v.len() as f64;
    println!("baseline: {n} transitions, {:.1} physics steps each", steps(&base_ends));
    for spec in &args[2..] {
        let (l, a) = spec.split_once(',').unwrap();
        let m = model(Some((l.parse().unwrap(), a.parse().unwrap())));
        let ends: Vec<_> = walk.iter().map(|(t, x, a, _)| m.settle_fresh(*t, x, *a).0).collect();
        let mut dmax = [0.0f64; 6];
        let mut other_cell = 0;
        for (e, b) in ends.iter().zip(&base_ends) {
            let (oe, ob) = (e.observed(), b.observed());
            for i in 0..6 {
                dmax[i] = dmax[i].max((oe[i] - ob[i]).abs());
            }
            other_cell += usize::from(base.grid().encode(&oe) != base.grid().encode(&ob));
        }
        println!(
            "{spec}: {:.1} steps each; max |Δ| x {:.2} µm, y {:.2} µm, angle {:.4}°, fx {:.2} mN, fy {:.2} mN, τ {:.3} mN·m; another grid cell in {other_cell} of {n}",
            steps(&ends),
            dmax[0] * 1e6,
            dmax[1] * 1e6,
            dmax[2].to_degrees(),
            dmax[3] * 1e3,
            dmax[4] * 1e3,
            dmax[5] * 1e3
        );
    }
}
