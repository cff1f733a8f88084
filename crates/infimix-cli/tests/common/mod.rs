//! Helpers shared by the command-line tests.

#![allow(dead_code)] // each test binary uses its own part

use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// The `infimix` binary built for the tests.
pub fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("infimix")
}

/// `infimix --quiet`, ready for more arguments.
pub fn infimix() -> assert_cmd::Command {
    let mut c = assert_cmd::Command::new(bin());
    c.arg("--quiet");
    c
}

/// Starts `infimix --quiet <args>` slowed down by `delay_ms` after every saved
/// checkpoint (the test hook INFIMIX_TEST_CHECKPOINT_DELAY_MS), and kills it with
/// SIGKILL as soon as `saved()` says enough progress was saved; fails when the
/// process ends first or saves nothing for `timeout_s` seconds.
pub fn run_and_kill(
    args: &[&std::ffi::OsStr],
    delay_ms: u64,
    timeout_s: u64,
    saved: impl Fn() -> bool,
) {
    let mut child: Child = std::process::Command::new(bin())
        .arg("--quiet")
        .args(args)
        .env("INFIMIX_TEST_CHECKPOINT_DELAY_MS", delay_ms.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !saved() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the process ended before it could be killed"
        );
        assert!(start.elapsed().as_secs() < timeout_s, "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    assert!(!child.wait().unwrap().success());
}
