//! `infimix experiment ... --resume` through the process: an experiment
//! killed with SIGKILL after some of its runs and resumed writes the files of
//! an uninterrupted one; a checkpoint of other settings is refused with a
//! non-zero exit and a message on standard error. Also: the thesis's
//! algorithm driven through state files (ask/tell) ends exactly as `solve`.
//!
//! What resuming does to each experiment's results is tested on the library,
//! in `crates/infimix-experiments/tests/experiments/resume.rs`.

use infimix::problems::Problem;
use infimix::problems::himmelblau::Himmelblau;
use std::ffi::OsStr;
use std::fs;
use std::path::Path;

use super::common;
use common::{Watch, infimix, saved_runs, saved_runs_in};

/// Runs `infimix <args> --out <out>` (with `--resume` if asked).
fn experiment(args: &[&str], out: &Path, resume: bool) {
    let mut c = infimix();
    c.args(args).arg("--out").arg(out);
    if resume {
        c.arg("--resume");
    }
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The same command with other settings is refused: it exits with status 1,
/// says why on standard error (naming the checkpoint), writes nothing on
/// standard output and leaves the checkpoint as it was.
fn refuses_other_settings(args: &[&str], out: &Path) {
    let ck = out.join("checkpoint.cbor");
    let before = fs::read(&ck).unwrap();
    let o = infimix()
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("--resume")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{args:?} was not refused");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ")
            && err.contains("other settings")
            && err.contains(&ck.display().to_string()),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(o.stdout.is_empty());
    assert_eq!(fs::read(&ck).unwrap(), before);
}

fn read(dir: &Path, files: &[&str]) -> Vec<(String, Vec<u8>)> {
    files
        .iter()
        .map(|f| (f.to_string(), fs::read(dir.join(f)).unwrap()))
        .collect()
}

/// Asserts that `files` in `dir` are byte for byte `reference`.
fn same_files(dir: &Path, reference: &[(String, Vec<u8>)], what: &str) {
    for (f, bytes) in reference {
        let now = fs::read(dir.join(f)).unwrap();
        assert!(now == *bytes, "{f} differs {what}");
    }
}

/// Starts `infimix <args> --out <out> --resume` on one worker
/// thread, and kills it with SIGKILL once `runs` runs are saved.
fn experiment_and_kill(args: &[&str], out: &Path, runs: usize) {
    let mut all: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    all.extend([OsStr::new("--out"), out.as_os_str(), OsStr::new("--resume")]);
    let mut watch = Watch::new(&out.join("checkpoint.cbor"));
    // One run at a time: what is left after the kill does not depend on the
    // number of cores.
    common::run_and_kill(&all, &[("RAYON_NUM_THREADS", "1")], || {
        watch
            .changed()
            .is_some_and(|bytes| saved_runs_in(&bytes) >= runs)
    });
}

/// Killed after 2 of its 12 runs, then after 6, and resumed (on every core),
/// the experiment writes the files of an uninterrupted run, byte for byte.
#[test]
fn himmelblau_thesis_killed_and_resumed_ends_identical() {
    let dir = tempfile::tempdir().unwrap();
    // 9 runs of the thesis's algorithm (3 alpha_0 x 3 seeds), each about a
    // tenth of a second in a debug build, then 3 short dp-reps runs: after
    // the 6th, 3 thesis runs are left to do, far more than the kill takes.
    let args = [
        "experiment",
        "himmelblau-thesis",
        "--seeds",
        "3",
        "--iterations",
        "20",
        "--samples",
        "200",
        "--sweeps",
        "10",
        "--budget",
        "3000",
    ];
    let files = [
        "summary.md",
        "summary.json",
        "runs.csv",
        "report.html",
        "thesis-alpha10.png",
        "thesis-alpha15.png",
        "thesis-alpha11.png",
    ];
    // The same directory name for both, since the command is in the report.
    let uninterrupted = dir.path().join("a/out");
    experiment(&args, &uninterrupted, false);
    let reference = read(&uninterrupted, &files);
    let html = String::from_utf8_lossy(&reference[3].1).to_string();
    assert!(html.contains("<svg") && html.contains("alpha_0 = 15"));
    let out = dir.path().join("b/out");
    experiment_and_kill(&args, &out, 2);
    let saved = saved_runs(&out.join("checkpoint.cbor"));
    assert!((2..6).contains(&saved), "{saved} runs saved");
    experiment_and_kill(&args, &out, 6);
    let saved = saved_runs(&out.join("checkpoint.cbor"));
    assert!((6..12).contains(&saved), "{saved} runs saved");
    assert!(
        !out.join("summary.md").exists(),
        "the killed runs wrote results"
    );
    experiment(&args, &out, true);
    assert_eq!(saved_runs(&out.join("checkpoint.cbor")), 12);
    same_files(&out, &reference, "after kill and resume");
    let mut other = args;
    other[3] = "2";
    refuses_other_settings(&other, &out);
}

