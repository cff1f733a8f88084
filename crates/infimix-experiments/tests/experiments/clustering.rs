//! The clustering experiments (`experiment clustering-2d` and `clustering-4d`)
//! with a few repeats and sweeps: the files they write, what the summary
//! holds, and that the number of threads changes nothing.

use super::common;
use common::{args_out, is_png, json, with_threads};
use infimix_experiments::Silent;
use infimix_experiments::clustering::{self, Problem};
use std::fs;

/// Every file of both experiments is written, the summary holds one entry per
/// prior with one value per sweep, and infimix's default prior recovers the
/// clusters (ARI > 0.9 on both data sets; the thesis prior only in 4-D).
#[test]
fn both_experiments_write_their_files_and_find_the_clusters() {
    let dir = tempfile::tempdir().unwrap();
    for (problem, name, clusters) in [
        (Problem::TwoD, "clustering-2d", 6),
        (Problem::FourD, "clustering-4d", 4),
    ] {
        let out = dir.path().join(name);
        let a = args_out(&["--repeats", "2", "--sweeps", "5"], &out);
        clustering::run(problem, &a, &Silent).unwrap();
        for f in ["summary.md", "summary.json", "repeats.csv", "report.html"] {
            assert!(fs::metadata(out.join(f)).unwrap().len() > 0, "{name}: {f}");
        }
        for f in [
            "trace-thesis.png",
            "trace-data.png",
            "trace-learned.png",
            "scatter-thesis.png",
            "scatter-data.png",
            "scatter-learned.png",
        ] {
            is_png(&out.join(f));
        }
        let s = json(&out.join("summary.json"));
        assert_eq!(s["experiment"], name);
        assert_eq!(s["repeats"], 2);
        assert_eq!(s["sweeps"], 5);
        assert_eq!(s["true_means"].as_array().unwrap().len(), clusters);
        let priors = s["priors"].as_array().unwrap();
        assert_eq!(priors.len(), 3);
        assert_eq!(priors[0]["prior"], "thesis");
        assert_eq!(priors[1]["prior"], "data");
        assert_eq!(priors[2]["prior"], "learned");
        for p in priors {
            assert_eq!(p["per_sweep_ari"]["median"].as_array().unwrap().len(), 5);
            assert_eq!(p["fits"].as_array().unwrap().len(), 2);
            let ari = p["median_ari"].as_f64().unwrap();
            assert!((-1.0..=1.0).contains(&ari), "{ari}");
        }
        for (i, which) in [(1, "data"), (2, "learned")] {
            let ari = priors[i]["median_ari"].as_f64().unwrap();
            assert!(ari > 0.9, "{name}: {which} prior ARI {ari}");
        }
        if problem == Problem::FourD {
            let thesis_ari = priors[0]["median_ari"].as_f64().unwrap();
            assert!(thesis_ari > 0.9, "{name}: thesis prior ARI {thesis_ari}");
        }
        let md = fs::read_to_string(out.join("summary.md")).unwrap();
        assert!(
            md.contains("| prior |") && md.contains("sample mean"),
            "{md}"
        );
        let csv = common::csv_records(&out.join("repeats.csv"));
        assert_eq!(
            csv.len(),
            1 + 3 * 2,
            "a header and one row per prior and repeat"
        );
        let html = fs::read_to_string(out.join("report.html")).unwrap();
        for needle in ["<svg", "infimix 0.", "--repeats 2", "<table"] {
            assert!(html.contains(needle), "{name}: report.html lacks {needle}");
        }
    }
}

/// One worker thread or two: the same files, byte for byte.
#[test]
fn the_number_of_threads_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: usize| {
        // The same output directory name, since the command line is in the files.
        let out = dir.path().join(format!("t{threads}")).join("out");
        let a = args_out(&["--repeats", "3", "--sweeps", "4", "--seed", "9"], &out);
        with_threads(threads, || clustering::run(Problem::TwoD, &a, &Silent)).unwrap();
        ["repeats.csv", "scatter-learned.png"].map(|f| fs::read(out.join(f)).unwrap())
    };
    assert_eq!(run(1), run(2));
}

/// Settings that cannot run are refused before anything is written.
#[test]
fn bad_settings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    for (flags, needle) in [
        (vec!["--repeats", "0"], "--repeats must be at least 1"),
        (vec!["--sweeps", "0"], "--sweeps must be at least 1"),
        (vec!["--alpha=-1"], "alpha = -1 must be a finite number > 0"),
    ] {
        let a = args_out(&flags, &out);
        let e = clustering::run(Problem::TwoD, &a, &Silent).unwrap_err();
        assert!(format!("{e:#}").contains(needle), "{flags:?}: {e:#}");
        assert!(!out.exists(), "{flags:?} wrote {}", out.display());
    }
}
