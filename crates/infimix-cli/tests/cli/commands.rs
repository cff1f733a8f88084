//! End-to-end tests of the `infimix` binary.

use assert_cmd::Command;
use std::fs;
use std::path::{Path, PathBuf};

use super::common;

fn infimix() -> Command {
    let mut c = Command::cargo_bin("infimix").unwrap();
    c.arg("--quiet");
    c
}

/// Three well-separated 2-D clusters of 10 points each, deterministic.
fn points() -> Vec<[f64; 2]> {
    let centres = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
    let mut out = Vec::new();
    let mut u = 0.123_f64;
    let mut next = || {
        u = (u * 9301.0 + 0.49297).fract();
        u - 0.5
    };
    for i in 0..30 {
        let c = centres[i % 3];
        out.push([c[0] + next(), c[1] + next()]);
    }
    out
}

fn write_points(dir: &Path, name: &str, header: bool) -> PathBuf {
    let mut s = String::new();
    if header {
        s.push_str("x,y\n");
    }
    for p in points() {
        s.push_str(&format!("{},{}\n", p[0], p[1]));
    }
    let path = dir.join(name);
    fs::write(&path, s).unwrap();
    path
}

/// `infimix cluster FLAGS --input INPUT --labels LABELS --model MODEL`.
fn cluster_to(input: &Path, labels: &Path, model: &Path, flags: &[&str]) -> Command {
    let mut cmd = infimix();
    cmd.arg("cluster")
        .args(flags)
        .arg("--input")
        .arg(input)
        .arg("--labels")
        .arg(labels)
        .arg("--model")
        .arg(model);
    cmd
}

/// The model file written by `cluster --model`.
fn read_model(path: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

fn read_labels(path: &Path) -> Vec<usize> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect()
}

#[test]
fn cluster_writes_labels_model_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let (labels, model, plot) = (
        dir.path().join("labels.csv"),
        dir.path().join("model.json"),
        dir.path().join("clusters.png"),
    );
    let out = infimix()
        .args(["cluster", "--sweeps", "20", "--seed", "3", "--input"])
        .arg(&input)
        .arg("--labels")
        .arg(&labels)
        .arg("--model")
        .arg(&model)
        .arg("--plot")
        .arg(&plot)
        .output()
        .unwrap();
    common::assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("3 clusters"), "{stdout}");

    let l = read_labels(&labels);
    assert_eq!(l.len(), 30);
    // The three true clusters are recovered (points alternate between them).
    for i in 3..30 {
        assert_eq!(l[i], l[i % 3]);
    }
    assert_ne!(l[0], l[1]);
    assert_ne!(l[1], l[2]);
    assert_ne!(l[0], l[2]);

    let m = read_model(&model);
    assert_eq!(m["n"], 30);
    assert_eq!(m["d"], 2);
    assert_eq!(m["settings"]["method"], "gibbs");
    assert_eq!(m["settings"]["seed"], 3);
    assert_eq!(m["settings"]["sweeps"], 20);
    assert_eq!(m["settings"]["prior"]["kind"], "learned");
    assert!(
        m["settings"]["prior"]["hyperparameters"]["c"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(m["version"].is_string());
    let comps = m["components"].as_array().unwrap();
    assert_eq!(comps.len(), 3);
    let total: f64 = comps.iter().map(|c| c["weight"].as_f64().unwrap()).sum();
    assert!((total - 1.0).abs() < 1e-9);
    for c in comps {
        assert_eq!(c["mean"].as_array().unwrap().len(), 2);
        let cov = c["covariance"].as_array().unwrap();
        assert_eq!(cov.len(), 2);
        assert_eq!(cov[0][1], cov[1][0]);
    }
    let png = fs::read(&plot).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // No temporary files are left behind.
    let names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.starts_with(".infimix-")),
        "{names:?}"
    );
}

