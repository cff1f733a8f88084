//! The library's integration tests, one test binary with a module per part (each named after
//! what it tests): linking one binary per file was the longest part of
//! CI's build. `cargo test --test library MODULE::` runs one module.

mod common;

mod baselines;
mod cec2013;
mod dist_sampling;
mod dp_reps;
mod gibbs;
mod gibbs_enumeration;
mod persist;
mod quantised;
mod registry;
mod reps;
mod robot_tasks;
mod session;
mod vi;
