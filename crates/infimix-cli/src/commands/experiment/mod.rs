//! `infimix experiment <name>`: the experiments that reproduce the thesis
//! (in the `infimix-experiments` crate).

use super::Context;
use clap::Subcommand;
use infimix_experiments::{clustering, clustering_real, comparison, himmelblau, robot_skills};

/// The experiments.
#[derive(Debug, Subcommand)]
pub enum Experiment {
    /// Thesis 5.1.1 / 6.1: six 2-D unit-covariance clusters (Table 5.1), n = 100,
    /// Gibbs sampler with the thesis prior, the fixed data prior and the learned prior.
    #[command(name = "clustering-2d")]
    Clustering2d(clustering::Args),
    /// Thesis 5.1.2 / 6.2: four 4-D unit-covariance clusters (Table 5.1), n = 200,
    /// Gibbs sampler with the thesis prior, the fixed data prior and the learned prior.
    #[command(name = "clustering-4d")]
    Clustering4d(clustering::Args),
    /// The DP mixture with the defaults of `infimix cluster` on real data sets
    /// (from benchmarks/compare/clustering_real.py), against scikit-learn and mclust.
    #[command(name = "clustering-real")]
    ClusteringReal(clustering_real::Args),
    /// Thesis 5.2 / 6.3: the thesis's infinite-mixture REPS on Himmelblau with
    /// alpha_0 = 10, 15 and 11, next to dp-reps.
    #[command(name = "himmelblau-thesis")]
    HimmelblauThesis(himmelblau::ThesisArgs),
    /// dp-reps on Himmelblau and on rotated and shifted variants, many seeds:
    /// zeros found, evaluations needed, duplicates and false modes.
    #[command(name = "himmelblau")]
    Himmelblau(himmelblau::DpArgs),
    /// The baselines (reps, hireps, ladips) against dp-reps-thesis and dp-reps on
    /// Himmelblau and CEC 2013: optima found, evaluations, peak ratios.
    #[command(name = "comparison")]
    Comparison(comparison::Args),
    /// Robot-skill tasks with several solution classes (arm-reach, via-obstacle,
    /// via-obstacle:2, arm-reach:5): dp-reps against reps, hireps and ladips.
    #[command(name = "robot-skills")]
    RobotSkills(robot_skills::Args),
}

/// Runs an experiment.
pub fn run(ctx: &Context, exp: Experiment) -> anyhow::Result<()> {
    let bars = ctx.bars();
    match exp {
        Experiment::Clustering2d(args) => clustering::run(clustering::Problem::TwoD, &args, &bars),
        Experiment::Clustering4d(args) => clustering::run(clustering::Problem::FourD, &args, &bars),
        Experiment::ClusteringReal(args) => clustering_real::run(&args, &bars),
        Experiment::HimmelblauThesis(args) => himmelblau::run_thesis(&args, &bars),
        Experiment::Himmelblau(args) => himmelblau::run_dp(&args, &bars),
        Experiment::Comparison(args) => comparison::run(&args, &bars),
        Experiment::RobotSkills(args) => robot_skills::run(&args, &bars),
    }
}
