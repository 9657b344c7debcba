//! The typed scenario: what a `scenarios/*.toml` file may say. Every struct denies unknown
//! fields, so a typo is an error, never a silently ignored setting.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One resolved experiment: model, prior, learners, trees, evaluation and the master seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name; used in the default run directory and in goldens.
    pub name: String,
    /// Master seed: every random stream is derived from it.
    pub seed: u64,
    pub model: ModelSpec,
    pub costs: Costs,
    pub theta: ThetaSpec,
    /// Bin edges per state dimension, for models with a continuous state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_grid: Option<StateGridSpec>,
    #[serde(default)]
    pub learners: BTreeMap<String, LearnerSpec>,
    #[serde(default)]
    pub fixed_policies: BTreeMap<String, FixedPolicySpec>,
    #[serde(default)]
    pub mirrors: BTreeMap<String, MirrorSpec>,
    #[serde(default)]
    pub policy_sets: BTreeMap<String, Vec<String>>,
    pub jtables: JTableSpec,
    #[serde(default)]
    pub trees: BTreeMap<String, TreeSpec>,
    #[serde(default)]
    pub replanners: BTreeMap<String, ReplanSpec>,
    pub evaluation: EvalSpec,
    /// Budget overrides by profile name (`ci`, `quick`, `paper`), as written in the file.
    /// Empty once resolved: the resolved scenario is what gets hashed and logged.
    #[serde(default, skip_serializing)]
    pub profiles: BTreeMap<String, toml::Table>,
}

/// Which model, with its own parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ModelSpec {
    /// The tiger problem: θ < 0.5 means the tiger is behind the left door.
    Tiger {
        /// Probability that listening hears the tiger's true side.
        listen_accuracy: f64,
    },
    /// A corridor where θ selects which of three "fast" actions moves forward.
    Chain {
        /// Cells from the start (0) to the goal.
        length: u32,
        /// Probability that `crawl` moves forward one cell, whatever θ is.
        crawl_success: f64,
        /// Cost of the `probe` action, which shows θ for one step.
        probe_cost: f64,
    },
    /// The 2-D peg-in-hole task in rapier2d-f64; θ shifts the hole horizontally (metres).
    PegInHole(Box<super::peg::PegParams>),
}

/// Cost of a transition by how it ends. Stochastic shortest path: no discount.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Costs {
    /// A transition that stays inside S and does not reach the goal.
    pub step: f64,
    /// A transition that reaches the goal (ends the episode).
    pub goal: f64,
    /// A transition that leaves S (ends the episode).
    pub outside: f64,
}

/// θ's prior b0 and the grid of cells the J tables and counts are kept on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThetaSpec {
    pub prior: Prior,
    pub grid: ThetaGridSpec,
}

/// A distribution over θ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Prior {
    Uniform { low: f64, high: f64 },
    Points { points: Vec<f64>, weights: Vec<f64> },
}

/// Cell edges: cell i is [edges[i], edges[i+1]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThetaGridSpec {
    pub edges: Vec<f64>,
}

/// Bin edges of each state dimension (inner edges; values below the first edge fall in bin 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateGridSpec {
    pub axes: Vec<AxisSpec>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    pub name: String,
    pub edges: Vec<f64>,
    /// The axis flips sign under the model's mirror map (its edges must be symmetric).
    #[serde(default)]
    pub mirror: bool,
}

/// Which initial-state distribution of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Initial {
    /// The fixed evaluation start s0.
    Start,
    /// The model's training distribution (covers the states a policy may meet).
    Train,
}

