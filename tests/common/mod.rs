//! Fixtures shared by the integration tests: one seeded generator, scenarios (built-in
//! or parsed from text), the `trajred` binary and scratch folders. Each test crate uses
//! the part it needs.
#![allow(dead_code, unused_imports)]

mod cli;
mod rng;
mod scenarios;

pub use cli::{bin, scratch, BIN};
pub use rng::Rng;
pub use scenarios::{
    built_in, built_in_names, built_in_text, built_ins, clearance_from_q, parse, LOCAL_MINIMUM,
};
