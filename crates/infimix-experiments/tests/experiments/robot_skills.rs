//! `experiment robot-skills` on the two-link arm with two seeds: the files it
//! writes, and dp-reps finding both elbow classes where REPS finds one.

use super::common;
use common::{args_out, csv_records, is_png, json};
use infimix_experiments::Silent;
use infimix_experiments::robot_skills;
use std::fs;

#[test]
fn dp_reps_finds_both_arm_postures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let flags = [
        "--algos",
        "dp-reps,reps",
        "--tasks",
        "arm-reach",
        "--seeds",
        "2",
    ];
    robot_skills::run(&args_out(&flags, &out), &Silent).unwrap();
    let runs = json(&out.join("runs.json"));
    let runs = runs.as_array().unwrap();
    assert_eq!(runs.len(), 2 * 2);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["task"], "arm-reach");
        assert_eq!(r["algorithm"], ["dp-reps", "reps"][i / 2], "{r}");
        assert_eq!(r["seed"], (i % 2) as u64, "{r}");
        assert!(r["evaluations"].as_u64().unwrap() <= 50_000, "{r}");
        let found: Vec<bool> = r["found"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f.as_bool().unwrap())
            .collect();
        assert_eq!(found.len(), 2, "elbow up and elbow down");
        let classes = found.iter().filter(|&&f| f).count();
        if r["algorithm"] == "dp-reps" {
            assert_eq!(classes, 2, "{r}");
            assert_eq!(r["poor"], 0, "{r}");
        } else {
            assert_eq!(classes, 1, "one Gaussian, one posture: {r}");
        }
        for s in r["solutions"].as_array().unwrap() {
            assert_eq!(s["x"].as_array().unwrap().len(), 2, "{s}");
        }
    }
    let csv = csv_records(&out.join("runs.csv"));
    let col = csv[0].iter().position(|h| h == "classes_found").unwrap();
    let found: Vec<&str> = csv[1..].iter().map(|r| r[col].as_str()).collect();
    assert_eq!(found, ["2", "2", "1", "1"]);
    is_png(&out.join("robot-arm-reach.png"));
    let md = fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("arm-reach") && md.contains("dp-reps"), "{md}");
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("elbow up") && html.contains("elbow down"));
}

#[test]
fn unknown_tasks_and_algorithms_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    for (flags, needle) in [
        (vec!["--tasks", "arm-reach,nope"], "unknown task 'nope'"),
        (
            vec!["--algos", "dp-reps,nope", "--tasks", "arm-reach"],
            "nope",
        ),
        (vec!["--seeds", "0"], "--seeds must be at least 1"),
    ] {
        let e = robot_skills::run(&args_out(&flags, &out), &Silent).unwrap_err();
        assert!(format!("{e:#}").contains(needle), "{flags:?}: {e:#}");
    }
}