/// A robust Q-learner; it produces the policy of the same name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerSpec {
    /// θ is drawn from this belief at the start of every episode.
    pub belief: Prior,
    pub initial: Initial,
    pub episodes: u32,
    pub step_cap: u32,
    /// Exploration probability, linear in the episode index.
    pub epsilon: Linear,
    /// Learning rate, linear in the episode index (plain Q-learning only).
    pub alpha: Linear,
    pub method: LearnMethod,
    /// Which actions the learned policy's argmin runs over in each state. `all`, the default
    /// and the paper's greedy policy, lets an untried action's Q = 0 read as free, so in a state
    /// the learner saw only a few times the policy takes an action it never tried (issue 10,
    /// finding 6: π^n's up/down 2-cycles). `tried` keeps to the actions tried there (all of them
    /// where none was). The default is left out of the canonical form, so scenarios without the
    /// key hash as before.
    #[serde(default, skip_serializing_if = "GreedyOver::is_all")]
    pub greedy_over: GreedyOver,
    /// Each episode first takes k uniformly random actions from its `initial` start, k uniform
    /// in 0..=random_prefix, learning from them as from any transition; the step cap counts
    /// only the steps after them (as J's `random_prefix`). A `train` start never touches the
    /// workpiece, so without a prefix the learner sees the pressed and tilted states a tree
    /// hands over in only where its own ε-greedy path goes (issue 10: robust-left's J there
    /// reads improper). 0, the default, is no prefix and no draw; it is left out of the
    /// canonical form, so scenarios without the key hash as before.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub random_prefix: u32,
}

/// The actions a learned policy's argmin runs over.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GreedyOver {
    #[default]
    All,
    Tried,
}

impl GreedyOver {
    fn is_all(&self) -> bool {
        *self == GreedyOver::All
    }
}

/// How a learner turns θ-sampled experience into Q.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LearnMethod {
    /// Plain robust Q-learning, the paper's method: one TD update per transition.
    Q,
    /// Certainty equivalence (PEG_IN_HOLE.md §2.11): count θ-sampled transitions per
    /// (s, u, s'), and every `resolve_every` episodes re-solve Q on the estimated model by
    /// Gauss-Seidel sweeps over visited (s, u) in index order (at most `max_sweeps`, until the
    /// largest change is below `tolerance`). Unvisited (s, u) stay 0, which keeps exploring.
    Ce {
        resolve_every: u32,
        max_sweeps: u32,
        tolerance: f64,
        /// What the re-solve after the last episode assumes of the actions never tried (see
        /// [`LastSolve`]). The default is left out of the canonical form, so scenarios without
        /// the key hash as before.
        #[serde(default, skip_serializing_if = "LastSolve::is_optimistic")]
        last_solve: LastSolve,
    },
}

/// The certainty-equivalence learner's last re-solve. `optimistic`, the default, is every other
/// re-solve: an untried (s, u) reads Q = 0, which is what makes the learner explore, but it also
/// makes every state with an untried action read as free to the states that lead there, so the
/// final greedy policy steers towards the parts of the model it knows least. `tried` exploits:
/// the last re-solve takes each successor's minimum over the actions tried there only, values a
/// successor never acted from at the largest transition cost the learner has seen (leaving S,
/// once it has been seen), and the learned policy's argmin runs over the tried actions
/// (`greedy_over = "tried"` implied), so the policy keeps to what it has tried.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LastSolve {
    #[default]
    Optimistic,
    Tried,
}

impl LastSolve {
    fn is_optimistic(&self) -> bool {
        *self == LastSolve::Optimistic
    }
}

/// A value that moves linearly from `start` (first episode) to `end` (last episode).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Linear {
    pub start: f64,
    pub end: f64,
}

/// A stationary policy written out by hand, in one of two forms: `actions`, one action name per
/// discrete state (small models), or `rules` over the state grid's bins with an `otherwise`
/// action (models with a `[state_grid]`, whose states are too many to list). Empty fields are not
/// serialised, so a scenario written in the first form hashes as it did before rules existed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedPolicySpec {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub actions: Vec<String>,
    /// First match wins; a state no rule matches takes `otherwise`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rules: Vec<BinRule>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub otherwise: Option<String>,
}

