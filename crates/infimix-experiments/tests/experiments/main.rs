//! The experiments' integration tests, one test binary with a module per part (each named after
//! what it tests): linking one binary per file was the longest part of
//! CI's build. `cargo test --test experiments MODULE::` runs one module.

mod common;

mod clustering;
mod clustering_real;
mod comparison;
mod demo;
mod himmelblau;
mod niching;
mod resume;
mod robot_skills;