#[test]
fn header_is_detected() {
    let dir = tempfile::tempdir().unwrap();
    let plain = write_points(dir.path(), "plain.csv", false);
    let headed = write_points(dir.path(), "headed.csv", true);
    let run = |input: &Path, name: &str| {
        let labels = dir.path().join(format!("{name}-labels.csv"));
        let model = dir.path().join(format!("{name}-model.json"));
        infimix()
            .args(["cluster", "--sweeps", "5", "--input"])
            .arg(input)
            .arg("--labels")
            .arg(&labels)
            .arg("--model")
            .arg(&model)
            .assert()
            .success();
        let m = read_model(&model);
        (read_labels(&labels), m)
    };
    let (a, ma) = run(&plain, "plain");
    let (b, mb) = run(&headed, "headed");
    assert_eq!(a.len(), 30);
    assert_eq!(a, b);
    assert!(ma["columns"].is_null());
    assert_eq!(mb["columns"], serde_json::json!(["x", "y"]));
    assert_eq!(mb["n"], 30);
}

#[test]
fn bad_files_fail_with_file_and_line_and_keep_old_labels() {
    let dir = tempfile::tempdir().unwrap();
    let good = write_points(dir.path(), "good.csv", false);
    let labels = dir.path().join("labels.csv");
    fs::write(&labels, "old labels\n").unwrap();
    let long = "1\n".repeat(31);
    let negative = format!("{}-1\n", "1\n".repeat(9));
    let cases: Vec<(&str, &str, Option<&str>, &str)> = vec![
        // (name, data content, weights content, expected location)
        ("ragged.csv", "1,2\n3,4\n5\n", None, "line 3"),
        ("text.csv", "x,y\n1,2\n3,four\n", None, "line 3, column 2"),
        ("nan.csv", "1,2\nNaN,4\n", None, "line 2, column 1"),
        ("inf.csv", "1,2\n3,inf\n5,6\n", None, "line 2, column 2"),
        ("empty.csv", "", None, "no data rows"),
        ("header-only.csv", "x,y\n", None, "no data rows"),
        ("short-w.csv", "", Some("1\n2\n"), "ends at line 2"),
        ("long-w.csv", "", Some(&long), "line 31"),
        ("neg-w.csv", "", Some(&negative), "line 10"),
        ("nan-w.csv", "", Some("w\n1\nnan\n"), "line 3"),
    ];
    for (name, content, weights, needle) in cases {
        let (input, named) = match weights {
            None => {
                let p = dir.path().join(name);
                fs::write(&p, content).unwrap();
                (p.clone(), p)
            }
            Some(w) => {
                let p = dir.path().join(name);
                fs::write(&p, w).unwrap();
                (good.clone(), p)
            }
        };
        let mut cmd = infimix();
        cmd.args(["cluster", "--sweeps", "2", "--input"])
            .arg(&input)
            .arg("--labels")
            .arg(&labels);
        if weights.is_some() {
            cmd.arg("--weights").arg(&named);
        }
        let out = cmd.output().unwrap();
        assert!(!out.status.success(), "{name} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(needle), "{name}: expected {needle:?} in {err}");
        assert_eq!(
            fs::read_to_string(&labels).unwrap(),
            "old labels\n",
            "{name}"
        );
    }
}

#[test]
fn bad_flags_fail_before_writing() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let labels = dir.path().join("labels.csv");
    fs::write(&labels, "old\n").unwrap();
    // (flags, exit status, message): clap's own errors exit with 2, the
    // command's checks with 1.
    for (extra, code, needle) in [
        (
            vec!["--alpha=-1"],
            1,
            "the concentration alpha = -1 must be a finite number > 0",
        ),
        (
            vec!["--alpha", "0"],
            1,
            "alpha = 0 must be a finite number > 0",
        ),
        (vec!["--alpha-prior", "1"], 2, "expected SHAPE,RATE"),
        (
            vec!["--alpha-prior", "1,-2"],
            2,
            "the rate must be a finite number > 0",
        ),
        (vec!["--sweeps", "0"], 1, "--sweeps must be at least 1"),
        (
            vec!["--n-init", "3"],
            1,
            "--n-init 3 is the number of starts of variational inference: add --method vi",
        ),
        (
            vec!["--method", "vi", "--n-init", "0"],
            1,
            "n_init must be at least 1",
        ),
        (
            vec!["--plot", "out.jpg"],
            1,
            "the extension must be one of .png, .svg",
        ),
        (vec!["--alpha", "-1"], 2, "unexpected argument '-1'"),
    ] {
        let out = infimix()
            .arg("cluster")
            .arg("--input")
            .arg(&input)
            .arg("--labels")
            .arg(&labels)
            .args(&extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert_eq!(fs::read_to_string(&labels).unwrap(), "old\n");
    }
}

#[test]
fn same_seed_same_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", true);
    let run = |tag: &str, seed: &str, method: &str| {
        let labels = dir.path().join(format!("{tag}.csv"));
        let model = dir.path().join(format!("{tag}.json"));
        let flags = ["--sweeps", "10", "--method", method, "--seed", seed];
        let out = cluster_to(&input, &labels, &model, &flags)
            .output()
            .unwrap();
        common::assert_success(&out);
        (
            fs::read(labels).unwrap(),
            fs::read(model).unwrap(),
            out.stdout,
        )
    };
    assert_eq!(run("a", "7", "gibbs"), run("b", "7", "gibbs"));
    assert_eq!(run("c", "7", "vi"), run("d", "7", "vi"));
}