/// "Do `action` where every listed axis's bin lies wholly above (or below) a value." Each value
/// must be one of that axis's edges, so a rule is exact on the grid: a bin is either inside or
/// outside it, never cut.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinRule {
    pub action: String,
    /// Axis name → edge: the state's bin on that axis starts at or above the edge.
    #[serde(default)]
    pub above: BTreeMap<String, f64>,
    /// Axis name → edge: the state's bin on that axis ends at or below the edge.
    #[serde(default)]
    pub below: BTreeMap<String, f64>,
}

/// The mirror image of another policy (the model must declare a mirror map).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorSpec {
    pub of: String,
}

/// How J tables are estimated: every-visit Monte Carlo per θ cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JTableSpec {
    pub episodes_per_cell: u32,
    pub step_cap: u32,
    pub initial: Initial,
    /// Added to the cost-to-go of an episode cut at the step cap (the paper counts such a run
    /// as improper: 1e5 for the peg; 0 keeps the truncated sum).
    pub truncated_cost: f64,
    pub fallback: Fallback,
    /// Each J episode first takes k uniformly random actions from its `initial` start, k uniform
    /// in 0..=random_prefix, and only the policy's steps after them count (the step cap is the
    /// policy's). With `initial = "start"` and the deepest tree's D, J's visits fall where a tree
    /// hands over: states up to D actions from s0 (issue 10, finding 4). 0, the default, is no
    /// prefix; it is left out of the canonical form, so scenarios without the key hash as before.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub random_prefix: u32,
    /// Pseudo-visits at the fallback value in every entry: J = (Σ cost-to-go + a·fallback) /
    /// (visits + a), so an entry of few visits leans toward the fallback and an unvisited one is
    /// the fallback exactly. The leaf rule takes a minimum over policies and nodes, and the
    /// minimum of many means of a few visits each is biased low (the winner's curse: a tree hands
    /// over where a few lucky episodes made J cheap; issue 10, step 3). 0, the default, is the
    /// plain mean; it is left out of the canonical form, so scenarios without the key hash as
    /// before.
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub fallback_visits: f64,
    /// An entry its own cell's J episodes never visited takes the visit-weighted mean of the
    /// adjacent θ cells' entries for the same state when they have visits; the fallback only
    /// when neither has. The leaf rule weighs every cell by the posterior, and a cell of small
    /// posterior whose episodes rarely reach a state near the hole would otherwise add its
    /// posterior × 1e5 to a handover J predicts right for the other cells (issue 10, step 3).
    /// false, the default, is left out of the canonical form, so scenarios without the key hash
    /// as before.
    #[serde(default, skip_serializing_if = "is_false")]
    pub borrow_adjacent: bool,
    /// Every member's J episodes draw from one stream per (θ cell, episode), not one per member:
    /// the same θ, start and random prefix for all members (common random numbers), and in a
    /// refinement round the same walk through a pilot to the same handover. A leaf rule that
    /// compares members' J at a state then compares them on the same episodes, so a failure that
    /// θ alone decides (every member of M fails at Θ's ends) adds the same 1e5 term to each
    /// instead of independent noise that swamps their step costs (issue 10, finding 3). false,
    /// the default, keeps one stream per member and is left out of the canonical form, so
    /// scenarios without the key hash as before.
    #[serde(default, skip_serializing_if = "is_false")]
    pub common_draws: bool,
    /// More J episodes where the trees hand over (issue 10): in each round every Bayesian-leaf
    /// tree is searched on the J tables so far (a pilot, the tree's own spec and streams), and
    /// each member of its policy set runs `episodes` episodes per θ cell that follow the pilot's
    /// deployment and hand over to that member; their visits after the handover join the
    /// member's table. So J tables depend on `[trees]` and `evaluation.start` when this is set.
    /// Absent, the default, is left out of the canonical form: scenarios without it hash as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<RefineSpec>,
}

