//! End-to-end tests of ask/tell through state files, run files, checkpoints
//! and resume, and the worked examples.

use infimix::persist::StateFile;
use infimix::problems::Problem;
use infimix::problems::himmelblau::Himmelblau;
use std::ffi::OsStr;
use std::fs;
use std::path::{Path, PathBuf};

use super::common;
use common::{Watch, bin, infimix};

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn status_json(state: &Path) -> serde_json::Value {
    let out = infimix()
        .args(["status", "--json", "--state", path_str(state)])
        .output()
        .unwrap();
    common::assert_success(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Asks for a batch; returns the CSV text.
fn ask(state: &Path) -> String {
    let out = infimix()
        .args(["ask", "--state", path_str(state)])
        .output()
        .unwrap();
    common::assert_success(&out);
    String::from_utf8(out.stdout).unwrap()
}

/// The rewards of Himmelblau at the points of a batch, one per line.
fn rewards_of(csv: &str) -> String {
    let p = Himmelblau::new();
    let mut s = String::new();
    for line in csv.lines() {
        let x: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(x.len(), 2, "{line}");
        s.push_str(&format!("{:.16e}\n", p.evaluate(&x)));
    }
    s
}

fn init(dir: &Path, extra: &[&str]) -> PathBuf {
    let state = dir.join("run.json");
    infimix()
        .args(["init", "--state", path_str(&state)])
        .args(extra)
        .assert()
        .success();
    state
}

#[test]
fn ask_tell_from_another_process_equals_solve() {
    let dir = tempfile::tempdir().unwrap();
    let state = init(dir.path(), &["--problem", "himmelblau", "--seed", "4"]);
    let rewards = dir.path().join("r.csv");
    let mut iterations = 0;
    loop {
        let batch = ask(&state);
        // Asking again before telling gives the same batch, byte for byte.
        assert_eq!(ask(&state), batch);
        if batch.is_empty() {
            break;
        }
        for line in batch.lines() {
            // 17 significant digits: d.dddddddddddddddde[-]x
            for v in line.split(',') {
                let mantissa = v.split('e').next().unwrap();
                assert_eq!(mantissa.trim_start_matches('-').len(), 18, "{v}");
            }
        }
        fs::write(&rewards, rewards_of(&batch)).unwrap();
        infimix()
            .args(["tell", "--state", path_str(&state), "--rewards"])
            .arg(&rewards)
            .assert()
            .success();
        iterations += 1;
        assert!(iterations < 1000, "the run never finished");
    }
    let st = status_json(&state);
    assert_eq!(st["finished"], true);
    // Finished: ask writes no rows and exits 0; tell is refused.
    assert_eq!(ask(&state), "");
    let out = infimix()
        .args(["tell", "--state", path_str(&state), "--rewards"])
        .arg(&rewards)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("finished"));

    let json = dir.path().join("solve.json");
    infimix()
        .args(["solve", "--problem", "himmelblau", "--seed", "4", "--json"])
        .arg(&json)
        .assert()
        .success();
    let solved: serde_json::Value = serde_json::from_slice(&fs::read(&json).unwrap()).unwrap();
    assert_eq!(st["solutions"], solved["solutions"]);
    assert_eq!(st["evaluations"], solved["evaluations"]);
    assert_eq!(st["iteration"], solved["iterations"]);
    assert_eq!(st["stop_reasons"], solved["stop_reasons"]);
    assert_eq!(st["solutions"].as_array().unwrap().len(), 4);
}

#[test]
fn bad_reward_files_leave_the_state_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let state = init(
        dir.path(),
        &[
            "--dim", "2", "--lower", "-6", "--upper", "6", "--algo", "reps",
        ],
    );
    let batch = ask(&state);
    let n = batch.lines().count();
    assert_eq!(n, 20);
    let good = rewards_of(&batch);
    let lines: Vec<&str> = good.lines().collect();
    let before = fs::read(&state).unwrap();
    let with = |i: usize, v: &str| {
        let mut l = lines.clone();
        l[i] = v;
        l.join("\n") + "\n"
    };
    let cases = [
        (
            lines[..n - 1].join("\n"),
            "19 rewards (the last on line 19)".to_string(),
        ),
        (good.clone() + "1.0\n", "line 21: more rewards".to_string()),
        (
            with(4, "abc"),
            "line 5: \"abc\" is not a number".to_string(),
        ),
        (with(0, "NaN"), "line 1: NaN is not a finite".to_string()),
        (with(7, "inf"), "line 8: inf is not a finite".to_string()),
        (with(9, "-infinity"), "line 10".to_string()),
        (
            with(2, "1,2"),
            "line 3 holds more than one value".to_string(),
        ),
        (String::new(), "0 rewards".to_string()),
    ];
    let rewards = dir.path().join("r.csv");
    for (content, needle) in &cases {
        fs::write(&rewards, content).unwrap();
        let out = infimix()
            .args(["tell", "--state", path_str(&state), "--rewards"])
            .arg(&rewards)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{needle}");
        assert!(err.contains(needle.as_str()), "{needle}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(fs::read(&state).unwrap(), before, "{needle}: state changed");
    }
    let out = infimix()
        .args(["tell", "--state", path_str(&state), "--rewards"])
        .arg(dir.path().join("missing.csv"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert_eq!(fs::read(&state).unwrap(), before);
    // The good file is accepted (from standard input too) and advances the run.
    infimix()
        .args(["tell", "--state", path_str(&state), "--rewards", "-"])
        .write_stdin(good)
        .assert()
        .success();
    assert_ne!(fs::read(&state).unwrap(), before);
    let st = status_json(&state);
    assert_eq!(st["iteration"], 1);
    assert_eq!(st["evaluations"], 20);
    assert_eq!(st["solutions"].as_array().unwrap().len(), 1);
}

#[test]
fn state_files_are_guarded() {
    let dir = tempfile::tempdir().unwrap();
    let state = init(
        dir.path(),
        &["--dim", "3", "--lower", "0,0,0", "--upper", "1,2,3"],
    );
    let before = fs::read(&state).unwrap();
    // init refuses to overwrite, unless --force.
    let out = infimix()
        .args([
            "init",
            "--state",
            path_str(&state),
            "--dim",
            "1",
            "--lower",
            "0",
            "--upper",
            "1",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    assert_eq!(fs::read(&state).unwrap(), before);
    // tell before ask.
    let r = dir.path().join("r.csv");
    fs::write(&r, "1\n").unwrap();
    let out = infimix()
        .args(["tell", "--state", path_str(&state), "--rewards"])
        .arg(&r)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("infimix ask"));
    assert_eq!(fs::read(&state).unwrap(), before);
    // Foreign, damaged and missing files get clear errors, never a panic.
    let foreign = dir.path().join("foreign.json");
    for (content, needle) in [
        ("1,2\n3,4\n", "not an infimix state file"),
        ("{\"format\": \"other\"}", "not an infimix state file"),
        (
            &String::from_utf8(before.clone()).unwrap().replacen(
                &format!("\"version\": {}", infimix::persist::VERSION),
                "\"version\": 7",
                1,
            ),
            "version 7",
        ),
        (
            std::str::from_utf8(&before[..before.len() - 40]).unwrap(),
            "not valid JSON",
        ),
    ] {
        fs::write(&foreign, content).unwrap();
        for cmd in ["ask", "status"] {
            let out = infimix()
                .args([cmd, "--state", path_str(&foreign)])
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{cmd} {needle}");
            assert!(err.contains(needle), "{cmd}: {err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    let out = infimix()
        .args(["status", "--state"])
        .arg(dir.path().join("none.json"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("infimix init"));
    // Bad init arguments.
    for (args, needle) in [
        (
            vec!["--dim", "2", "--lower", "0,0,0", "--upper", "1"],
            "--lower has 3 values",
        ),
        (
            vec!["--lower", "1", "--upper", "0"],
            "lower 1 must be below upper 0",
        ),
        (vec!["--lower", "0"], "both --lower and --upper"),
        (vec![], "search box"),
        (vec!["--problem", "himmelblau", "--algo", "nope"], "nope"),
    ] {
        let out = infimix()
            .args(["init", "--force", "--state"])
            .arg(dir.path().join("x.json"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn run_files_configure_solve_and_init() {
    let dir = tempfile::tempdir().unwrap();
    // --print-config writes a run file that reruns the same run.
    let out = infimix()
        .args([
            "solve",
            "--algo",
            "reps",
            "--seed",
            "3",
            "--budget",
            "2000",
            "--print-config",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let printed = String::from_utf8(out.stdout).unwrap();
    assert!(printed.contains("name = \"reps\""), "{printed}");
    assert!(printed.contains("epsilon = 0.5"), "{printed}");
    let run = dir.path().join("run.toml");
    fs::write(&run, &printed).unwrap();
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    infimix()
        .args([
            "solve", "--algo", "reps", "--seed", "3", "--budget", "2000", "--json",
        ])
        .arg(&a)
        .assert()
        .success();
    infimix()
        .args(["solve", "--config"])
        .arg(&run)
        .arg("--json")
        .arg(&b)
        .assert()
        .success();
    assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
    // Hyperparameters from the file are used; flags override the file.
    fs::write(
        &run,
        "seed = 3\nbudget = 2000\n[algorithm]\nname = \"reps\"\nepsilon = 0.2\n",
    )
    .unwrap();
    infimix()
        .args(["solve", "--config"])
        .arg(&run)
        .arg("--json")
        .arg(&b)
        .assert()
        .success();
    assert_ne!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
    let out = infimix()
        .args(["solve", "--seed", "9", "--print-config", "--config"])
        .arg(&run)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("seed = 9") && text.contains("epsilon = 0.2"),
        "{text}"
    );
    // Grouped hyperparameters are tables of their own, used key by key.
    let c = dir.path().join("c.json");
    fs::write(
        &run,
        "seed = 3\nbudget = 2000\n[algorithm]\nname = \"reps\"\nepsilon = 0.2\n\
         [algorithm.convergence]\nstd_tolerance = 0.01\n",
    )
    .unwrap();
    infimix()
        .args(["solve", "--config"])
        .arg(&run)
        .arg("--json")
        .arg(&c)
        .assert()
        .success();
    assert_ne!(fs::read(&b).unwrap(), fs::read(&c).unwrap());
    let out = infimix()
        .args(["solve", "--print-config", "--config"])
        .arg(&run)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("[algorithm.convergence]\nreward_tolerance = 0.0\nstd_tolerance = 0.01\n"),
        "{text}"
    );
    // Unknown keys are errors that name the key, and where it belongs when it
    // is in another table, or its new name when infimix 0.1 had it flat.
    for (content, needle) in [
        ("budjet = 3\n", "budjet"),
        (
            "[algorithm]\nname = \"dp-reps\"\ngibbs_sweep = 3\n",
            "[algorithm] has no key 'gibbs_sweep' for dp-reps; the keys of [algorithm] are: ",
        ),
        (
            "[algorithm]\nname = \"dp-reps\"\ngibbs_sweeps = 3\n",
            "it is now mixture.sweeps",
        ),
        (
            "[algorithm]\nname = \"dp-reps\"\nsweeps = 3\n",
            "it belongs in [algorithm.exploration] or [algorithm.mixture]",
        ),
        (
            "[algorithm]\nname = \"reps\"\nstd_tolerance = 0.01\n",
            "it belongs in [algorithm.convergence]",
        ),
        (
            "[algorithm]\nname = \"dp-reps\"\n[algorithm.exploration]\nsample = 40\n",
            "[algorithm.exploration] has no key 'sample'",
        ),
        ("[algorithm]\nname = \"reps\"\nseed = 1\n", "top level"),
    ] {
        fs::write(&run, content).unwrap();
        let out = infimix()
            .args(["solve", "--config"])
            .arg(&run)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success());
        assert!(err.contains(needle), "{err}");
    }
    // init reads the same file: algorithm, seed, budget and the [bounds].
    fs::write(
        &run,
        "seed = 5\nbudget = 300\n[bounds]\nlower = [-1.0, -1.0, -1.0]\nupper = [1.0, 1.0, 1.0]\n\
         [algorithm]\nname = \"reps\"\npopulation = 30\n",
    )
    .unwrap();
    let state = dir.path().join("s.json");
    infimix()
        .args(["init", "--state", path_str(&state), "--config"])
        .arg(&run)
        .assert()
        .success();
    let st = status_json(&state);
    assert_eq!(st["algorithm"], "reps");
    assert_eq!(st["seed"], 5);
    assert_eq!(st["dim"], 3);
    assert_eq!(st["budget"], 300);
    assert_eq!(ask(&state).lines().count(), 30);
    // ... and grouped hyperparameters: dp-reps's first batch is its exploration.
    fs::write(
        &run,
        "seed = 5\nbudget = 300\n[bounds]\nlower = [-1.0, -1.0, -1.0]\nupper = [1.0, 1.0, 1.0]\n\
         [algorithm]\nname = \"dp-reps\"\n[algorithm.exploration]\nsamples = 40\n",
    )
    .unwrap();
    infimix()
        .args(["init", "--force", "--state", path_str(&state), "--config"])
        .arg(&run)
        .assert()
        .success();
    assert_eq!(status_json(&state)["algorithm"], "dp-reps");
    assert_eq!(ask(&state).lines().count(), 40);
    // solve honours the run file's [bounds] too: a box without Himmelblau's
    // zeros, whose best point is its corner (1, 1).
    fs::write(
        &run,
        "problem = \"himmelblau\"\nbudget = 2000\n[bounds]\nlower = [0.0, 0.0]\nupper = [1.0, 1.0]\n",
    )
    .unwrap();
    let json = dir.path().join("boxed.json");
    infimix()
        .args(["solve", "--config"])
        .arg(&run)
        .arg("--json")
        .arg(&json)
        .assert()
        .success();
    let report: serde_json::Value = serde_json::from_slice(&fs::read(&json).unwrap()).unwrap();
    let solutions = report["solutions"].as_array().unwrap();
    assert!(!solutions.is_empty());
    for sol in solutions {
        for v in sol["x"].as_array().unwrap() {
            let v = v.as_f64().unwrap();
            assert!(
                (0.0..=1.0).contains(&v),
                "{sol} is outside the run file's box"
            );
        }
    }
}

/// The iterations saved in a `solve --checkpoint` file and whether its run
/// had ended, when the file changed since the last look.
fn saved_state(watch: &mut Watch) -> Option<(usize, bool)> {
    let bytes = watch.changed()?;
    let state = StateFile::from_text(&bytes, "the checkpoint").unwrap();
    Some((state.session.iterations(), state.session.is_finished()))
}

/// The iterations saved in a `solve --checkpoint` file and whether its run
/// had ended.
fn state_of(checkpoint: &Path) -> (usize, bool) {
    saved_state(&mut Watch::new(checkpoint)).unwrap()
}

/// Runs `solve` with a checkpoint (resumed if there is one) and kills it with
/// SIGKILL as soon as the checkpoint holds `iterations` iterations.
fn solve_and_kill(args: &[&str], checkpoint: &Path, iterations: usize) {
    let mut all: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    all.extend([
        OsStr::new("--checkpoint"),
        checkpoint.as_os_str(),
        OsStr::new("--resume"),
    ]);
    let mut watch = Watch::new(checkpoint);
    common::run_and_kill(&all, &[], || {
        saved_state(&mut watch).is_some_and(|(i, _)| i >= iterations)
    });
}

/// `solve --checkpoint` killed with SIGKILL twice, at different points, and
/// resumed ends with the output of an uninterrupted run, byte for byte.
#[test]
fn killed_and_resumed_solve_ends_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    // About 100 iterations (a second or so in a debug build, most of it
    // writing the checkpoint): the kills after 8 and 25 come long before the end.
    let args = [
        "solve",
        "--seed",
        "2",
        "--full-budget",
        "--budget",
        "150000",
        "--threads",
        "2",
    ];
    let reference = dir.path().join("reference.json");
    infimix()
        .args(args)
        .arg("--json")
        .arg(&reference)
        .assert()
        .success();
    let a = fs::read(&reference).unwrap();
    let total = serde_json::from_slice::<serde_json::Value>(&a).unwrap()["iterations"]
        .as_u64()
        .unwrap() as usize;
    assert!(total > 60, "{total} iterations");
    let ck = dir.path().join("ck.json");
    solve_and_kill(&args, &ck, 8);
    let (first, finished) = state_of(&ck);
    assert!(
        (8..total).contains(&first) && !finished,
        "{first} iterations"
    );
    solve_and_kill(&args, &ck, 25);
    let (second, finished) = state_of(&ck);
    assert!(
        (25..total).contains(&second) && !finished,
        "{second} iterations"
    );
    let resumed = dir.path().join("resumed.json");
    infimix()
        .args(args)
        .arg("--checkpoint")
        .arg(&ck)
        .arg("--resume")
        .arg("--json")
        .arg(&resumed)
        .assert()
        .success();
    assert_eq!(state_of(&ck), (total, true));
    let b = fs::read(&resumed).unwrap();
    let sol = |bytes: &[u8]| -> String {
        let v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
        serde_json::to_string(&v["solutions"]).unwrap()
    };
    assert_eq!(sol(&a), sol(&b), "solutions differ after kill and resume");
    assert_eq!(a, b, "the JSON output differs after kill and resume");
    // The checkpoint of another run is refused; so is replacing it without --resume.
    let before = fs::read(&ck).unwrap();
    let out = infimix()
        .args(["solve", "--seed", "3", "--checkpoint"])
        .arg(&ck)
        .arg("--resume")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("another run"));
    let out = infimix()
        .args(args)
        .arg("--checkpoint")
        .arg(&ck)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
    assert_eq!(fs::read(&ck).unwrap(), before);
}

#[test]
fn solve_writes_csv_and_a_self_contained_report() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, html) = (dir.path().join("s.csv"), dir.path().join("report.html"));
    infimix()
        .args(["solve", "--seed", "1", "--budget", "3000", "--csv"])
        .arg(&csv)
        .arg("--report")
        .arg(&html)
        .assert()
        .success();
    let csv = fs::read_to_string(&csv).unwrap();
    assert!(csv.starts_with("x1,x2,reward\n"), "{csv}");
    let html = fs::read_to_string(&html).unwrap();
    for needle in [
        "<svg",
        "seed",
        "infimix 0.",
        "name = &quot;dp-reps&quot;",
        "<table",
    ] {
        assert!(html.contains(needle), "{needle}");
    }
    assert!(!html.contains("<script") && !html.contains("src=\"http"));
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

#[test]
fn python_example_finds_all_four_zeros_through_ask_tell() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new("python3")
        .arg(example("himmelblau_asktell.py"))
        .arg("--infimix")
        .arg(bin())
        .arg("--workdir")
        .arg(dir.path())
        .output()
        .expect("python3 is needed to run examples/himmelblau_asktell.py");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("found 4 of 4 zeros"), "{text}");
}

#[test]
fn shell_example_runs_to_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new("sh")
        .arg(example("asktell_loop.sh"))
        .env("INFIMIX", bin())
        .env("WORK", dir.path())
        .env("SEED", "2")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("finished"), "{text}");
    assert!(text.contains("4 solution(s)"), "{text}");
}

/// Two `tell`s of the same pending batch, started together, 100 times: the
/// state file's lock makes them take turns, so exactly one is taken and the
/// other is refused ("no batch is pending"); no told batch is ever lost.
#[test]
fn concurrent_tells_lose_no_update() {
    let dir = tempfile::tempdir().unwrap();
    let state = init(
        dir.path(),
        &[
            "--problem",
            "himmelblau",
            "--algo",
            "reps",
            "--full-budget",
            "--budget",
            "1000000",
        ],
    );
    let rewards = dir.path().join("r.csv");
    let mut evaluations = 0;
    let mut lost = 0;
    for trial in 0..100 {
        let batch = ask(&state);
        let n = batch.lines().count();
        fs::write(&rewards, rewards_of(&batch)).unwrap();
        let tells: Vec<_> = (0..2)
            .map(|_| {
                std::process::Command::new(bin())
                    .args(["--quiet", "tell", "--state", path_str(&state), "--rewards"])
                    .arg(&rewards)
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let outcomes: Vec<_> = tells
            .into_iter()
            .map(|c| c.wait_with_output().unwrap())
            .collect();
        let taken = outcomes.iter().filter(|o| o.status.success()).count();
        for o in outcomes.iter().filter(|o| !o.status.success()) {
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains("no batch is pending"), "trial {trial}: {err}");
        }
        assert_eq!(
            taken, 1,
            "trial {trial}: {taken} tells of one batch succeeded"
        );
        evaluations += n * taken;
        let told = status_json(&state)["evaluations"].as_u64().unwrap() as usize;
        if told != evaluations {
            lost += 1;
            evaluations = told;
        }
    }
    assert_eq!(lost, 0, "{lost} of 100 trials lost an update");
}

/// A second process that cannot get the lock in --wait seconds fails with a
/// message, and the state file is left as it was.
#[test]
fn a_held_state_file_makes_others_wait_then_fail() {
    let dir = tempfile::tempdir().unwrap();
    let state = init(dir.path(), &["--problem", "himmelblau"]);
    let before = fs::read(&state).unwrap();
    let held = fs::File::open(&state).unwrap();
    held.lock().unwrap();
    let started = std::time::Instant::now();
    let out = infimix()
        .args(["ask", "--wait", "0.3", "--state", path_str(&state)])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("another process holds the state file"),
        "{err}"
    );
    assert!(started.elapsed() >= std::time::Duration::from_millis(300));
    assert_eq!(fs::read(&state).unwrap(), before);
    drop(held);
    ask(&state);
}
