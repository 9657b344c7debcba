//! Evaluation: episodes of any controller under one simulation standard, and their tallies.

mod episode;
mod tally;
mod trajectory;

pub use episode::{EpisodeResult, EvalJob, EvalOutput, Switch, evaluate_rows};
pub use tally::{BinTally, Tally, wilson};
pub use trajectory::{OnDiscrete, OnState, trajectory};
