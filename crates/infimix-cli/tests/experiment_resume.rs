//! `infimix experiment ... --resume`: an experiment interrupted after some of
//! its runs (killed with SIGKILL, or its checkpoint cut to its first k runs,
//! the state a kill leaves since every run is saved atomically as it finishes)
//! and resumed writes the same result files as an uninterrupted one; a
//! checkpoint of other settings is refused. Also: the thesis's algorithm
//! driven through state files (ask/tell) ends exactly as `solve`.
//!
//! Tiny repeat counts and budgets keep these quick in debug builds.

use infimix::problems::Problem;
use infimix::problems::himmelblau::Himmelblau;
use std::fs;
use std::path::Path;

mod common;
use common::infimix;

/// Runs `infimix experiment <args> --out <out>` (with `--resume` if asked).
fn experiment(args: &[&str], out: &Path, resume: bool) {
    let mut c = infimix();
    c.arg("experiment").args(args).arg("--out").arg(out);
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

/// The same command with other settings is refused, naming the checkpoint's
/// settings, and leaves the checkpoint as it was.
fn refuses_other_settings(args: &[&str], out: &Path) {
    let ck = out.join("checkpoint.json");
    let before = fs::read(&ck).unwrap();
    let o = infimix()
        .arg("experiment")
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("--resume")
        .output()
        .unwrap();
    assert!(!o.status.success(), "{args:?} was not refused");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("other settings") && err.contains("checkpoint.json"),
        "{err}"
    );
    assert_eq!(fs::read(&ck).unwrap(), before);
}

/// The number of runs saved in a runs checkpoint.
fn saved_runs(path: &Path) -> usize {
    let v: serde_json::Value = serde_json::from_slice(&fs::read(path).unwrap()).unwrap();
    v["done"].as_array().unwrap().len()
}

/// Keeps the first `k` finished runs of a runs checkpoint.
fn cut_checkpoint(path: &Path, k: usize) {
    let mut v: serde_json::Value = serde_json::from_slice(&fs::read(path).unwrap()).unwrap();
    let done = v["done"].as_array_mut().unwrap();
    assert!(done.len() > k);
    done.truncate(k);
    fs::write(path, serde_json::to_vec(&v).unwrap()).unwrap();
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

/// A JSON file without its timing fields (wall-clock seconds).
fn json_without_timing(path: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !k.contains("seconds"));
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = serde_json::from_slice(&fs::read(path).unwrap()).unwrap();
    strip(&mut v);
    v
}

/// A CSV file without its `seconds` column.
fn csv_without_timing(path: &Path) -> String {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "seconds").unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(line.as_bytes());
        let rec = r.records().next().unwrap().unwrap();
        let kept: Vec<&str> = rec
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != col)
            .map(|(_, f)| f)
            .collect();
        out.push_str(&kept.join("|"));
        out.push('\n');
    }
    out
}

#[test]
fn clustering_resumed_writes_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c2d");
    let args = [
        "clustering-2d",
        "--repeats",
        "3",
        "--sweeps",
        "4",
        "--seed",
        "5",
    ];
    experiment(&args, &out, false);
    // No timing in these: every file is compared byte for byte.
    let files = [
        "summary.md",
        "summary.json",
        "repeats.csv",
        "report.html",
        "trace-thesis.png",
        "scatter-default.png",
    ];
    let reference = read(&out, &files);
    let html = String::from_utf8_lossy(&reference[3].1).to_string();
    for needle in ["<svg", "infimix 0.", "seed", "--repeats 3", "<table"] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
    for k in [0, 2] {
        cut_checkpoint(&out.join("checkpoint.json"), k);
        experiment(&args, &out, true);
        same_files(
            &out,
            &reference,
            &format!("after resuming from {k} repeats"),
        );
        assert_eq!(saved_runs(&out.join("checkpoint.json")), 3);
    }
    // Resuming a finished experiment runs nothing and writes the same files.
    experiment(&args, &out, true);
    same_files(&out, &reference, "after resuming a finished experiment");
    let mut other = args;
    other[2] = "4";
    refuses_other_settings(&other, &out);
}

