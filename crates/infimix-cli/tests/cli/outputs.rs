//! The outputs of every command as a user expects them: symbolic links keep
//! naming their file, FIFOs and devices are written in place (never
//! replaced), `-` is standard output, read-only files and outputs that are
//! inputs are refused, and every output path is checked before the work.

use std::fs;
use std::os::unix::fs::FileTypeExt as _;
use std::path::Path;

use super::common;
use common::infimix;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `infimix --quiet <args>`; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let out = infimix().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn init(state: &Path) {
    let (code, _, err) = run(&["init", "--state", s(state), "--problem", "himmelblau"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_symlinked_state_file_stays_a_link_to_the_updated_file() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.json");
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink("real.json", &link).unwrap();
    // init through a dangling link creates the file it names.
    init(&link);
    assert!(real.is_file());
    let (code, batch, err) = run(&["ask", "--state", s(&link)]);
    assert_eq!(code, 0, "{err}");
    let rewards = dir.path().join("r.csv");
    fs::write(&rewards, "-1\n".repeat(batch.lines().count())).unwrap();
    let (code, _, err) = run(&["tell", "--state", s(&link), "--rewards", s(&rewards)]);
    assert_eq!(code, 0, "{err}");
    assert!(
        fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(fs::read(&link).unwrap(), fs::read(&real).unwrap());
    let (_, status, _) = run(&["status", "--json", "--state", s(&real)]);
    let status: serde_json::Value = serde_json::from_str(&status).unwrap();
    assert_eq!(status["evaluations"], batch.lines().count());
}

#[test]
fn fifos_devices_and_standard_output_are_written_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("run.json");
    init(&state);
    let (_, batch, _) = run(&["ask", "--state", s(&state)]);
    // A FIFO: its reader gets the batch, and it stays a FIFO.
    let fifo = dir.path().join("points.fifo");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || fs::read_to_string(fifo).unwrap())
    };
    let (code, _, err) = run(&["ask", "--state", s(&state), "--output", s(&fifo)]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(reader.join().unwrap(), batch);
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    // `-` and /dev/stdout are standard output.
    for out in ["-", "/dev/stdout"] {
        let (code, printed, err) = run(&["ask", "--state", s(&state), "--output", out]);
        assert_eq!(code, 0, "{out}: {err}");
        assert_eq!(printed, batch, "{out}");
    }
    let (code, printed, err) = run(&["solve", "--budget", "1500", "--json", "-"]);
    assert_eq!(code, 0, "{err}");
    let json_start = printed.find("{\n").expect("the JSON on standard output");
    let report: serde_json::Value = serde_json::from_str(&printed[json_start..]).unwrap();
    assert_eq!(report["evaluations"], 1500);
    // A copy of /dev/null made with mknod (needs root): written, not replaced.
    let null = dir.path().join("null");
    let made = std::process::Command::new("mknod")
        .args([s(&null), "c", "1", "3"])
        .status()
        .unwrap()
        .success();
    if made {
        for flag in ["--json", "--csv"] {
            let (code, _, err) = run(&["solve", "--budget", "1500", flag, s(&null)]);
            assert_eq!(code, 0, "{flag}: {err}");
            assert!(
                fs::symlink_metadata(&null)
                    .unwrap()
                    .file_type()
                    .is_char_device(),
                "{flag} replaced the device node"
            );
        }
    } else {
        eprintln!("mknod is not permitted here (not root): the device case is not checked");
    }
}

#[test]
fn read_only_outputs_and_outputs_that_are_inputs_are_refused() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let state = dir.path().join("run.json");
    init(&state);
    let before = fs::read(&state).unwrap();
    // The output is the state file.
    let (code, _, err) = run(&["ask", "--state", s(&state), "--output", s(&state)]);
    assert_eq!(code, 1);
    assert!(err.contains("is the input --state"), "{err}");
    assert_eq!(fs::read(&state).unwrap(), before);
    // A read-only state file.
    fs::set_permissions(&state, fs::Permissions::from_mode(0o444)).unwrap();
    let (code, _, err) = run(&["ask", "--state", s(&state)]);
    assert_eq!(code, 1);
    assert!(err.contains("read-only"), "{err}");
    assert_eq!(fs::read(&state).unwrap(), before);
    assert_eq!(
        fs::metadata(&state).unwrap().permissions().mode() & 0o777,
        0o444
    );
    // cluster's labels over its data.
    let data = dir.path().join("x.csv");
    fs::write(&data, "0,0\n0.1,0\n5,5\n5.1,5\n").unwrap();
    let data_before = fs::read(&data).unwrap();
    let (code, _, err) = run(&["cluster", "--input", s(&data), "--labels", s(&data)]);
    assert_eq!(code, 1);
    assert!(err.contains("is the input --input"), "{err}");
    assert_eq!(fs::read(&data).unwrap(), data_before);
    // Two outputs in one file.
    let j = dir.path().join("out.json");
    let (code, _, err) = run(&["solve", "--json", s(&j), "--csv", s(&j)]);
    assert_eq!(code, 1);
    assert!(err.contains("name the same file"), "{err}");
}

#[test]
fn every_output_is_checked_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/dir/out.json");
    let data = dir.path().join("x.csv");
    fs::write(&data, "0,0\n0.1,0\n5,5\n5.1,5\n").unwrap();
    let labels = dir.path().join("labels.csv");
    for args in [
        vec!["solve", "--json", s(&missing)],
        vec!["solve", "--csv", s(&missing)],
        vec!["solve", "--report", s(&missing)],
        vec!["solve", "--plot", "fig.bmp"],
        vec!["solve", "--checkpoint", s(&missing)],
        vec![
            "cluster",
            "--input",
            s(&data),
            "--labels",
            s(&labels),
            "--model",
            s(&missing),
        ],
        vec!["cluster", "--input", s(&data), "--labels", s(&missing)],
    ] {
        let (code, out, err) = run(&args);
        assert_eq!(code, 1, "{args:?}");
        assert!(
            err.contains("does not exist") || err.contains(".png, .svg"),
            "{args:?}: {err}"
        );
        // Refused before the work: nothing was run or printed.
        assert!(out.is_empty(), "{args:?}: {out}");
        assert!(!labels.exists(), "{args:?}");
    }
}

#[test]
fn temporary_files_of_killed_processes_are_cleaned_up() {
    let dir = tempfile::tempdir().unwrap();
    let stale = dir.path().join(".infimix-killed.json");
    fs::write(&stale, "{").unwrap();
    let old = std::time::SystemTime::now() - std::time::Duration::from_secs(2 * 3600);
    fs::File::options()
        .write(true)
        .open(&stale)
        .unwrap()
        .set_modified(old)
        .unwrap();
    init(&dir.path().join("run.json"));
    assert!(!stale.exists());
}

#[test]
fn eval_refuses_points_outside_the_box_for_every_problem() {
    for (problem, inside, outside) in [
        ("himmelblau", "3,2", "7,0"),
        ("camel", "0,0", "0,3"),
        ("cec2013:6", "1,1", "100,100"),
    ] {
        let out = infimix()
            .args(["eval", "--problem", problem])
            .write_stdin(format!("{inside}\n{outside}\n"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{problem}: {err}");
        assert!(
            err.contains("point 2 lies outside the search box"),
            "{problem}: {err}"
        );
        assert!(out.stdout.is_empty(), "{problem}: nothing is written");
        let out = infimix()
            .args(["eval", "--problem", problem])
            .write_stdin(format!("{inside}\n"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{problem}");
    }
}
