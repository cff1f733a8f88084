//! `infimix demo`: `dp-reps` finds all four zeros of the Himmelblau function.

use crate::Reporter;
use anyhow::{Context as _, Result};
use clap::Parser;
use infimix::linalg::euclidean as dist;
use infimix::metrics::niching::optima_reached;
use infimix::problems::Problem;
use infimix::problems::himmelblau::Himmelblau;
use infimix::search::algorithms::dp_reps::{DpReps, DpRepsParams};
use infimix::search::ask_tell::AskTell;
use infimix::search::session::{
    Evaluate, FinalBatch, ProblemEvaluator, RunOptions, Session, TellOutcome,
};
use infimix_io::figures as plot;
use infimix_io::figures::landscape::{Landscape, Snapshot};
use std::ops::ControlFlow;
use std::path::PathBuf;

/// Arguments of `infimix demo`.
#[derive(Debug, Parser)]
#[command(
    about = "Demo: infinite-mixture REPS finds all four zeros of the Himmelblau function",
    long_about = "Run dp-reps on the Himmelblau function (reward -f on [-6, 6]^2) with the \
built-in defaults, print the solutions next to the four true zeros, and draw the landscape with \
the samples and the mixture's components at a few iterations."
)]
pub struct Args {
    /// Seed of the run.
    #[arg(long, short, default_value_t = 0)]
    pub seed: u64,
    /// The most evaluations.
    #[arg(long, short, default_value_t = 50_000)]
    pub budget: usize,
    /// Where to write the picture.
    #[arg(long, default_value = "out/demo/demo.png")]
    pub plot: PathBuf,
}

/// `infimix demo`.
pub fn run(args: &Args, reporter: &dyn Reporter) -> Result<()> {
    // The picture's directory is made, and its path checked, before the run.
    if let Some(dir) = args.plot.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    infimix_io::write::check_outputs(
        &[("--plot", Some(&args.plot))],
        &[("--plot", plot::FIGURE_EXTENSIONS)],
        &[],
    )?;
    let problem = Himmelblau::new();
    let algo = DpRepsParams::default().build(problem.bounds().clone(), args.seed)?;
    let options = RunOptions {
        final_batch: FinalBatch::Skip,
        ..RunOptions::budget(args.budget)
    };
    let mut session = Session::new(algo, options)?;
    let bar = reporter.bar(args.budget as u64, "evaluations");
    let shots = [1usize, 4, 12];
    let mut snapshots = Vec::new();
    // The points of the last batch, for the pictures.
    let samples = std::cell::RefCell::new(Vec::<[f64; 2]>::new());
    let mut evaluator = |xs: &[Vec<f64>]| {
        *samples.borrow_mut() = xs.iter().map(|x| [x[0], x[1]]).collect();
        ProblemEvaluator::parallel(&problem).evaluate(xs)
    };
    let mut observer = |s: &Session<DpReps>, step: &TellOutcome| {
        if let TellOutcome::Iteration(diag) = step {
            bar.set_position(diag.evaluations as u64);
            bar.set_message(format!("{} modes", s.solutions().len()));
            if shots.contains(&diag.iteration) {
                snapshots.push(Snapshot {
                    title: format!(
                        "iteration {} ({} evaluations)",
                        diag.iteration, diag.evaluations
                    ),
                    samples: samples.borrow().clone(),
                    components: s.algorithm().components(),
                    solutions: s.solutions().iter().map(|s| [s.x[0], s.x[1]]).collect(),
                });
            }
        }
        Ok(ControlFlow::Continue(()))
    };
    session.run(&mut evaluator, &mut observer)?;
    bar.finish();
    let algo = session.algorithm();
    let solutions = algo.solutions();
    snapshots.push(Snapshot {
        title: format!("end ({} evaluations)", algo.evaluations()),
        samples: samples.into_inner(),
        components: algo.components(),
        solutions: solutions.iter().map(|s| [s.x[0], s.x[1]]).collect(),
    });
    println!(
        "dp-reps on himmelblau (seed {}): {} evaluations, {} iterations, {} solutions",
        args.seed,
        algo.evaluations(),
        algo.iteration(),
        solutions.len()
    );
    println!(
        "  true zero                     nearest solution                    distance    |f(x)|"
    );
    let zeros = problem.known_optima().unwrap_or_default();
    let found = optima_reached(&zeros, &solutions, 0.1, -1e-4);
    for z in &zeros {
        let near = solutions
            .iter()
            .min_by(|a, b| dist(&a.x, z).total_cmp(&dist(&b.x, z)));
        match near {
            Some(s) => {
                let dz = dist(&s.x, z);
                println!(
                    "  ({:>11.8}, {:>11.8})    ({:>11.8}, {:>11.8})    {:.2e}    {:.2e}",
                    z[0], z[1], s.x[0], s.x[1], dz, -s.reward
                );
            }
            None => println!("  ({:>11.8}, {:>11.8})    none", z[0], z[1]),
        }
    }
    println!("found {found} of {} zeros to |f| <= 1e-4", zeros.len());
    let fig = Landscape {
        title: format!(
            "dp-reps on Himmelblau (seed {}): {found} of 4 zeros found",
            args.seed
        ),
        problem: &problem,
        snapshots,
    };
    plot::save(&args.plot, &fig)?;
    println!("picture: {}", args.plot.display());
    Ok(())
}
