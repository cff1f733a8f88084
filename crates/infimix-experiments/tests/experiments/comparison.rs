//! `experiment comparison` with two seeds, a small budget and one CEC 2013
//! problem: the files it writes and the optima each algorithm finds.

use super::common;
use common::{args_out, csv_records, is_png, json};
use infimix_experiments::Silent;
use infimix_experiments::comparison;
use std::fs;

const FLAGS: [&str; 10] = [
    "--algos",
    "reps,hireps:4,dp-reps",
    "--seeds",
    "2",
    "--budget",
    "3000",
    "--problems",
    "1",
    "--runs",
    "1",
];

#[test]
fn writes_tables_figure_and_report_and_dp_reps_finds_every_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("comparison");
    comparison::run(&args_out(&FLAGS, &out), &Silent).unwrap();
    is_png(&out.join("figures/comparison-himmelblau.png"));
    let j = json(&out.join("comparison.json"));
    assert_eq!(
        j["algorithms"],
        serde_json::json!(["reps", "hireps:4", "dp-reps"])
    );
    assert_eq!(j["seeds"], 2);
    assert_eq!(j["budget"], 3000);
    // Himmelblau: every algorithm's seeds, in order; no run failed.
    let hb = j["himmelblau"].as_array().unwrap();
    assert_eq!(hb.len(), 3 * 2);
    for (i, r) in hb.iter().enumerate() {
        assert_eq!(r["algorithm"], ["reps", "hireps:4", "dp-reps"][i / 2]);
        assert_eq!(r["seed"], (i % 2) as u64);
        assert!(r["error"].is_null(), "{r}");
        assert!(r["found"].as_u64().unwrap() <= 4, "{r}");
        assert!(r["evaluations"].as_u64().unwrap() <= 3000, "{r}");
        // REPS is one Gaussian: it settles on one zero.
        if r["algorithm"] == "reps" {
            assert_eq!(r["found"], 1, "{r}");
        }
        if r["algorithm"] == "dp-reps" {
            assert_eq!(r["found"], 4, "{r}");
            assert!(r["evaluations_to_all"].as_u64().unwrap() <= 3000, "{r}");
        }
    }
    // CEC 2013 problem 1 (two global optima): the problem's MaxFEs at most
    // (in whole batches), found counts that fall with the accuracy.
    let cec = j["cec2013"].as_array().unwrap();
    assert_eq!(cec.len(), 3);
    for r in cec {
        assert!(r["error"].is_null(), "{r}");
        let evaluations = r["evaluations"].as_u64().unwrap();
        assert!((49_000..=50_000).contains(&evaluations), "{r}");
        let found: Vec<u64> = r["found"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(found.len(), 5);
        assert!(
            found.windows(2).all(|w| w[0] >= w[1]) && found[0] <= 2,
            "{r}"
        );
        if r["algorithm"] == "dp-reps" {
            assert_eq!(found, [2; 5], "{r}");
        }
    }
    let hb_csv = csv_records(&out.join("himmelblau.csv"));
    assert_eq!(hb_csv[0][..3], ["algorithm", "seed", "optima_found"]);
    assert_eq!(hb_csv.len(), 1 + 6);
    let cec_csv = csv_records(&out.join("cec2013.csv"));
    assert_eq!(cec_csv.len(), 1 + 3);
    let md = fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(md.contains("hireps:4") && md.contains("CEC 2013"), "{md}");
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    for needle in ["<svg", "CEC 2013", "hireps:4", "<table"] {
        assert!(html.contains(needle), "report.html lacks {needle}");
    }
}

/// An unknown algorithm, or nothing to run, is refused before anything runs.
#[test]
fn bad_settings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("comparison");
    for (flags, needle) in [
        (vec!["--algos", "reps,nope"], "nope"),
        (vec!["--seeds", "0", "--problems", "none"], "nothing to run"),
        (
            vec!["--problems", "1", "--runs", "0"],
            "--runs must be at least 1",
        ),
        (vec!["--problems", "0"], "must lie within 1-20"),
    ] {
        let e = comparison::run(&args_out(&flags, &out), &Silent).unwrap_err();
        assert!(format!("{e:#}").contains(needle), "{flags:?}: {e:#}");
        assert!(!out.exists(), "{flags:?}");
    }
}
