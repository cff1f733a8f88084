//! Finds all four zeros of Himmelblau's function with `dp-reps`, through the
//! library: a problem, an algorithm built from its hyperparameters and a seed,
//! and the run loop.
//!
//! ```sh
//! cargo run --release --example solve_himmelblau
//! ```

use infimix::prelude::*;
use infimix::problems::himmelblau::Himmelblau;

fn main() -> infimix::Result<()> {
    let problem = Himmelblau::new();
    // dp-reps with its defaults; any field can be changed before `build`.
    let mut algorithm = DpRepsParams::default().build(problem.bounds().clone(), 1)?;
    // At most 50 000 evaluations; the run stops earlier when dp-reps reports
    // that its explorations find nothing new.
    let result = run(&mut algorithm, &problem, &RunOptions::budget(50_000))?;
    println!(
        "{} evaluations, {} iterations, stopped: {}",
        result.evaluations,
        result.iterations,
        StopReason::describe_all(&result.stop_reasons)
    );
    for s in &result.solutions {
        println!(
            "x = ({:>9.6}, {:>9.6})  f = {:.2e}",
            s.x[0], s.x[1], -s.reward
        );
    }
    Ok(())
}