/// Starts `infimix experiment <args>` slowed down after every saved run, and
/// kills it with SIGKILL once `runs` runs are saved.
fn experiment_and_kill(args: &[&str], out: &Path, runs: usize) {
    let ck = out.join("checkpoint.json");
    let mut all: Vec<&std::ffi::OsStr> = vec![std::ffi::OsStr::new("experiment")];
    all.extend(args.iter().map(std::ffi::OsStr::new));
    all.extend([
        std::ffi::OsStr::new("--out"),
        out.as_os_str(),
        std::ffi::OsStr::new("--resume"),
    ]);
    common::run_and_kill(&all, 500, 300, || ck.exists() && saved_runs(&ck) >= runs);
}

#[test]
fn himmelblau_thesis_killed_and_resumed_ends_identical() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "himmelblau-thesis",
        "--seeds",
        "3",
        "--iterations",
        "3",
        "--samples",
        "40",
        "--sweeps",
        "4",
        "--budget",
        "3000",
    ];
    let files = ["summary.md", "summary.json", "runs.csv", "report.html"];
    let uninterrupted = dir.path().join("uninterrupted");
    experiment(&args, &uninterrupted, false);
    let reference = read(&uninterrupted, &files);
    let html = String::from_utf8_lossy(&reference[3].1).to_string();
    assert!(html.contains("<svg") && html.contains("alpha_0 = 15"));
    for png in [
        "thesis-alpha10.png",
        "thesis-alpha15.png",
        "thesis-alpha11.png",
    ] {
        assert!(uninterrupted.join(png).is_file(), "{png}");
    }
    // Killed after 2 of its 12 runs, then after 6, then resumed to the end.
    let out = dir.path().join("killed");
    experiment_and_kill(&args, &out, 2);
    experiment_and_kill(&args, &out, 6);
    let saved = saved_runs(&out.join("checkpoint.json"));
    assert!((6..12).contains(&saved), "{saved} runs saved");
    experiment(&args, &out, true);
    same_files(&out, &reference, "after kill and resume");
    let mut other = args;
    other[2] = "2";
    refuses_other_settings(&other, &out);
}

#[test]
fn comparison_resumed_writes_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("comparison");
    let args = [
        "comparison",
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
    experiment(&args, &out, false);
    let json = json_without_timing(&out.join("comparison.json"));
    let hb = csv_without_timing(&out.join("himmelblau.csv"));
    let cec = csv_without_timing(&out.join("cec2013.csv"));
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("CEC 2013") && html.contains("hireps:4"));
    assert!(out.join("figures/comparison-himmelblau.png").is_file());
    for k in [0, 3] {
        cut_checkpoint(&out.join("checkpoint.json"), k);
        experiment(&args, &out, true);
        assert_eq!(
            json_without_timing(&out.join("comparison.json")),
            json,
            "{k}"
        );
        assert_eq!(csv_without_timing(&out.join("himmelblau.csv")), hb, "{k}");
        assert_eq!(csv_without_timing(&out.join("cec2013.csv")), cec, "{k}");
    }
    let mut other = args;
    other[2] = "reps";
    refuses_other_settings(&other, &out);
}

#[test]
fn robot_skills_resumed_writes_the_same_results() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let args = [
        "robot-skills",
        "--algos",
        "reps,hireps",
        "--tasks",
        "arm-reach",
        "--seeds",
        "2",
    ];
    experiment(&args, &out, false);
    let json = json_without_timing(&out.join("runs.json"));
    let csv = csv_without_timing(&out.join("runs.csv"));
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("elbow up"));
    assert!(out.join("robot-arm-reach.png").is_file());
    cut_checkpoint(&out.join("checkpoint.json"), 1);
    experiment(&args, &out, true);
    assert_eq!(json_without_timing(&out.join("runs.json")), json);
    assert_eq!(csv_without_timing(&out.join("runs.csv")), csv);
    let mut other = args;
    other[6] = "3";
    refuses_other_settings(&other, &out);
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
