//! `bench niching` on CEC 2013 problem 1 with two runs: the protocol's exact
//! budget, the official scores and the files; the algorithm from a run file.

use super::common;
use common::{args_out, csv_records, is_png, json};
use infimix_experiments::Silent;
use infimix_experiments::niching;
use std::fs;

#[test]
fn dp_reps_scores_a_full_peak_ratio_on_problem_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("niching");
    niching::run(
        &args_out(&["--problems", "1", "--runs", "2"], &out),
        &Silent,
    )
    .unwrap();
    let j = json(&out.join("niching.json"));
    assert_eq!(j["algorithm"], "dp-reps");
    assert_eq!(j["runs"], 2);
    let p = &j["problems"][0];
    assert_eq!(p["problem"], 1);
    assert_eq!(p["n_global_optima"], 2);
    assert_eq!(
        p["peak_ratio"],
        serde_json::json!([1.0, 1.0, 1.0, 1.0, 1.0])
    );
    assert_eq!(
        p["success_rate"],
        serde_json::json!([1.0, 1.0, 1.0, 1.0, 1.0])
    );
    let runs = j["runs_detail"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["run"], i as u64);
        // Every run spends exactly the problem's MaxFEs.
        assert_eq!(r["evaluations"], 50_000, "{r}");
        assert_eq!(r["found"], serde_json::json!([2, 2, 2, 2, 2]), "{r}");
    }
    let csv = csv_records(&out.join("niching.csv"));
    assert_eq!(csv[0], ["problem", "epsilon", "peak_ratio", "success_rate"]);
    assert_eq!(csv.len(), 1 + 5, "one row per accuracy level");
    is_png(&out.join("niching.png"));
    let md = fs::read_to_string(out.join("niching.md")).unwrap();
    assert!(
        md.contains("**infimix dp-reps** (1 problems) | **1.000**"),
        "{md}"
    );
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("peak ratio"));
}

/// `--config` takes the algorithm and its hyperparameters from a run file's
/// [algorithm] table (grouped keys); a file without one is refused.
#[test]
fn the_algorithm_comes_from_a_run_file() {
    let dir = tempfile::tempdir().unwrap();
    let run_file = dir.path().join("reps.toml");
    fs::write(
        &run_file,
        "budget = 7\n[algorithm]\nname = \"reps\"\npopulation = 30\n\
         [algorithm.convergence]\nstd_tolerance = 1e-6\n",
    )
    .unwrap();
    let out = dir.path().join("niching");
    let flags = ["--problems", "1", "--runs", "1", "--config"];
    let mut all = flags.to_vec();
    all.push(run_file.to_str().unwrap());
    niching::run(&args_out(&all, &out), &Silent).unwrap();
    let j = json(&out.join("niching.json"));
    assert_eq!(j["algorithm"], "reps");
    // The run file's budget is not the benchmark's: MaxFEs still.
    assert_eq!(j["runs_detail"][0]["evaluations"], 50_000);

    fs::write(&run_file, "seed = 3\n").unwrap();
    let e = niching::run(&args_out(&all, &dir.path().join("x")), &Silent).unwrap_err();
    assert!(format!("{e:#}").contains("no [algorithm] table"), "{e:#}");
    fs::write(
        &run_file,
        "[algorithm]\nname = \"reps\"\nstd_tolerance = 1e-6\n",
    )
    .unwrap();
    let e = niching::run(&args_out(&all, &dir.path().join("x")), &Silent).unwrap_err();
    assert!(
        format!("{e:#}").contains("[algorithm.convergence]"),
        "{e:#}"
    );
}

#[test]
fn bad_problem_lists_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (problems, needle) in [
        ("0", "must lie within 1-20"),
        ("3-2", "runs backwards; write 2-3"),
        ("x", "'x' is not a number or range"),
        (",", "--problems is empty"),
    ] {
        let a = args_out(&["--problems", problems], &dir.path().join("n"));
        let e = niching::run(&a, &Silent).unwrap_err();
        assert!(format!("{e:#}").contains(needle), "{problems}: {e:#}");
    }
}
