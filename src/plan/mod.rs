//! The search over discrete histories: a struct-of-arrays tree, UCT with costs, the outcome
//! counts behind the posterior, the Bayesian (and rollout) leaf, and the policies deployed from
//! a finished tree.

mod deploy;
#[cfg(test)]
mod line;
mod posterior;
mod refine;
mod search;
mod tree;

pub use deploy::{Deployed, Handoff, Replanner};
pub use posterior::{LeafChoice, best_policy, expected_j, posterior, weighted_visits};
pub use refine::{RefineInput, refine_cell};
pub use search::{SearchInput, search};
pub use tree::{Action, EdgeRecord, NO_ACTION, NodeId, NodeRecord, Obs, ROOT, Tree};
