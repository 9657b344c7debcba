//! handovers.md: for every deployed tree with a Bayesian leaf, where it handed over and what its
//! J tables predicted the rest would cost, against what the rest of each evaluation episode did
//! cost (issue 10: is J right at the states where the trees hand over?).

use crate::eval::EvalOutput;
use crate::model::Outcome;
use crate::record::EpisodeRecord;
use std::collections::BTreeMap;
use std::fmt::Write;

/// One evaluation episode that handed over with a prediction.
#[derive(Clone, Debug, PartialEq)]
pub struct Handed {
    /// The tree node of the handover (`None`: the history had left the tree the step before).
    pub node: Option<u32>,
    pub step: u32,
    pub policy: String,
    /// The leaf rule's expected cost from the handover on.
    pub predicted: f64,
    /// What the episode cost from the handover on.
    pub realised: f64,
    pub outcome: Outcome,
}

/// A row's handovers from a finished run's evaluation (empty for rows that never hand over with
/// a prediction: stationary policies, replanners, rollout trees).
pub fn handed_of_eval(eval: &EvalOutput) -> Vec<Handed> {
    eval.episodes
        .iter()
        .filter_map(|e| {
            let s = e.switch.as_ref()?;
            Some(Handed {
                node: s.node,
                step: s.step,
                policy: s.policy.clone(),
                predicted: s.predicted?,
                realised: e.cost - s.spent,
                outcome: e.outcome,
            })
        })
        .collect()
}

/// The same from a row's logged episode records.
pub fn handed_of_records(records: &[EpisodeRecord]) -> Vec<Handed> {
    records
        .iter()
        .filter_map(|r| {
            Some(Handed {
                node: r.switch_node,
                step: r.switch_step?,
                policy: r.switched_to.clone()?,
                predicted: r.switch_predicted?,
                realised: r.cost - r.switch_spent?,
                outcome: Outcome::from_name(&r.outcome)?,
            })
        })
        .collect()
}

/// Sums over a group of handovers, in episode order.
#[derive(Default)]
struct Group {
    n: u32,
    predicted: f64,
    realised: f64,
    realised_sq: f64,
    goal: u32,
    outside: u32,
    policies: BTreeMap<String, u32>,
}

impl Group {
    fn add(&mut self, h: &Handed) {
        self.n += 1;
        self.predicted += h.predicted;
        self.realised += h.realised;
        self.realised_sq += h.realised * h.realised;
        self.goal += u32::from(h.outcome == Outcome::Goal);
        self.outside += u32::from(h.outcome == Outcome::Outside);
        *self.policies.entry(h.policy.clone()).or_default() += 1;
    }

    /// (mean, half-width of the 95 % interval) of the realised rest.
    fn realised(&self) -> (f64, f64) {
        let n = f64::from(self.n);
        let mean = self.realised / n;
        let var = if self.n > 1 { ((self.realised_sq - n * mean * mean) / (n - 1.0)).max(0.0) } else { 0.0 };
        (mean, 1.959_963_984_540_054 * (var / n).sqrt())
    }

    fn line(&self, label: &str, step: &str) -> String {
        let n = f64::from(self.n);
        let (realised, half) = self.realised();
        let (top, k) = self.policies.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))).map_or(("", 0), |(p, k)| (p.as_str(), *k));
        let to = if self.policies.len() == 1 { top.to_string() } else { format!("{top} ({:.0} %)", 100.0 * f64::from(k) / n) };
        format!(
            "| {label} | {step} | {} | {to} | {:.1} | {realised:.1} ± {half:.1} | {:.2} | {:.2} |\n",
            self.n,
            self.predicted / n,
            100.0 * f64::from(self.goal) / n,
            100.0 * f64::from(self.outside) / n
        )
    }
}

/// At most this many handover nodes per tree get a line of their own (the most used).
const NODES_SHOWN: usize = 12;

