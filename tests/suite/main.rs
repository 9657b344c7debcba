//! tenon's integration tests, one binary with a module per concern.

mod audit;
mod cli;
mod common;
mod corrupt;
mod crash;
mod determinism;
mod exact;
mod golden;
mod peg;
mod properties;
mod refine;
mod scenario_errors;
mod shards;
mod tidy;
