//! The paper's qualitative targets (PEG_IN_HOLE.md §2.14) checked on Table 1, so a report says
//! itself which hold. It applies when a run evaluates the paper's rows under the embedded
//! scenario's names; why a target fails is measured and written up in docs/calibration.md.

use super::table1::TableRow;
use crate::eval::Tally;
use std::fmt::Write;

/// Rows the targets read, by their names in `scenarios/peg_in_hole.toml`.
const NOMINAL: &str = "nominal";
const ROBUST: &str = "robust";
const TREES_M1: [&str; 3] = ["p2-M1", "p3-M1", "p4-M1"];
const TREE_M2: &str = "p4-M2";
const LEFT: &str = "robust-left";
/// The deeper tree the issue adds beyond the paper, if evaluated.
const DEEP_M2: &str = "p6-M2";
/// The paper's best row, π^p_4(M2): success %, mean steps.
const PAPER_BEST: (f64, f64) = (99.8, 14.1);
/// θ range (m) where the paper locates the gain of M2 and the left policy's speed.
const LEFT_RANGE: (f64, f64) = (-0.002, -0.001);

/// (success %, mean steps of successes) over the tally's bins inside [low, high]; the steps are
/// `None` without a success there.
fn within(t: &Tally, (low, high): (f64, f64)) -> (f64, Option<f64>) {
    let bins = t.bins.iter().filter(|b| b.low >= low - 1e-12 && b.high <= high + 1e-12);
    let (n, k, steps) =
        bins.fold((0u32, 0u32, 0.0), |(n, k, s), b| (n + b.episodes, k + b.success, s + b.mean_steps_success * f64::from(b.success)));
    (if n == 0 { 0.0 } else { 100.0 * f64::from(k) / f64::from(n) }, (k > 0).then(|| steps / f64::from(k)))
}

fn verdict(holds: bool) -> &'static str {
    if holds { "**holds**" } else { "**fails**" }
}