/// The J stage's refinement rounds (see [`JTableSpec::refine`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefineSpec {
    /// Pilot searches, each followed by J episodes along its deployment. 0 is no refinement
    /// (a profile's way to leave out the base's; it then hashes as a scenario without the table).
    pub rounds: u32,
    /// J episodes per (tree, member of its set, θ cell) and round.
    pub episodes: u32,
    /// How an episode follows the pilot before it hands over. `deployment`, the default (left
    /// out of the canonical form), plays the pilot as π^p_D does: its greedy action at every
    /// node. `visits` draws each action in proportion to the pilot's visits of it, so the
    /// episodes cover what the search explored, as often as it explored it, and correct the
    /// entries the next search will lean on, not only the ones this pilot deploys to.
    #[serde(default, skip_serializing_if = "is_deployment")]
    pub follow: Follow,
    /// Simulations of each pilot search. A pilot only has to show where its tree hands over,
    /// not choose the deployed action, and its visit shares settle long before the tree's own
    /// budget is spent, so a fraction of that budget buys most of the refinement for a fraction
    /// of its cost (issue 11). Absent, the default, is the tree's own `simulations`, and is left
    /// out of the canonical form: scenarios without it hash as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pilot_simulations: Option<u32>,
    /// Refinement visits at which an entry takes the refinement's own mean, not the mean over
    /// its estimate and refinement visits. The estimate reaches a handover state's bin mostly
    /// from random prefixes, along other continuous states than a tree's; where the trees'
    /// own paths have visited a bin this often, their costs-to-go alone say what a handover
    /// there costs (issue 10, node 502's pessimistic J). 0, the default, is the joined mean,
    /// and is left out of the canonical form: scenarios without it hash as before.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub replace_from: u32,
    /// The trees that pilot, by name (each with a Bayesian leaf). A member's J table is shared
    /// by every tree over a set that holds it, so the entries one tree's handovers correct serve
    /// the others too, and a pilot whose tree gains nothing from them is a full search spent for
    /// nothing (issue 11; docs/calibration.md, step 17). Absent, the default, is every tree with
    /// a Bayesian leaf, and is left out of the canonical form: scenarios without it hash as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pilots: Option<Vec<String>>,
}

/// See [`RefineSpec::follow`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Follow {
    #[default]
    Deployment,
    Visits,
}

fn is_deployment(f: &Follow) -> bool {
    *f == Follow::Deployment
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

fn is_zero_f64(x: &f64) -> bool {
    *x == 0.0
}

/// The J value of a (policy, cell, state) that no J-table episode visited.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fallback {
    /// step cap × step cost: the cost of an episode that never ends.
    Cap,
    /// min_u Q(s, u) from the policy's own Q table (a mirror reads its original's table
    /// mirrored); fixed policies have none and use `cap`.
    Q,
    /// truncated_cost + step cap × step cost: what a J episode cut at the cap costs, so a
    /// state no J episode saw is never cheaper than one that failed (issue 10, finding 1: `cap`
    /// and `q` both read unseen states as cheap, and the search hands over there). Last: the
    /// scenario digest encodes a variant by its position.
    Improper,
}

