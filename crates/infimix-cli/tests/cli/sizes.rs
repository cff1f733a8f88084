//! Sizes no run can use are refused before anything is allocated: exit code
//! 1 and a message that says what fits, never an allocation failure (exit
//! 134) or the OOM killer. Each command runs under `ulimit -v 4000000` (4 GB
//! of address space), which infimix reads as the memory it has, so that the
//! tests do not depend on the machine, and so that an allocation that escaped
//! the checks would fail here instead of taking the machine down.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use super::common;
use common::bin;

/// `infimix --quiet <args>` under a 4 GB address-space limit.
fn limited(args: &[&str]) -> Output {
    let mut script = format!("ulimit -v 4000000 && exec '{}' --quiet", bin().display());
    for a in args {
        script.push_str(&format!(" '{a}'"));
    }
    Command::new("sh").args(["-c", &script]).output().unwrap()
}

/// The command fails with exit code 1 and a message containing every needle.
fn refused(args: &[&str], needles: &[&str]) {
    let out = limited(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("memory allocation"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: missing {n:?} in {err}");
    }
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn init_of_a_dimension_that_cannot_fit_is_refused_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("run.json");
    for dim in ["10000", "1000", "1000000000000"] {
        refused(
            &[
                "init",
                "--state",
                p(&state),
                "--dim",
                dim,
                "--lower",
                "-5",
                "--upper",
                "5",
            ],
            &[
                &format!("dp-reps in {dim} dimensions cannot run"),
                "exceed the budget of 50000 evaluations",
                "of memory",
                "available",
                "at most d = ",
            ],
        );
        assert!(!state.exists());
    }
    // A dimension that fits still starts.
    let out = limited(&[
        "init",
        "--state",
        p(&state),
        "--dim",
        "20",
        "--lower",
        "-5",
        "--upper",
        "5",
    ]);
    common::assert_success(&out);
}

#[test]
fn batch_sizes_of_1e12_are_refused_against_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.toml");
    let state = dir.path().join("run.json");
    for (algorithm, name) in [
        ("[algorithm]\npopulation = 1000000000000", "population"),
        (
            "[algorithm.exploration]\nsamples = 1000000000000",
            "exploration.samples",
        ),
        (
            "[algorithm]\nname = \"reps\"\npopulation = 1000000000000",
            "population",
        ),
        (
            "[algorithm]\nname = \"dp-reps-thesis\"\nsamples = 1000000000000",
            "samples",
        ),
        (
            "[algorithm]\nname = \"ladips\"\n[algorithm.options]\npopulation = 1000000000000",
            "options.population",
        ),
    ] {
        fs::write(
            &run,
            format!(
                "budget = 5000\n[bounds]\nlower = [-1.0, -1.0]\nupper = [1.0, 1.0]\n{algorithm}\n"
            ),
        )
        .unwrap();
        let needles = [name, "exceeds the budget of 5000 evaluations"];
        refused(&["solve", "--config", p(&run)], &needles);
        refused(
            &["init", "--state", p(&state), "--config", p(&run)],
            &needles,
        );
        assert!(!state.exists());
    }
}

#[test]
fn an_archive_larger_than_the_budget_keeps_every_point() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run.toml");
    fs::write(
        &run,
        "budget = 5000\narchive_size = 100000000000\n[bounds]\nlower = [-6.0, -6.0]\nupper = [6.0, 6.0]\n",
    )
    .unwrap();
    let out = limited(&["solve", "--config", p(&run)]);
    common::assert_success(&out);
}

#[test]
fn clustering_a_data_set_too_wide_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("wide.csv");
    let row = |v: f64| vec![format!("{v}"); 30_000].join(",");
    fs::write(&data, format!("{}\n{}\n{}\n", row(0.0), row(1.0), row(2.5))).unwrap();
    let labels = dir.path().join("labels.csv");
    for method in ["gibbs", "vi"] {
        refused(
            &[
                "cluster",
                "--input",
                p(&data),
                "--labels",
                p(&labels),
                "--method",
                method,
            ],
            &[
                "cannot cluster",
                "3 points in 30000 dimensions needs about",
                "30000 x 30000",
                "columns fit",
            ],
        );
    }
    assert!(!labels.exists());
}