#[test]
fn weights_and_thesis_prior_and_vi() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let w = dir.path().join("w.csv");
    fs::write(&w, "weight\n".to_string() + &"2\n".repeat(30)).unwrap();
    for method in ["gibbs", "vi"] {
        let labels = dir.path().join(format!("{method}.csv"));
        let model = dir.path().join(format!("{method}.json"));
        let out = infimix()
            .args([
                "cluster", "--sweeps", "10", "--prior", "thesis", "--method", method,
            ])
            .args(["--alpha", "0.5", "--input"])
            .arg(&input)
            .arg("--weights")
            .arg(&w)
            .arg("--labels")
            .arg(&labels)
            .arg("--model")
            .arg(&model)
            .output()
            .unwrap();
        common::assert_success(&out);
        assert_eq!(read_labels(&labels).len(), 30);
        let m = read_model(&model);
        assert_eq!(m["settings"]["method"], method);
        assert_eq!(m["settings"]["prior"]["kind"], "thesis");
        assert_eq!(m["settings"]["prior"]["kappa_0"], 4.5);
        assert_eq!(m["settings"]["concentration"]["fixed"], 0.5);
    }
}

#[test]
fn help_documents_the_defaults() {
    let out = infimix().args(["cluster", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "--prior",
        "set from the data",
        "--alpha-prior",
        "--weights",
        "--plot",
    ] {
        assert!(help.contains(needle), "{needle} missing from\n{help}");
    }
}

/// Every experiment, `bench niching` and the demo: the flags are parsed, the
/// files are written into --out (the demo's picture to --plot) and nowhere
/// else, nothing is written on standard error under --quiet, and the exit
/// status is 0. What the files hold is tested on the library, in
/// `crates/infimix-experiments/tests`.
#[test]
fn experiment_commands_write_into_their_output_directory() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &[&str]); 7] = [
        (
            &[
                "experiment",
                "clustering-2d",
                "--repeats",
                "2",
                "--sweeps",
                "5",
            ],
            &[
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
            ],
        ),
        (
            &[
                "experiment",
                "clustering-4d",
                "--repeats",
                "2",
                "--sweeps",
                "5",
            ],
            &["summary.md", "summary.json", "repeats.csv", "report.html"],
        ),
        (
            &[
                "experiment",
                "himmelblau-thesis",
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
            ],
            &[
                "summary.md",
                "summary.json",
                "runs.csv",
                "report.html",
                "thesis-alpha10.png",
                "thesis-alpha15.png",
                "thesis-alpha11.png",
            ],
        ),
        (
            &[
                "experiment",
                "himmelblau",
                "--seeds",
                "1",
                "--budget",
                "3000",
            ],
            &["summary.md", "runs.json", "report.html", "evaluations.png"],
        ),
        (
            &[
                "experiment",
                "comparison",
                "--algos",
                "reps,hireps:4",
                "--seeds",
                "1",
                "--budget",
                "2000",
                "--problems",
                "1",
                "--runs",
                "1",
                "--threads",
                "2",
            ],
            &[
                "comparison.md",
                "comparison.json",
                "himmelblau.csv",
                "cec2013.csv",
                "report.html",
                "figures/comparison-himmelblau.png",
            ],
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
                "1",
            ],
            &[
                "summary.md",
                "runs.json",
                "runs.csv",
                "report.html",
                "robot-arm-reach.png",
            ],
        ),
        (
            &["bench", "niching", "--problems", "1", "--runs", "1"],
            &[
                "niching.md",
                "niching.csv",
                "niching.json",
                "niching.png",
                "report.html",
            ],
        ),
    ];
    for (i, (args, files)) in cases.iter().enumerate() {
        let out_dir = dir.path().join(format!("out{i}"));
        let out = infimix()
            .current_dir(dir.path())
            .args(*args)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            out.stderr.is_empty(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stdout.is_empty(), "{args:?} printed no summary");
        for f in files.iter().chain(&["checkpoint.cbor"]) {
            let p = out_dir.join(f);
            assert!(
                fs::metadata(&p).is_ok_and(|m| m.len() > 0),
                "{args:?}: {f} missing or empty"
            );
        }
    }
    let plot = dir.path().join("demo/picture.png");
    let out = infimix()
        .current_dir(dir.path())
        .args(["demo", "--budget", "3000", "--seed", "1", "--plot"])
        .arg(&plot)
        .output()
        .unwrap();
    common::assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("dp-reps on himmelblau (seed 1)"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!("picture: {}", plot.display())),
        "{stdout}"
    );
    assert_eq!(&fs::read(&plot).unwrap()[1..4], b"PNG");
    // Nothing was written beside the output directories (no out/ in the
    // working directory).
    let mut names: Vec<String> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expected: Vec<String> = (0..cases.len()).map(|i| format!("out{i}")).collect();
    expected.push("demo".into());
    expected.sort();
    assert_eq!(names, expected);
}

