//! `infimix experiment <name>`: the experiments that reproduce the thesis.
//! One module per family of experiments.
//!
//! Every experiment is a list of independent runs (repeats, seeds). They go
//! through [`run_resumable`], which saves each finished run to
//! `OUT/checkpoint.json`, so that `--resume` after a crash or a kill runs only
//! the missing ones and ends with the results of an uninterrupted experiment.

pub mod clustering;
pub mod comparison;
pub mod himmelblau;
pub mod robot_skills;

use super::Context;
use crate::state_file::RunsCheckpoint;
use anyhow::{Result, anyhow, bail};
use clap::Subcommand;
use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fmt::Write as _;
use std::path::Path;

/// The experiments.
#[derive(Debug, Subcommand)]
pub enum Experiment {
    /// Thesis 5.1.1 / 6.1: six 2-D unit-covariance clusters (Table 5.1), n = 100,
    /// Gibbs sampler with the thesis prior and with infimix's default prior.
    #[command(name = "clustering-2d")]
    Clustering2d(clustering::Args),
    /// Thesis 5.1.2 / 6.2: four 4-D unit-covariance clusters (Table 5.1), n = 200,
    /// Gibbs sampler with the thesis prior and with infimix's default prior.
    #[command(name = "clustering-4d")]
    Clustering4d(clustering::Args),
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
    match exp {
        Experiment::Clustering2d(args) => clustering::run(ctx, clustering::Problem::TwoD, args),
        Experiment::Clustering4d(args) => clustering::run(ctx, clustering::Problem::FourD, args),
        Experiment::HimmelblauThesis(args) => himmelblau::run_thesis(ctx, args),
        Experiment::Himmelblau(args) => himmelblau::run_dp(ctx, args),
        Experiment::Comparison(args) => comparison::run(ctx, args),
        Experiment::RobotSkills(args) => robot_skills::run_robot_skills(ctx, args),
    }
}

/// Runs `jobs` in parallel (on the current rayon pool) and returns their
/// results in the order of `jobs`, whatever order they finish in.
///
/// Every finished run is saved at once to `ck_path`, a [`RunsCheckpoint`] of
/// `(job index, result)` pairs written atomically, under `kind` and `key` (the
/// settings that determine the list of jobs and their results). With `resume`,
/// the runs already in the checkpoint are not run again; a checkpoint of
/// another kind or key is refused with an error that says so. Runs are
/// deterministic functions of their job, so a resumed experiment ends with the
/// results of an uninterrupted one. `bar` counts the runs done.
pub fn run_resumable<J, T>(
    ck_path: &Path,
    resume: bool,
    kind: &str,
    key: serde_json::Value,
    jobs: &[J],
    bar: &ProgressBar,
    run: impl Fn(&J) -> Result<T> + Sync,
) -> Result<Vec<T>>
where
    J: Sync,
    T: Serialize + DeserializeOwned + Send,
{
    let ck = RunsCheckpoint::<(usize, T)>::open(ck_path, resume, kind, key)?;
    let mut done = vec![false; jobs.len()];
    for (i, _) in &ck.done {
        if *i >= jobs.len() || done[*i] {
            bail!(
                "{} is damaged (run {i} is out of range or saved twice); remove it to start anew",
                ck_path.display()
            );
        }
        done[*i] = true;
    }
    let todo: Vec<usize> = (0..jobs.len()).filter(|&i| !done[i]).collect();
    bar.set_position((jobs.len() - todo.len()) as u64);
    let ck = std::sync::Mutex::new(ck);
    todo.par_iter().try_for_each(|&i| -> Result<()> {
        let r = run(&jobs[i])?;
        {
            let mut ck = ck.lock().map_err(|_| anyhow!("a run panicked"))?;
            ck.done.push((i, r));
            ck.save(ck_path)?;
        }
        bar.inc(1);
        // A test hook: slow the runs down so that a test can kill the
        // experiment between checkpoints (tests/experiment_resume.rs).
        if let Some(ms) = std::env::var("INFIMIX_TEST_CHECKPOINT_DELAY_MS")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            std::thread::sleep(std::time::Duration::from_millis(ms));
        }
        Ok(())
    })?;
    let mut slots: Vec<Option<T>> = (0..jobs.len()).map(|_| None).collect();
    for (i, r) in ck.into_inner().map_err(|_| anyhow!("a run panicked"))?.done {
        slots[i] = Some(r);
    }
    slots
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or_else(|| anyhow!("run {i} is missing from the checkpoint")))
        .collect()
}

/// Appends a Markdown table to `md`.
pub fn md_table(md: &mut String, header: &[&str], rows: &[Vec<String>]) -> std::fmt::Result {
    writeln!(md, "| {} |", header.join(" | "))?;
    writeln!(md, "|{}", "---|".repeat(header.len()))?;
    for r in rows {
        writeln!(md, "| {} |", r.join(" | "))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resumable_runs_come_back_in_job_order_and_skip_saved_ones() {
        let dir = tempfile::tempdir().unwrap();
        let ck = dir.path().join("checkpoint.json");
        let jobs: Vec<u64> = (0..6).collect();
        let key = serde_json::json!({ "n": 6 });
        let bar = ProgressBar::hidden();
        let square = |j: &u64| -> Result<u64> { Ok(j * j) };
        let all = run_resumable(&ck, false, "test", key.clone(), &jobs, &bar, square).unwrap();
        assert_eq!(all, vec![0, 1, 4, 9, 16, 25]);
        // Keep two saved runs; resuming runs only the other four.
        let mut c: RunsCheckpoint<(usize, u64)> =
            RunsCheckpoint::open(&ck, true, "test", key.clone()).unwrap();
        c.done.truncate(2);
        c.save(&ck).unwrap();
        let kept: Vec<usize> = c.done.iter().map(|d| d.0).collect();
        let ran = std::sync::Mutex::new(Vec::new());
        let again = run_resumable(&ck, true, "test", key.clone(), &jobs, &bar, |j| {
            ran.lock().unwrap().push(*j as usize);
            Ok(j * j)
        })
        .unwrap();
        assert_eq!(again, all);
        let ran = ran.into_inner().unwrap();
        assert_eq!(ran.len(), 4);
        assert!(ran.iter().all(|j| !kept.contains(j)));
        // Other settings are refused.
        let e = run_resumable(
            &ck,
            true,
            "test",
            serde_json::json!({ "n": 7 }),
            &jobs,
            &bar,
            square,
        )
        .unwrap_err();
        assert!(e.to_string().contains("other settings"), "{e}");
    }
}
