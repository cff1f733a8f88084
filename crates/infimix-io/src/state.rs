//! State files on disk (ask/tell runs and `solve` checkpoints, whose content
//! [`infimix::persist`] defines) and the checkpoints of commands made of many
//! runs.
//!
//! A state file is replaced atomically and durably ([`crate::write`]), so a
//! crash or a kill at any moment leaves either the old state or the new one.
//! A step that changes it holds its lock ([`crate::lock`]) from the read to
//! the write, so steps of two processes on one run take turns.

use crate::lock::LockedFile;
use anyhow::{Context as _, Result, anyhow, bail};
use infimix::persist::StateFile;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Reads the state file at `path` (see [`StateFile::from_text`]).
pub fn read_state(path: &Path) -> Result<StateFile> {
    let bytes = std::fs::read(path).with_context(|| {
        format!(
            "cannot read the state file {}; create a run with `infimix init --state {}`",
            path.display(),
            path.display()
        )
    })?;
    Ok(StateFile::from_text(&bytes, &path.display().to_string())?)
}

/// Locks the state file at `path` (waiting up to `wait` for another process)
/// and reads it: the start of a step that changes the run. Write the new
/// state with [`LockedFile::write`] before dropping the lock.
pub fn lock_state(path: &Path, wait: std::time::Duration) -> Result<(LockedFile, StateFile)> {
    let mut lock = LockedFile::acquire(path, "the state file", wait)?;
    let Some(bytes) = lock.read()? else {
        bail!(
            "there is no state file {}; create a run with `infimix init --state {}`",
            path.display(),
            path.display()
        );
    };
    let state = StateFile::from_text(&bytes, &path.display().to_string())?;
    Ok((lock, state))
}

/// The version of [`RunsCheckpoint`] files.
pub const RUNS_VERSION: u32 = 2;

/// Progress of a command made of many independent runs (`bench niching`,
/// `experiment himmelblau`): the results of the runs done so far, saved after
/// every run, so that `--resume` skips them. `key` describes the command's
/// settings; a checkpoint with another key belongs to another command line.
///
/// Saved as CBOR (RFC 8949), which keeps every float exactly, infinities and
/// NaN included, whatever the results hold; the key is kept as JSON text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunsCheckpoint<T> {
    /// `infimix-runs`.
    pub format: String,
    /// The format version, [`RUNS_VERSION`].
    pub version: u32,
    /// What the runs are, e.g. `bench niching`.
    pub kind: String,
    /// The settings that determine the results, as JSON text.
    pub key: String,
    /// The finished runs, in the order they finished.
    pub done: Vec<T>,
}

impl<T: Serialize + DeserializeOwned> RunsCheckpoint<T> {
    /// An empty checkpoint.
    pub fn new(kind: &str, key: &serde_json::Value) -> Self {
        RunsCheckpoint {
            format: "infimix-runs".into(),
            version: RUNS_VERSION,
            kind: kind.into(),
            key: key.to_string(),
            done: Vec::new(),
        }
    }

    /// The checkpoint at `path` if `resume` and it exists (checked to belong to
    /// this `kind` and `key`), or a new one; with the lock of `path`, held
    /// until the command ends, so that a second command writing the same
    /// checkpoint fails at once instead of mixing its runs in.
    pub fn open(
        path: &Path,
        resume: bool,
        kind: &str,
        key: &serde_json::Value,
    ) -> Result<(Self, LockedFile)> {
        let mut lock = LockedFile::acquire(path, "the checkpoint", std::time::Duration::ZERO)?;
        let bytes = match lock.read()? {
            Some(bytes) if resume => bytes,
            _ => return Ok((Self::new(kind, key), lock)),
        };
        let c: Self = ciborium::from_reader(bytes.as_slice()).map_err(|e| {
            anyhow!(
                "{} is not a checkpoint of `{kind}` this infimix can read ({e}); remove it to start anew",
                path.display()
            )
        })?;
        if c.format != "infimix-runs" || c.version != RUNS_VERSION || c.kind != kind {
            bail!(
                "{} is not a checkpoint of `{kind}` (format {}, version {}, kind {}); remove it to start anew",
                path.display(),
                c.format,
                c.version,
                c.kind
            );
        }
        // The key's JSON text (clippy's `*key` would compare the text with
        // the key as a JSON string, which never matches an object).
        let key_text = key.to_string();
        if c.key != key_text {
            bail!(
                "{} holds the runs of other settings ({}); use the same settings to resume, or remove it",
                path.display(),
                c.key
            );
        }
        Ok((c, lock))
    }

    /// Writes the checkpoint atomically and durably, under the lock that
    /// [`RunsCheckpoint::open`] took.
    pub fn save(&self, lock: &mut LockedFile) -> Result<()> {
        let mut buf = Vec::new();
        ciborium::into_writer(self, &mut buf)
            .map_err(|e| anyhow!("cannot write the checkpoint: {e}"))?;
        lock.write(&buf)
    }
}
