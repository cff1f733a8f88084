//! The command line's end-to-end tests, one test binary with a module per part (each named after
//! what it tests): linking one binary per file was the longest part of
//! CI's build. `cargo test --test cli MODULE::` runs one module.

mod common;

mod asktell;
mod commands;
mod experiment_resume;
mod outputs;
mod sizes;
