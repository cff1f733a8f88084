//! `infimix bench <name>`: benchmarks that print or write figures.

pub mod cluster;

use super::Context;
use clap::Subcommand;

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum Bench {
    /// The CEC 2013 niching benchmark: every (problem, run) pair to exactly MaxFEs
    /// evaluations, scored by the official procedure (peak ratio, success rate).
    Niching(infimix_experiments::niching::Args),
    /// Time a Dirichlet-process mixture fit on synthetic data (one JSON line).
    Cluster(cluster::Args),
}

/// Runs a benchmark.
pub fn run(ctx: &Context, bench: Bench) -> anyhow::Result<()> {
    match bench {
        Bench::Niching(args) => infimix_experiments::niching::run(&args, &ctx.bars()),
        Bench::Cluster(args) => cluster::run(ctx, args),
    }
}
