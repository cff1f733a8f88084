//! Every experiment resumed from a cut checkpoint (its first k runs: the state
//! a kill after k runs leaves, since every run is saved atomically as it
//! finishes) writes the files of an uninterrupted one, byte for byte where
//! they hold no wall-clock time; a checkpoint of other settings, of another
//! experiment or damaged is refused and left as it was.

use super::common;
use anyhow::Result;
use common::{
    args_out, csv_without_timing, cut_checkpoint, json_without_timing, read_files, same_files,
    saved_runs,
};
use infimix_experiments::clustering::{self, Problem};
use infimix_experiments::{Silent, comparison, himmelblau, niching, robot_skills};
use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

/// Runs an experiment with these flags, with `--resume` or without.
type Run<'a> = &'a dyn Fn(&[&str], bool) -> Result<()>;

fn with_resume<'a>(flags: &[&'a str], resume: bool) -> Vec<&'a str> {
    let mut all = flags.to_vec();
    if resume {
        all.push("--resume");
    }
    all
}

/// Every file under `dir`, by path.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files.extend(snapshot(&p));
        } else {
            files.insert(p.display().to_string(), fs::read(&p).unwrap());
        }
    }
    files
}

/// `flags` are refused with `--resume` on the checkpoint in `out` with an
/// error that names it and says why (`why`), and no file changes.
fn refused(run: Run, flags: &[&str], out: &Path, why: &str) {
    let before = snapshot(out);
    let e = run(flags, true).expect_err("resumed from a checkpoint of other settings");
    let msg = format!("{e:#}");
    assert!(
        msg.contains(why) && msg.contains("checkpoint.cbor"),
        "{flags:?}: {msg}"
    );
    assert!(
        snapshot(out) == before,
        "{flags:?} changed files in {}",
        out.display()
    );
}

/// Runs `flags`, then for each k cuts the checkpoint to its first k runs and
/// resumes, and calls `same` after every resume; returns the number of runs.
fn cut_and_resume(run: Run, flags: &[&str], out: &Path, ks: &[usize], same: &dyn Fn(&str)) {
    let ck = out.join("checkpoint.cbor");
    let runs = saved_runs(&ck);
    for &k in ks {
        cut_checkpoint(&ck, k);
        run(flags, true).unwrap();
        same(&format!("after resuming from {k} of {runs} runs"));
        assert_eq!(saved_runs(&ck), runs);
    }
}

#[test]
fn clustering() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c2d");
    let run = |flags: &[&str], resume: bool| {
        let a = args_out(&with_resume(flags, resume), &out);
        clustering::run(Problem::TwoD, &a, &Silent)
    };
    let flags = ["--repeats", "3", "--sweeps", "4", "--seed", "5"];
    run(&flags, false).unwrap();
    // No timing in these: every file is compared byte for byte.
    let files = [
        "summary.md",
        "summary.json",
        "repeats.csv",
        "report.html",
        "trace-thesis.png",
        "trace-data.png",
        "trace-learned.png",
        "scatter-thesis.png",
        "scatter-data.png",
        "scatter-learned.png",
    ];
    let reference = read_files(&out, &files);
    let same = |what: &str| same_files(&out, &reference, what);
    cut_and_resume(&run, &flags, &out, &[0, 2], &same);
    // Resuming a finished experiment runs nothing and writes the same files.
    run(&flags, true).unwrap();
    same("after resuming a finished experiment");
    for other in [
        ["--repeats", "4", "--sweeps", "4", "--seed", "5"],
        ["--repeats", "3", "--sweeps", "5", "--seed", "5"],
        ["--repeats", "3", "--sweeps", "4", "--seed", "6"],
    ] {
        refused(&run, &other, &out, "other settings");
    }
    refused(
        &run,
        &[
            "--repeats",
            "3",
            "--sweeps",
            "4",
            "--seed",
            "5",
            "--alpha",
            "2",
        ],
        &out,
        "other settings",
    );
    // The same repeats of the other clustering experiment are not these.
    let e = clustering::run(
        Problem::FourD,
        &args_out(&with_resume(&flags, true), &out),
        &Silent,
    )
    .unwrap_err();
    assert!(
        format!("{e:#}").contains("not a checkpoint of `experiment clustering-4d`"),
        "{e:#}"
    );
}

