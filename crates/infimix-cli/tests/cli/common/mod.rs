//! Helpers shared by the command-line tests.

#![allow(dead_code)] // each test binary uses its own part

use std::ffi::OsStr;
use std::io::Read as _;
use std::os::unix::process::ExitStatusExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

/// Asserts that a finished command exited with status 0, showing its stderr
/// when it did not.
#[track_caller]
pub fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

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

/// Starts `infimix --quiet <args>` with the environment `envs` and kills it
/// with SIGKILL at the first sign of the wanted progress: as soon as
/// `progress()` (which reads the run's checkpoint itself) returns true. It is
/// called about every millisecond, so it should be cheap.
///
/// Fails when the process ends before it is killed: a kill test must give its
/// run so much work after the wanted progress that the kill always comes first.
/// A run that shows no progress in 120 s fails too (a guard against a hang,
/// not a time limit).
pub fn run_and_kill(args: &[&OsStr], envs: &[(&str, &str)], mut progress: impl FnMut() -> bool) {
    let mut child = Command::new(bin())
        .arg("--quiet")
        .args(args)
        .envs(envs.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !progress() {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            child.stderr.take().unwrap().read_to_string(&mut err).ok();
            panic!("the run ended ({status}) before it could be killed: {err}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the run showed no progress in 120 s"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(
        status.signal(),
        Some(libc::SIGKILL),
        "the run ended on its own ({status}) before the kill: give it more work"
    );
}

/// Watches a file that is replaced atomically: `changed()` is the new
/// content whenever its modification time or size changed since the last
/// call, `None` while it does not exist or is unchanged.
pub struct Watch {
    path: PathBuf,
    seen: Option<(SystemTime, u64)>,
}

impl Watch {
    pub fn new(path: &Path) -> Self {
        Watch {
            path: path.to_path_buf(),
            seen: None,
        }
    }

    pub fn changed(&mut self) -> Option<Vec<u8>> {
        let meta = match std::fs::metadata(&self.path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
            Err(e) => panic!("{}: {e}", self.path.display()),
        };
        let stamp = (meta.modified().unwrap(), meta.len());
        if self.seen == Some(stamp) {
            return None;
        }
        match std::fs::read(&self.path) {
            Ok(bytes) => {
                self.seen = Some(stamp);
                Some(bytes)
            }
            // Replaced between the two calls: read it at the next call.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => panic!("{}: {e}", self.path.display()),
        }
    }
}

/// The list of finished runs of a runs checkpoint (`OUT/checkpoint.cbor`,
/// `infimix_io::state::RunsCheckpoint`) read as a CBOR tree.
fn done_runs(tree: &mut ciborium::Value) -> &mut Vec<ciborium::Value> {
    tree.as_map_mut()
        .expect("a runs checkpoint is a map")
        .iter_mut()
        .find(|(k, _)| k.as_text() == Some("done"))
        .and_then(|(_, v)| v.as_array_mut())
        .expect("a runs checkpoint has a list `done`")
}

/// The number of finished runs saved in the bytes of a runs checkpoint.
pub fn saved_runs_in(bytes: &[u8]) -> usize {
    let mut tree: ciborium::Value = ciborium::from_reader(bytes).unwrap();
    done_runs(&mut tree).len()
}

/// The number of finished runs saved in a runs checkpoint.
pub fn saved_runs(path: &Path) -> usize {
    saved_runs_in(&std::fs::read(path).unwrap())
}

/// Keeps the first `k` finished runs of a runs checkpoint (of more than `k`):
/// the state a kill after `k` runs leaves, since every run is saved
/// atomically as it finishes.
pub fn cut_checkpoint(path: &Path, k: usize) {
    let mut tree: ciborium::Value =
        ciborium::from_reader(std::fs::read(path).unwrap().as_slice()).unwrap();
    let done = done_runs(&mut tree);
    assert!(done.len() > k, "{} runs saved, cut to {k}", done.len());
    done.truncate(k);
    let mut bytes = Vec::new();
    ciborium::into_writer(&tree, &mut bytes).unwrap();
    std::fs::write(path, bytes).unwrap();
}