/// Settings an experiment cannot run exit with status 1 and say why, before
/// the output directory is created; unknown flags and values exit with 2.
#[test]
fn experiment_commands_refuse_bad_settings() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    for (args, code, needle) in [
        (
            &["experiment", "himmelblau", "--seeds", "0"][..],
            1,
            "error: --seeds must be at least 1",
        ),
        (
            &["experiment", "clustering-2d", "--repeats", "0"],
            1,
            "error: --repeats must be at least 1",
        ),
        (
            &["experiment", "robot-skills", "--tasks", "nope"],
            1,
            "unknown task 'nope'",
        ),
        (&["experiment", "comparison", "--algos", "nope"], 1, "nope"),
        (
            &["bench", "niching", "--problems", "21"],
            1,
            "--problems: '21' must lie within 1-20",
        ),
        (
            &["bench", "niching", "--threads", "0"],
            1,
            "--threads must be at least 1",
        ),
        (
            &["experiment", "comparison", "--threads", "0"],
            1,
            "--threads must be at least 1",
        ),
        (
            &["experiment", "robot-skills", "--threads", "0"],
            1,
            "--threads must be at least 1",
        ),
        (
            &["experiment", "himmelblau", "--sedes", "2"],
            2,
            "unexpected argument '--sedes'",
        ),
        (&["experiment", "nope"], 2, "unrecognized subcommand 'nope'"),
        (
            &["experiment", "himmelblau", "--seeds", "two"],
            2,
            "invalid value 'two' for '--seeds <SEEDS>'",
        ),
    ] {
        let out = infimix()
            .args(args)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!out_dir.exists(), "{args:?} created {}", out_dir.display());
    }
}

#[test]
fn uncollapsed_sampler_without_split_merge() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let labels = dir.path().join("labels.csv");
    let model = dir.path().join("model.json");
    let flags = [
        "--sweeps",
        "10",
        "--sampler",
        "uncollapsed",
        "--no-split-merge",
    ];
    cluster_to(&input, &labels, &model, &flags)
        .assert()
        .success();
    assert_eq!(read_labels(&labels).len(), 30);
    let m = read_model(&model);
    assert_eq!(m["settings"]["gibbs"]["variant"], "uncollapsed");
    assert_eq!(m["settings"]["gibbs"]["split_merge"]["enabled"], false);
}

/// `--moves targeted` runs the targeted split-merge moves (the model file records
/// them) and finds the three clusters of the test data as the plain moves do;
/// with `--no-split-merge` it is refused, naming both flags.
#[test]
fn targeted_moves_are_recorded_and_conflict_with_no_split_merge() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let labels = dir.path().join("labels.csv");
    let model = dir.path().join("model.json");
    cluster_to(
        &input,
        &labels,
        &model,
        &["--sweeps", "10", "--moves", "targeted"],
    )
    .assert()
    .success();
    let found = read_labels(&labels);
    assert_eq!(found.iter().max(), Some(&2), "{found:?}");
    let m = read_model(&model);
    let moves = &m["settings"]["gibbs"]["split_merge"];
    assert_eq!(moves["reallocations_per_sweep"], 5, "{moves}");
    assert_eq!(moves["within_cluster"], 0.5, "{moves}");
    assert_eq!(moves["launch_greedy_scans"], 4, "{moves}");
    let (other, other_model) = (dir.path().join("other.csv"), dir.path().join("other.json"));
    let out = cluster_to(
        &input,
        &other,
        &other_model,
        &["--moves", "targeted", "--no-split-merge"],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--moves") && err.contains("--no-split-merge"),
        "{err}"
    );
    assert!(!other.exists() && !other_model.exists());
}

