//! The experiments and benchmarks of infimix, as library code: the thesis's
//! experiments reproduced next to infimix's defaults, the baselines, the
//! robot-skill tasks, the CEC 2013 niching benchmark and the demo.
//!
//! Each is a function of its settings (a clap `Args` struct, so the
//! `infimix` command line embeds them as they are) and a [`Reporter`] for
//! progress; it writes its tables, figures and report into its output
//! directory. Every experiment is a list of independent runs (repeats,
//! seeds), which go through [`run_resumable`]: each finished run is saved to
//! `OUT/checkpoint.cbor`, so that `--resume` after a crash or a kill runs only
//! the missing ones and ends with the results of an uninterrupted experiment.
//! Every run goes through the library's one run loop,
//! [`infimix::search::session::Session`].

pub mod args;
pub mod clustering;
pub mod clustering_real;
pub mod comparison;
pub mod demo;
pub mod himmelblau;
pub mod niching;
pub mod robot_skills;

use anyhow::{Context as _, Result, anyhow, bail};
use infimix_io::state::RunsCheckpoint;
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::fmt::Write as _;
use std::path::Path;

/// A progress bar: what an experiment tells of its progress.
pub trait Progress: Send + Sync {
    /// Sets the position (steps done).
    fn set_position(&self, pos: u64);
    /// Adds `n` steps done.
    fn inc(&self, n: u64);
    /// Sets the message shown beside the bar.
    fn set_message(&self, msg: String);
    /// Removes the bar.
    fn finish(&self);
}

/// Makes progress bars: the command line draws them on standard error, tests
/// and quiet runs use [`Silent`].
pub trait Reporter: Sync {
    /// A bar of `len` steps labelled `what`.
    fn bar(&self, len: u64, what: &str) -> Box<dyn Progress>;
}

/// No progress bars.
pub struct Silent;

impl Progress for Silent {
    fn set_position(&self, _: u64) {}
    fn inc(&self, _: u64) {}
    fn set_message(&self, _: String) {}
    fn finish(&self) {}
}

impl Reporter for Silent {
    fn bar(&self, _: u64, _: &str) -> Box<dyn Progress> {
        Box::new(Silent)
    }
}

/// A rayon pool of `threads` workers (all cores when `None`).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        b = b.num_threads(t);
    }
    b.build().context("could not start the worker threads")
}

/// Creates the output directory `out`.
pub fn create_out(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))
}

/// The error unless `n` (a count of seeds, runs or repeats given as `--flag`) is
/// at least 1.
pub fn at_least_one(flag: &str, n: u64) -> Result<()> {
    if n == 0 {
        bail!("--{flag} must be at least 1");
    }
    Ok(())
}

/// Where the runs of an experiment are saved as they finish, and whether the
/// experiment resumes from them (see [`run_resumable`]).
pub struct Checkpoint<'a> {
    /// The output directory: the runs go to `OUT/checkpoint.cbor`.
    pub out: &'a Path,
    /// Run only the runs not saved yet.
    pub resume: bool,
    /// What the runs are, e.g. `experiment himmelblau`.
    pub kind: &'a str,
    /// The settings that determine the list of jobs and their results.
    pub key: serde_json::Value,
}

/// Runs `jobs` in parallel (on the current rayon pool) and returns their
/// results in the order of `jobs`, whatever order they finish in, with a
/// progress bar of `reporter` counting the runs done.
///
/// Every finished run is saved at once to `OUT/checkpoint.cbor`, a
/// [`RunsCheckpoint`] of `(job index, result)` pairs written atomically, under
/// the checkpoint's `kind` and `key`. With `resume`, the runs already in the
/// checkpoint are not run again; a checkpoint of another kind or key is refused
/// with an error that says so. Runs are deterministic functions of their job,
/// so a resumed experiment ends with the results of an uninterrupted one.
pub fn run_resumable<J, T>(
    checkpoint: Checkpoint<'_>,
    jobs: &[J],
    reporter: &dyn Reporter,
    run: impl Fn(&J) -> Result<T> + Sync,
) -> Result<Vec<T>>
where
    J: Sync,
    T: Serialize + DeserializeOwned + Send,
{
    let Checkpoint {
        out,
        resume,
        kind,
        key,
    } = checkpoint;
    let ck_path = &out.join("checkpoint.cbor");
    let bar = reporter.bar(jobs.len() as u64, "runs");
    let (ck, lock) = RunsCheckpoint::<(usize, T)>::open(ck_path, resume, kind, &key)?;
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
    let ck = std::sync::Mutex::new((ck, lock));
    todo.par_iter().try_for_each(|&i| -> Result<()> {
        let r = run(&jobs[i])?;
        {
            let mut guard = ck.lock().map_err(|_| anyhow!("a run panicked"))?;
            let (ck, lock) = &mut *guard;
            ck.done.push((i, r));
            ck.save(lock)?;
        }
        bar.inc(1);
        Ok(())
    })?;
    bar.finish();
    let mut slots: Vec<Option<T>> = (0..jobs.len()).map(|_| None).collect();
    for (i, r) in ck
        .into_inner()
        .map_err(|_| anyhow!("a run panicked"))?
        .0
        .done
    {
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

/// The median of `v` (the mean of the middle two for an even count), `None`
/// when it is empty.
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resumable_runs_come_back_in_job_order_and_skip_saved_ones() {
        let dir = tempfile::tempdir().unwrap();
        let ck = dir.path().join("checkpoint.cbor");
        let at = |resume: bool, key: &serde_json::Value| Checkpoint {
            out: dir.path(),
            resume,
            kind: "test",
            key: key.clone(),
        };
        let jobs: Vec<u64> = (0..6).collect();
        let key = serde_json::json!({ "n": 6 });
        let square = |j: &u64| -> Result<u64> { Ok(j * j) };
        let all = run_resumable(at(false, &key), &jobs, &Silent, square).unwrap();
        assert_eq!(all, vec![0, 1, 4, 9, 16, 25]);
        // Keep two saved runs; resuming runs only the other four.
        let (mut c, mut lock) =
            RunsCheckpoint::<(usize, u64)>::open(&ck, true, "test", &key).unwrap();
        c.done.truncate(2);
        c.save(&mut lock).unwrap();
        // While this process holds the checkpoint, a second run of it is refused.
        let e = run_resumable(at(true, &key), &jobs, &Silent, square).unwrap_err();
        assert!(e.to_string().contains("another process holds"), "{e}");
        drop(lock);
        let kept: Vec<usize> = c.done.iter().map(|d| d.0).collect();
        let ran = std::sync::Mutex::new(Vec::new());
        let again = run_resumable(at(true, &key), &jobs, &Silent, |j| {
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
            at(true, &serde_json::json!({ "n": 7 })),
            &jobs,
            &Silent,
            square,
        )
        .unwrap_err();
        assert!(e.to_string().contains("other settings"), "{e}");
    }

    #[test]
    fn non_finite_results_survive_a_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let jobs = [f64::NEG_INFINITY, f64::NAN, 1.5];
        let at = |resume: bool| Checkpoint {
            out: dir.path(),
            resume,
            kind: "t",
            key: serde_json::json!({}),
        };
        run_resumable(at(false), &jobs, &Silent, |v| Ok(*v)).unwrap();
        let back = run_resumable(at(true), &jobs, &Silent, |_| -> Result<f64> {
            panic!("every run is saved")
        })
        .unwrap();
        assert_eq!(back[0], f64::NEG_INFINITY);
        assert!(back[1].is_nan());
        assert_eq!(back[2], 1.5);
    }
}