#[test]
fn himmelblau_thesis() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("thesis");
    let run = |flags: &[&str], resume: bool| {
        himmelblau::run_thesis(&args_out(&with_resume(flags, resume), &out), &Silent)
    };
    let flags = [
        "--seeds",
        "2",
        "--iterations",
        "3",
        "--samples",
        "40",
        "--sweeps",
        "4",
        "--budget",
        "3000",
    ];
    run(&flags, false).unwrap();
    let files = [
        "summary.md",
        "summary.json",
        "runs.csv",
        "report.html",
        "thesis-alpha10.png",
        "thesis-alpha15.png",
        "thesis-alpha11.png",
    ];
    let reference = read_files(&out, &files);
    let same = |what: &str| same_files(&out, &reference, what);
    // 8 runs: 3 alpha_0 x 2 seeds, then dp-reps's 2 seeds.
    cut_and_resume(&run, &flags, &out, &[0, 3, 7], &same);
    for (i, v) in [(1, "3"), (3, "4"), (5, "50"), (7, "5"), (9, "2000")] {
        let mut other = flags;
        other[i] = v;
        refused(&run, &other, &out, "other settings");
    }
}

#[test]
fn himmelblau_dp_reps() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("himmelblau");
    let run = |flags: &[&str], resume: bool| {
        himmelblau::run_dp(&args_out(&with_resume(flags, resume), &out), &Silent)
    };
    let flags = ["--seeds", "2", "--budget", "20000"];
    run(&flags, false).unwrap();
    // runs.json and summary.md hold the seconds of each run.
    let json = json_without_timing(&out.join("runs.json"));
    let reference = read_files(&out, &["evaluations.png"]);
    let same = |what: &str| {
        assert_eq!(json_without_timing(&out.join("runs.json")), json, "{what}");
        same_files(&out, &reference, what);
    };
    cut_and_resume(&run, &flags, &out, &[0, 1, 3], &same);
    refused(
        &run,
        &["--seeds", "3", "--budget", "20000"],
        &out,
        "other settings",
    );
    refused(&run, &["--seeds", "2"], &out, "other settings");
}

#[test]
fn comparison() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("comparison");
    let run = |flags: &[&str], resume: bool| {
        comparison::run(&args_out(&with_resume(flags, resume), &out), &Silent)
    };
    let flags = [
        "--algos",
        "reps,hireps:4",
        "--seeds",
        "2",
        "--budget",
        "3000",
        "--problems",
        "1",
        "--runs",
        "1",
    ];
    run(&flags, false).unwrap();
    let json = json_without_timing(&out.join("comparison.json"));
    let hb = csv_without_timing(&out.join("himmelblau.csv"));
    let cec = csv_without_timing(&out.join("cec2013.csv"));
    let reference = read_files(&out, &["figures/comparison-himmelblau.png"]);
    let same = |what: &str| {
        assert_eq!(
            json_without_timing(&out.join("comparison.json")),
            json,
            "{what}"
        );
        assert_eq!(
            csv_without_timing(&out.join("himmelblau.csv")),
            hb,
            "{what}"
        );
        assert_eq!(csv_without_timing(&out.join("cec2013.csv")), cec, "{what}");
        same_files(&out, &reference, what);
    };
    // 6 runs: 2 algorithms x 2 seeds on Himmelblau, then 2 x 1 on CEC 2013.
    cut_and_resume(&run, &flags, &out, &[0, 3, 5], &same);
    for (i, v) in [(1, "reps"), (3, "3"), (5, "2000"), (7, "2"), (9, "2")] {
        let mut other = flags;
        other[i] = v;
        refused(&run, &other, &out, "other settings");
    }
}

#[test]
fn robot_skills() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let run = |flags: &[&str], resume: bool| {
        robot_skills::run(&args_out(&with_resume(flags, resume), &out), &Silent)
    };
    let flags = [
        "--algos",
        "reps,hireps",
        "--tasks",
        "arm-reach",
        "--seeds",
        "2",
    ];
    run(&flags, false).unwrap();
    let json = json_without_timing(&out.join("runs.json"));
    let csv = csv_without_timing(&out.join("runs.csv"));
    let reference = read_files(&out, &["robot-arm-reach.png"]);
    let same = |what: &str| {
        assert_eq!(json_without_timing(&out.join("runs.json")), json, "{what}");
        assert_eq!(csv_without_timing(&out.join("runs.csv")), csv, "{what}");
        same_files(&out, &reference, what);
    };
    cut_and_resume(&run, &flags, &out, &[1, 3], &same);
    for (i, v) in [(1, "reps"), (3, "arm-reach:3"), (5, "3")] {
        let mut other = flags;
        other[i] = v;
        refused(&run, &other, &out, "other settings");
    }
}