/// handovers.md for the rows given as (row, episodes evaluated, handovers); `None` when no row
/// handed over with a prediction.
pub fn handovers_md(rows: &[(String, u32, Vec<Handed>)], outside_cost: f64) -> Option<String> {
    if rows.iter().all(|(_, _, h)| h.is_empty()) {
        return None;
    }
    let mut md = String::from("# Handovers: J predicted against realised\n\n");
    let _ = writeln!(
        md,
        "Per deployed tree with a Bayesian leaf: where it handed over (the tree node, or off the tree after a \
         step it never saw), whom to, the cost its leaf rule predicted from there (the posterior-weighted J of \
         that policy in that state) and what the rest of the episode cost (± the 95 % interval). Both count \
         {outside_cost} for leaving S; the realised rest counts nothing for an episode the evaluation's step cap \
         cut, where J counts a run cut at the J tables' cap as improper. A J table that is right at its \
         handover states has its prediction inside the interval.\n"
    );
    for (row, episodes, handed) in rows.iter().filter(|(_, _, h)| !h.is_empty()) {
        let mut groups: BTreeMap<(Option<u32>, u32), Group> = BTreeMap::new();
        let mut all = Group::default();
        for h in handed {
            groups.entry((h.node, h.step)).or_default().add(h);
            all.add(h);
        }
        let mut order: Vec<_> = groups.iter().collect();
        order.sort_by(|a, b| b.1.n.cmp(&a.1.n).then(a.0.cmp(b.0)));
        let _ = writeln!(md, "## {row}\n\n{} of {episodes} episodes handed over with a prediction.\n", handed.len());
        md.push_str("| handover at | step | episodes | to | J predicted | realised rest | success % | outside % |\n");
        md.push_str("| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: |\n");
        md.push_str(&all.line("all", ""));
        for ((node, step), g) in order.iter().take(NODES_SHOWN) {
            let label = node.map_or("off the tree".to_string(), |n| format!("node {n}"));
            md.push_str(&g.line(&label, &step.to_string()));
        }
        if order.len() > NODES_SHOWN {
            let shown: Vec<(Option<u32>, u32)> = order[..NODES_SHOWN].iter().map(|(key, _)| **key).collect();
            let mut rest = Group::default();
            for h in handed.iter().filter(|h| !shown.contains(&(h.node, h.step))) {
                rest.add(h);
            }
            md.push_str(&rest.line(&format!("{} other places", order.len() - NODES_SHOWN), ""));
        }
        md.push('\n');
    }
    Some(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn handed(node: Option<u32>, step: u32, predicted: f64, realised: f64, outcome: Outcome) -> Handed {
        Handed { node, step, policy: if step == 4 { "a".into() } else { "b".into() }, predicted, realised, outcome }
    }

    #[test]
    fn groups_by_node_most_used_first_with_means_and_intervals() {
        let rows = vec![
            (
                "tree".to_string(),
                5,
                vec![
                    handed(Some(7), 4, 10.0, 12.0, Outcome::Goal),
                    handed(None, 2, 30.0, 100.0, Outcome::Outside),
                    handed(Some(7), 4, 10.0, 8.0, Outcome::Goal),
                ],
            ),
            ("robust".to_string(), 5, vec![]),
        ];
        let md = handovers_md(&rows, 100.0).unwrap();
        assert!(md.contains("## tree\n\n3 of 5 episodes handed over with a prediction."), "{md}");
        assert!(!md.contains("## robust"), "rows without handovers are left out: {md}");
        // All: predicted 50/3, realised 40 with s = √(((12−40)² + (100−40)² + (8−40)²)/2) = √2696.
        let half = 1.959_963_984_540_054 * (2696.0f64 / 3.0).sqrt();
        assert!(md.contains(&format!("| all |  | 3 | a (67 %) | 16.7 | 40.0 ± {half:.1} | 66.67 | 33.33 |")), "{md}");
        // Node 7 (two episodes, s = √8) comes before the off-tree handover (one, no spread).
        let node = md.find("| node 7 | 4 | 2 | a | 10.0 | 10.0 ± 3.9 | 100.00 | 0.00 |").expect("node 7's line");
        let off = md.find("| off the tree | 2 | 1 | b | 30.0 | 100.0 ± 0.0 | 0.00 | 100.00 |").expect("the off-tree line");
        assert!(node < off, "{md}");
        assert_eq!(handovers_md(&rows[1..], 100.0), None);
    }

    #[test]
    fn the_logged_records_give_the_same_handovers() {
        let record = EpisodeRecord {
            episode: 0,
            theta: 0.0,
            steps: 9,
            cost: 9.0,
            outcome: "goal".into(),
            switched_to: Some("a".into()),
            switch_step: Some(4),
            switch_node: Some(7),
            switch_predicted: Some(5.5),
            switch_spent: Some(4.0),
            policy_changes: None,
        };
        let replanned =
            EpisodeRecord { switch_step: None, switch_node: None, switch_predicted: None, switch_spent: None, ..record.clone() };
        assert_eq!(handed_of_records(&[record, replanned]), vec![handed(Some(7), 4, 5.5, 5.0, Outcome::Goal)]);
    }
}