/// A checkpoint cut to its first runs (the state a kill leaves) is resumed
/// through the command line of every experiment and of `bench niching`, and
/// other settings are refused.
#[test]
fn every_experiment_resumes_from_a_cut_checkpoint_and_refuses_other_settings() {
    let dir = tempfile::tempdir().unwrap();
    // (command, runs kept, the flag's value to change, another value)
    let cases: [(&[&str], usize, usize, &str); 6] = [
        (
            &[
                "experiment",
                "clustering-2d",
                "--repeats",
                "3",
                "--sweeps",
                "4",
            ],
            2,
            3,
            "4",
        ),
        (
            &[
                "experiment",
                "clustering-4d",
                "--repeats",
                "3",
                "--sweeps",
                "4",
            ],
            2,
            5,
            "5",
        ),
        (
            &[
                "experiment",
                "himmelblau",
                "--seeds",
                "2",
                "--budget",
                "5000",
            ],
            1,
            5,
            "6000",
        ),
        (
            &[
                "experiment",
                "comparison",
                "--algos",
                "reps",
                "--seeds",
                "2",
                "--budget",
                "2000",
                "--problems",
                "none",
            ],
            1,
            3,
            "hireps",
        ),
        (
            &[
                "experiment",
                "robot-skills",
                "--algos",
                "reps",
                "--tasks",
                "arm-reach",
                "--seeds",
                "2",
            ],
            1,
            7,
            "3",
        ),
        (
            &["bench", "niching", "--problems", "1", "--runs", "2"],
            1,
            5,
            "3",
        ),
    ];
    for (i, (args, k, flag, other_value)) in cases.into_iter().enumerate() {
        let out = dir.path().join(i.to_string());
        experiment(args, &out, false);
        let ck = out.join("checkpoint.cbor");
        let runs = saved_runs(&ck);
        common::cut_checkpoint(&ck, k);
        experiment(args, &out, true);
        assert_eq!(saved_runs(&ck), runs, "{args:?}");
        let mut other = args.to_vec();
        other[flag] = other_value;
        refuses_other_settings(&other, &out);
    }
}

/// The thesis's algorithm driven through a state file (every step saved and
/// read back by another process) ends bit for bit as `solve` in one process.
#[test]
fn dp_reps_thesis_through_state_files_equals_solve() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("thesis.toml");
    fs::write(
        &config,
        "problem = \"himmelblau\"\nseed = 3\n\n[algorithm]\nname = \"dp-reps-thesis\"\n\
         samples = 60\nsweeps = 8\niterations = 6\n",
    )
    .unwrap();
    let state = dir.path().join("run.json");
    infimix()
        .args(["init", "--state"])
        .arg(&state)
        .arg("--config")
        .arg(&config)
        .assert()
        .success();
    let p = Himmelblau::new();
    let rewards = dir.path().join("r.csv");
    for _ in 0..100 {
        let out = infimix()
            .arg("ask")
            .arg("--state")
            .arg(&state)
            .output()
            .unwrap();
        assert!(out.status.success());
        let batch = String::from_utf8(out.stdout).unwrap();
        if batch.is_empty() {
            break;
        }
        let mut r = String::new();
        for line in batch.lines() {
            let x: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
            r.push_str(&format!("{:.16e}\n", p.evaluate(&x)));
        }
        fs::write(&rewards, r).unwrap();
        infimix()
            .arg("tell")
            .arg("--state")
            .arg(&state)
            .arg("--rewards")
            .arg(&rewards)
            .assert()
            .success();
    }
    let out = infimix()
        .args(["status", "--json", "--state"])
        .arg(&state)
        .output()
        .unwrap();
    let st: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(st["finished"], true);
    let json = dir.path().join("solve.json");
    infimix()
        .arg("solve")
        .arg("--config")
        .arg(&config)
        .arg("--json")
        .arg(&json)
        .assert()
        .success();
    let solved: serde_json::Value = serde_json::from_slice(&fs::read(&json).unwrap()).unwrap();
    assert!(!st["solutions"].as_array().unwrap().is_empty());
    assert_eq!(st["solutions"], solved["solutions"]);
    assert_eq!(st["evaluations"], solved["evaluations"]);
    assert_eq!(st["iteration"], solved["iterations"]);
}
