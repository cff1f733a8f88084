//! The Himmelblau experiments: `experiment himmelblau` (dp-reps over seeds, on
//! Himmelblau and its rotated and shifted variants) and `experiment
//! himmelblau-thesis` (the thesis's algorithm at three alpha_0 next to
//! dp-reps), with few seeds.

use super::common;
use common::{args_out, csv_records, is_png, json};
use infimix_experiments::Silent;
use infimix_experiments::himmelblau::{self, DpArgs, ThesisArgs};
use std::fs;

/// With the default budget, dp-reps reports all four zeros on both seeds of
/// Himmelblau and of its variants, each once, and nothing else.
#[test]
fn dp_reps_finds_all_four_zeros_on_every_seed_and_variant() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("himmelblau");
    let a: DpArgs = args_out(&["--seeds", "2"], &out);
    assert_eq!(a.budget, 50_000, "the default budget");
    himmelblau::run_dp(&a, &Silent).unwrap();
    let runs = json(&out.join("runs.json"));
    let runs = runs.as_array().unwrap();
    assert_eq!(runs.len(), 4, "2 seeds of Himmelblau, then 2 variants");
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["seed"], (i % 2) as u64, "{r}");
        assert_eq!(r["found"], 4, "run {i}: {r}");
        assert_eq!(r["solutions"], 4, "run {i}: {r}");
        assert_eq!(r["duplicates"], 0, "run {i}: {r}");
        assert_eq!(r["false_modes"], 0, "run {i}: {r}");
        let to_all = r["evaluations_to_all"].as_u64().unwrap();
        let evaluations = r["evaluations"].as_u64().unwrap();
        assert!(
            to_all <= evaluations && evaluations <= 50_000,
            "run {i}: {r}"
        );
    }
    let md = fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| himmelblau | 2 / 2 |"), "{md}");
    assert!(
        md.contains("| rotated and shifted variants (seed = run) | 2 / 2 |"),
        "{md}"
    );
    is_png(&out.join("evaluations.png"));
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("--seeds 2 --budget 50000"));
}

/// The thesis experiment writes a figure per alpha_0, the tables and the
/// report; its summary counts every seed once, and dp-reps finds all four
/// zeros on every seed even with a small budget.
#[test]
fn thesis_experiment_writes_figures_tables_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("thesis");
    let a: ThesisArgs = args_out(
        &[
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
        ],
        &out,
    );
    himmelblau::run_thesis(&a, &Silent).unwrap();
    for png in [
        "thesis-alpha10.png",
        "thesis-alpha15.png",
        "thesis-alpha11.png",
    ] {
        is_png(&out.join(png));
    }
    let summary = json(&out.join("summary.json"));
    let summary = summary.as_array().unwrap();
    let alphas: Vec<f64> = summary
        .iter()
        .map(|s| s["alpha_0"].as_f64().unwrap())
        .collect();
    assert_eq!(alphas, [10.0, 15.0, 11.0]);
    for s in summary {
        assert_eq!(s["seeds"], 2);
        let hist: Vec<u64> = s["zeros_found_histogram"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(hist.len(), 5);
        assert_eq!(hist.iter().sum::<u64>(), 2, "{s}");
    }
    let csv = csv_records(&out.join("runs.csv"));
    assert_eq!(csv[0][..3], ["algorithm", "seed", "zeros_found"]);
    assert_eq!(
        csv.len(),
        1 + 3 * 2 + 2,
        "a header, 3 alpha_0 x 2 seeds, dp-reps's 2 seeds"
    );
    for row in &csv[7..] {
        assert_eq!(row[0], "dp-reps");
        assert_eq!(row[2], "4", "dp-reps found every zero: {row:?}");
    }
    let md = fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| dp-reps | [0, 0, 0, 0, 2] | 4.00 |"), "{md}");
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    for needle in ["<svg", "alpha_0 = 15", "--iterations 3", "<table"] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
}

/// No seeds is refused before the output directory is created.
#[test]
fn zero_seeds_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("none");
    let e = himmelblau::run_dp(&args_out(&["--seeds", "0"], &out), &Silent).unwrap_err();
    assert!(e.to_string().contains("--seeds must be at least 1"), "{e}");
    let e = himmelblau::run_thesis(&args_out(&["--seeds", "0"], &out), &Silent).unwrap_err();
    assert!(e.to_string().contains("--seeds must be at least 1"), "{e}");
    assert!(!out.exists());
}