/// The targets (§2.14's six and the paper's steps claim) as a markdown list with the numbers
/// behind each verdict, or `None` if the rows they need are not all in the table.
pub fn shape_targets(rows: &[TableRow]) -> Option<String> {
    let find = |name: &str| rows.iter().find(|r| r.name == name).map(|r| &r.tally);
    let success = |t: &Tally| t.percent(t.success);
    let (nominal, robust, m2, left) = (find(NOMINAL)?, find(ROBUST)?, find(TREE_M2)?, find(LEFT)?);
    let m1: Vec<&Tally> = TREES_M1.iter().map(|n| find(n)).collect::<Option<_>>()?;
    let (pn, pr) = (success(nominal), success(robust));
    let p1: Vec<f64> = m1.iter().map(|t| success(t)).collect();
    let (p4m1, p4m2) = (p1[2], success(m2));
    let (near_m1, near_m2) = (within(m1[2], LEFT_RANGE).0, within(m2, LEFT_RANGE).0);
    let (left_steps, robust_steps) = (within(left, LEFT_RANGE).1, within(robust, LEFT_RANGE).1);
    let steps1: Vec<String> = m1.iter().map(|t| format!("{:.1}", t.mean_steps_success)).collect();
    let mut md = String::from("\nShape targets (PEG_IN_HOLE.md §2.14; docs/calibration.md explains the ones that fail):\n\n");
    let _ = writeln!(md, "1. π^n success in 30–50 %: {} ({pn:.2} %)", verdict((30.0..=50.0).contains(&pn)));
    let _ = writeln!(
        md,
        "2. π^r_b0 clearly above π^n (≥ 10 points) and below 95 %: {} ({pr:.2} % vs {pn:.2} %)",
        verdict(pr >= pn + 10.0 && pr < 95.0)
    );
    // The order: π^p_4(M1) ≥ π^p_3(M1) ≥ π^p_2(M1) > π^r_b0. A tree that hands over blind
    // at once plays π^r_b0's row exactly, and that is not a tree earning its keep.
    let rising = p1[0] > pr && p1[1] >= p1[0] && p1[2] >= p1[1];
    let _ = writeln!(
        md,
        "3. π^p_D(M1) above π^r_b0 and non-decreasing in D = 2, 3, 4: {} ({pr:.2} → {:.2}, {:.2}, {:.2} %; mean steps {}, paper ≈ 14)",
        verdict(rising),
        p1[0],
        p1[1],
        p1[2],
        steps1.join(", ")
    );
    let _ = writeln!(
        md,
        "4. π^p_4(M2) ≥ π^p_4(M1), gain near θ = −2 mm: {} ({p4m2:.2} vs {p4m1:.2} %; on [−2, −1] mm {near_m2:.2} vs {near_m1:.2} %)",
        verdict(p4m2 >= p4m1 && near_m2 > near_m1)
    );
    // Fewer steps needs successes on both sides: a policy that never succeeds there is not faster.
    let steps = |s: Option<f64>| s.map_or_else(|| "no success".to_string(), |s| format!("{s:.1} steps"));
    let _ = writeln!(
        md,
        "5. π^r_b[−2,−1] worse overall, fewer steps on [−2, −1] mm: {} ({:.2} vs {pr:.2} %; {} vs {})",
        verdict(success(left) < pr && matches!((left_steps, robust_steps), (Some(l), Some(r)) if l < r)),
        success(left),
        steps(left_steps),
        steps(robust_steps)
    );
    let deep = find(DEEP_M2);
    let best = std::iter::once((TREE_M2, m2)).chain(deep.map(|t| (DEEP_M2, t))).max_by(|a, b| success(a.1).total_cmp(&success(b.1)))?;
    let _ = writeln!(
        md,
        "6. beat the paper's best row (≥ {:.1} %, ≤ {:.1} steps): {} (best tree over M2: {} {:.2} %, {:.2} steps)",
        PAPER_BEST.0,
        PAPER_BEST.1,
        verdict(success(best.1) >= PAPER_BEST.0 && best.1.mean_steps_success <= PAPER_BEST.1),
        best.0,
        success(best.1),
        best.1.mean_steps_success
    );
    // The paper's second claim: the trees are faster, not only surer (14.1 against 18.7 steps).
    let (steps_m2, steps_robust) = (m2.mean_steps_success, robust.mean_steps_success);
    let _ = writeln!(
        md,
        "7. π^p_4(M2) at least {FASTER_BY:.0} mean steps below π^r_b0 (paper: {:.1} against {:.1}): {} ({steps_m2:.2} against {steps_robust:.2} steps)",
        PAPER_BEST.1,
        PAPER_ROBUST_STEPS,
        verdict(m2.success > 0 && robust.success > 0 && steps_m2 <= steps_robust - FASTER_BY)
    );
    Some(md)
}

