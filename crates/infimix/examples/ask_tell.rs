//! Drives an algorithm through ask/tell with an objective of your own (here a
//! closure; it could be a simulator or a lab), saves the run half-way as a
//! state file's text, restores it and continues to exactly the same end.
//!
//! ```sh
//! cargo run --release --example ask_tell
//! ```

use infimix::prelude::*;

/// Two equal peaks, at (-1, 0) and (1, 0): the reward (maximised).
fn reward(x: &[f64]) -> f64 {
    let d2 = |c: f64| (x[0] - c).powi(2) + x[1].powi(2);
    (-d2(-1.0)).exp().max((-d2(1.0)).exp())
}

fn main() -> infimix::Result<()> {
    let bounds = Bounds::cube(2, -3.0, 3.0)?;
    // The algorithm by name, as `--algo` and run files name it.
    let algorithm: AlgorithmParams = "dp-reps".parse()?;
    let mut session = Session::new(
        algorithm.build(bounds.clone(), 7)?,
        RunOptions::budget(20_000),
    )?;
    let config = RunConfig {
        algorithm,
        seed: 7,
        ..RunConfig::default()
    };
    let mut saved = None;
    loop {
        let batch = session.ask()?;
        if batch.is_empty() {
            break;
        }
        let rewards: Vec<f64> = batch.iter().map(|x| reward(x)).collect();
        session.tell(&rewards)?;
        if session.iterations() == 5 {
            // What `infimix init/ask/tell` and checkpoints write.
            saved =
                Some(StateFile::new(config.clone(), bounds.clone(), session.clone()).to_text()?);
        }
    }
    // The saved run, restored and continued, ends where the run ended.
    let mut restored =
        StateFile::from_text(saved.unwrap_or_default().as_bytes(), "the saved run")?.session;
    restored.run(
        &mut |xs: &[Vec<f64>]| Ok(xs.iter().map(|x| reward(x)).collect()),
        &mut |_: &Session, _: &TellOutcome| Ok(std::ops::ControlFlow::Continue(())),
    )?;
    assert_eq!(restored.result("two peaks"), session.result("two peaks"));
    println!("{} evaluations; solutions:", session.evaluations());
    for s in session.solutions() {
        println!(
            "x = ({:>8.5}, {:>8.5})  reward = {:.6}",
            s.x[0], s.x[1], s.reward
        );
    }
    Ok(())
}