#[test]
fn bench_niching() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("niching");
    let run = |flags: &[&str], resume: bool| {
        niching::run(&args_out(&with_resume(flags, resume), &out), &Silent)
    };
    let flags = ["--problems", "1", "--runs", "2"];
    run(&flags, false).unwrap();
    let json = json_without_timing(&out.join("niching.json"));
    let reference = read_files(&out, &["niching.csv"]);
    let same = |what: &str| {
        assert_eq!(
            json_without_timing(&out.join("niching.json")),
            json,
            "{what}"
        );
        same_files(&out, &reference, what);
    };
    cut_and_resume(&run, &flags, &out, &[1], &same);
    for other in [
        vec!["--problems", "1", "--runs", "3"],
        vec!["--problems", "1,2", "--runs", "2"],
        vec!["--problems", "1", "--runs", "2", "--seed", "1"],
        vec!["--problems", "1", "--runs", "2", "--algo", "reps"],
    ] {
        refused(&run, &other, &out, "other settings");
    }
}

/// A damaged checkpoint, or one of another experiment, is refused with the
/// file named and what to do; never a panic.
#[test]
fn foreign_and_damaged_checkpoints_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let flags = ["--seeds", "1", "--budget", "2000"];
    let run =
        |resume: bool| himmelblau::run_dp(&args_out(&with_resume(&flags, resume), &out), &Silent);
    run(false).unwrap();
    let ck = out.join("checkpoint.cbor");
    let good = fs::read(&ck).unwrap();
    let thesis = himmelblau::run_thesis(
        &args_out(
            &[
                "--seeds",
                "1",
                "--iterations",
                "2",
                "--samples",
                "20",
                "--sweeps",
                "2",
                "--budget",
                "2000",
                "--resume",
            ],
            &out,
        ),
        &Silent,
    )
    .unwrap_err();
    assert!(
        format!("{thesis:#}").contains("not a checkpoint of `experiment himmelblau-thesis`"),
        "{thesis:#}"
    );
    for (bytes, needle) in [
        (good[..good.len() / 2].to_vec(), "remove it to start anew"),
        (b"not cbor at all".to_vec(), "remove it to start anew"),
        (Vec::new(), "remove it to start anew"),
    ] {
        fs::write(&ck, &bytes).unwrap();
        let e = run(true).unwrap_err();
        let msg = format!("{e:#}");
        assert!(
            msg.contains("checkpoint.cbor") && msg.contains(needle),
            "{msg}"
        );
        assert_eq!(fs::read(&ck).unwrap(), bytes);
    }
    // Without --resume the checkpoint is replaced by a new run.
    run(false).unwrap();
    assert_eq!(saved_runs(&ck), 2);
}

/// A resumed experiment takes the saved runs from the checkpoint, not from
/// running them again: a saved result changed by hand shows in the output.
#[test]
fn resume_keeps_the_saved_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("himmelblau");
    let flags = ["--seeds", "1", "--budget", "2000"];
    let run =
        |resume: bool| himmelblau::run_dp(&args_out(&with_resume(&flags, resume), &out), &Silent);
    run(false).unwrap();
    let ck = out.join("checkpoint.cbor");
    let mut tree: ciborium::Value =
        ciborium::from_reader(fs::read(&ck).unwrap().as_slice()).unwrap();
    // done = [[job index, run], ...]; set the evaluations of one saved run.
    let done = tree
        .as_map_mut()
        .unwrap()
        .iter_mut()
        .find(|(k, _)| k.as_text() == Some("done"))
        .unwrap()
        .1
        .as_array_mut()
        .unwrap();
    assert_eq!(done.len(), 2);
    let pair = done[0].as_array_mut().unwrap();
    let job = usize::try_from(pair[0].as_integer().unwrap()).unwrap();
    let record = pair[1].as_map_mut().unwrap();
    let evaluations = record
        .iter_mut()
        .find(|(k, _)| k.as_text() == Some("evaluations"))
        .unwrap();
    evaluations.1 = ciborium::Value::Integer(12345.into());
    let mut bytes = Vec::new();
    ciborium::into_writer(&tree, &mut bytes).unwrap();
    fs::write(&ck, bytes).unwrap();
    run(true).unwrap();
    let runs = common::json(&out.join("runs.json"));
    assert_eq!(runs[job]["evaluations"], 12345);
    assert_ne!(runs[1 - job]["evaluations"], 12345);
}