/// How many mean steps π^p_4(M2) must save against π^r_b0 (the reading of the paper's
/// 18.7 → 14.1), and π^r_b0's steps in the paper.
const FASTER_BY: f64 = 3.0;
const PAPER_ROBUST_STEPS: f64 = 18.7;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::BinTally;

    /// A tally of 100 episodes in two θ bins, [−2, −1] and (−1, 2] mm, with `left` and `right`
    /// successes and the given mean steps in each.
    fn tally(left: u32, right: u32, steps_left: f64, steps_right: f64) -> Tally {
        let bin = |low, high, success, steps| BinTally { low, high, episodes: 50, success, mean_steps_success: steps, mean_cost: 0.0 };
        let k = left + right;
        let steps = if k == 0 { 0.0 } else { (steps_left * f64::from(left) + steps_right * f64::from(right)) / f64::from(k) };
        Tally {
            episodes: 100,
            success: k,
            outside: 0,
            over: 100 - k,
            mean_steps_success: steps,
            mean_cost: 0.0,
            cost_se: 0.0,
            bins: vec![bin(-0.002, -0.001, left, steps_left), bin(-0.001, 0.002, right, steps_right)],
        }
    }

    fn row(name: &str, tally: Tally) -> TableRow {
        TableRow { name: name.into(), learner: String::new(), tally }
    }

    /// The targets judged on `rows` with row `index` replaced by `replacement`.
    fn with_row(rows: &[TableRow], index: usize, replacement: TableRow) -> String {
        let mut rows = rows.to_vec();
        rows[index] = replacement;
        shape_targets(&rows).unwrap()
    }

    #[test]
    fn each_target_is_judged_from_the_rows_and_bins() {
        let rows = vec![
            row("nominal", tally(0, 40, 0.0, 14.0)),     // 40 %
            row("robust", tally(40, 50, 25.0, 18.0)),    // 90 %
            row("p2-M1", tally(42, 50, 20.0, 15.0)),     // 92 %
            row("p3-M1", tally(44, 50, 20.0, 15.0)),     // 94 %
            row("p4-M1", tally(45, 50, 20.0, 15.0)),     // 95 %
            row("p4-M2", tally(47, 50, 14.0, 14.0)),     // 97 %, gain on the left
            row("robust-left", tally(48, 0, 16.0, 0.0)), // 48 %, 16 < 25 steps on the left
        ];
        let md = shape_targets(&rows).unwrap();
        let lines: Vec<&str> = md.lines().filter(|l| l.starts_with(char::is_numeric)).collect();
        assert_eq!(lines.len(), 7, "{md}");
        assert!(lines[..5].iter().all(|l| l.contains("**holds**")), "{md}");
        assert!(lines[4].contains("(48.00 vs 90.00 %; 16.0 steps vs 25.0 steps)"), "{md}");
        assert!(lines[5].contains("**fails**") && lines[5].contains("p4-M2 97.00 %, 14.00 steps"), "{md}");
        // robust: (25·40 + 18·50)/90 = 21.11 steps; p4-M2 14.00, 7.11 fewer.
        assert!(lines[6].contains("**holds** (14.00 against 21.11 steps)"), "{md}");

        // π^p_2(M1) equal to π^r_b0 (a blind handover at the root plays its row): target 3 fails.
        let md = with_row(&rows, 2, row("p2-M1", tally(40, 50, 25.0, 18.0)));
        assert!(
            md.contains("3. π^p_D(M1) above π^r_b0 and non-decreasing in D = 2, 3, 4: **fails** (90.00 → 90.00, 94.00, 95.00 %"),
            "{md}"
        );

        // π^p_4(M2) surer but only 2.11 steps faster than π^r_b0: target 7 fails.
        let md = with_row(&rows, 5, row("p4-M2", tally(47, 50, 19.0, 19.0)));
        assert!(md.contains("**fails** (19.00 against 21.11 steps)"), "{md}");

        // π^p_4(M2) above π^p_4(M1) overall but not on [−2, −1]: target 4 fails.
        let md = with_row(&rows, 5, row("p4-M2", tally(44, 50, 14.0, 14.0)));
        assert!(
            md.contains("4. π^p_4(M2) ≥ π^p_4(M1), gain near θ = −2 mm: **fails** (94.00 vs 95.00 %; on [−2, −1] mm 88.00 vs 90.00 %)"),
            "{md}"
        );

        // A left policy that never succeeds on [−2, −1] mm is not faster there.
        let md = with_row(&rows, 6, row("robust-left", tally(0, 0, 0.0, 0.0)));
        assert!(
            md.contains("5. π^r_b[−2,−1] worse overall, fewer steps on [−2, −1] mm: **fails** (0.00 vs 90.00 %; no success vs 25.0 steps)"),
            "{md}"
        );

        // Without the rows the targets need there is no section.
        assert!(shape_targets(&rows[..6]).is_none());
    }
}