/// `--max-seconds` stops the chain after the sweep in which the time ran out:
/// with a limit no sweep can meet, after the first; the summary and the model
/// file say so, and `--sweeps 1` gives the same fit. A limit that is not a
/// positive number, or one given to VI, is an error that writes nothing.
#[test]
fn max_seconds_stops_the_chain_and_the_fit_can_be_repeated() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let (labels, model) = (dir.path().join("l.csv"), dir.path().join("m.json"));
    let out = cluster_to(&input, &labels, &model, &["--max-seconds", "1e-9"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(
        summary.contains("state of sweep 1 of 1; stopped by --max-seconds after 1 sweeps"),
        "{summary}"
    );
    let m = read_model(&model);
    assert_eq!(m["settings"]["sweeps"], 1, "{}", m["settings"]);
    assert_eq!(m["settings"]["max_seconds"], 1e-9);
    let (again, again_model) = (dir.path().join("l1.csv"), dir.path().join("m1.json"));
    cluster_to(&input, &again, &again_model, &["--sweeps", "1"])
        .assert()
        .success();
    assert_eq!(read_labels(&again), read_labels(&labels));
    assert_eq!(read_model(&again_model)["components"], m["components"]);
    for bad in [
        &["--max-seconds", "0"][..],
        &["--max-seconds", "5", "--method", "vi"],
    ] {
        let (l, md) = (dir.path().join("bad.csv"), dir.path().join("bad.json"));
        let out = cluster_to(&input, &l, &md, bad).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("--max-seconds"),
            "{err}"
        );
        assert!(!l.exists() && !md.exists());
    }
}

/// Data whose rows repeat (each point three times) get a warning that says
/// what repeats do to the fit and what to do; the fit still runs.
#[test]
fn repeated_rows_warn() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::new();
    for p in points() {
        s.push_str(&format!("{},{}\n", p[0], p[1]).repeat(3));
    }
    let input = dir.path().join("repeated.csv");
    fs::write(&input, s).unwrap();
    let (labels, model) = (dir.path().join("l.csv"), dir.path().join("m.json"));
    let out = cluster_to(&input, &labels, &model, &["--sweeps", "5"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: 60 of the 90 rows repeat an earlier row exactly")
            && err.contains("give each row once"),
        "{err}"
    );
    assert_eq!(read_labels(&labels).len(), 90);
}

/// Weights that sum to 1 (relative weights) get a warning that says what to
/// pass, and `--relative-weights` rescales them: the three clusters come back.
#[test]
fn relative_weights_warn_and_the_flag_rescales_them() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_points(dir.path(), "data.csv", false);
    let weights = dir.path().join("w.txt");
    fs::write(&weights, format!("{}\n", 1.0 / 30.0).repeat(30)).unwrap();
    let labels = dir.path().join("labels.csv");
    let run = |extra: &[&str]| {
        infimix()
            .args(["cluster", "--sweeps", "20", "--input"])
            .arg(&input)
            .arg("--weights")
            .arg(&weights)
            .arg("--labels")
            .arg(&labels)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&[]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: the weights sum to 1.0000 for 30 weighted points")
            && err.contains("--relative-weights"),
        "{err}"
    );
    let out = run(&["--relative-weights"]);
    assert!(out.status.success());
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let l = read_labels(&labels);
    for i in 3..30 {
        assert_eq!(l[i], l[i % 3]);
    }
    assert_ne!(l[0], l[1]);
    assert_ne!(l[1], l[2]);
    assert_ne!(l[0], l[2]);
    // --relative-weights without --weights is an error from the argument parser.
    let out = infimix()
        .args(["cluster", "--relative-weights", "--input"])
        .arg(&input)
        .arg("--labels")
        .arg(&labels)
        .output()
        .unwrap();
    assert!(!out.status.success());
}