/// One search tree from the evaluation start s0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeSpec {
    pub policy_set: String,
    /// Depth D ≥ 1: nodes at depth D are valued by the leaf rule.
    pub depth: u32,
    pub simulations: u32,
    /// UCT exploration constant, in cost units.
    pub uct_c: f64,
    /// Dirichlet prior weight e per discrete outcome (> 0).
    pub dirichlet_e: f64,
    /// α > 0: each θ cell's outcome likelihood at an edge has the prior α·p̄ (the vector
    /// hyperparameter the paper names), p̄ the edge's outcome frequencies pooled over all cells
    /// (with e per outcome): likelihood_i(o) = (v_i(o) + α·p̄(o)) / (n_i + α). A cell the edge
    /// never saw then reads p̄, which says nothing about it, where the scalar e reads it as
    /// 1/K — evidence against it — and makes a node's first visit a point mass on the sampled
    /// cell (issue 10, finding 7). 0, the default, is the scalar prior; it is left out of the
    /// canonical form, so scenarios without the key hash as before.
    #[serde(default, skip_serializing_if = "is_zero_f64")]
    pub dirichlet_pooled: f64,
    pub condition: Condition,
    pub leaf: LeafSpec,
    /// Simulations that choose their paths one after another (each steering away from the
    /// paths still pending, by a deterministic virtual loss) before any is backed up, so their
    /// rollouts run in parallel; backups apply in index order. 1, the default, is the sequential
    /// search; it is left out of the canonical form, so scenarios without the key hash as before.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub batch: u32,
    /// What a simulation backs up into the edges of its path. `mean`, the default (left out of
    /// the canonical form), is UCT's running mean of the sampled cost-to-go, as in the paper.
    /// `best` backs up, above the path's last edge, the edge's cost plus the child's best Q over
    /// its tried actions at that moment: a branch whose first samples met bad continuations is
    /// valued by its best continuation once one is found, not by the mean over the exploration
    /// (issue 10: p4-M2's root prices `down` at Q 2,191 as the mean over 91 visits, while
    /// continuations below it are valued ≈ 18, and so sends 199,858 simulations to a no-op).
    #[serde(default, skip_serializing_if = "is_mean")]
    pub backup: Backup,
}

/// See [`TreeSpec::backup`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backup {
    #[default]
    Mean,
    Best,
}

fn is_mean(b: &Backup) -> bool {
    *b == Backup::Mean
}

fn one() -> u32 {
    1
}

fn is_one(n: &u32) -> bool {
    *n == 1
}

/// What the outcome counts behind the posterior are conditioned on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// The discrete history (one count table per tree edge), as in the paper.
    History,
    /// Counts pooled by (current discrete state, action) across the tree.
    State,
}

/// How a new node and a depth-D node are valued.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LeafSpec {
    /// min over π ∈ M of Σ_i Pr(θ_i | h, v) J[π][i][s].
    Bayes,
    /// BAMCP-style: the cost of rolling `policy` out from the leaf, capped at `step_cap` steps.
    Rollout { policy: String, step_cap: u32 },
}

/// Robust replanning: re-choose the best π ∈ M by the tree's posterior at every step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplanSpec {
    /// The tree whose policy set and counts supply the posterior.
    pub tree: String,
}

/// How every row of Table 1 is evaluated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSpec {
    /// Names of policies, trees (their deployed π^p_D) and replanners.
    pub policies: Vec<String>,
    pub episodes: u32,
    pub step_cap: u32,
    /// θ of each episode; one stream shared by every row.
    pub theta: Prior,
    pub start: Initial,
    /// Edges of the per-θ bins; default: the θ grid's cells.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bins: Option<Vec<f64>>,
    /// Which rows and θ values `tenon run` draws in figure1 (peg-in-hole only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub figure1: Option<Figure1Spec>,
    /// Published numbers to print beside rows of Table 1, by row name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub reference: BTreeMap<String, ReferenceRow>,
}

/// Figure 1: one panel per (row, θ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Figure1Spec {
    pub policies: Vec<String>,
    pub theta: Vec<f64>,
}

/// A published Table 1 row (percentages and mean steps of the successes) and the colour its
/// policy has in the published figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceRow {
    pub label: String,
    pub success_pct: f64,
    pub outside_pct: f64,
    pub over_pct: f64,
    pub mean_steps: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<String>,
}

impl Scenario {
    /// Every policy name, in a fixed order: learners, fixed policies, mirrors.
    pub fn policy_names(&self) -> Vec<&str> {
        self.learners.keys().chain(self.fixed_policies.keys()).chain(self.mirrors.keys()).map(String::as_str).collect()
    }
}
