//! An exclusive advisory lock on a file that a step reads, changes and writes
//! back (ask/tell state files, `solve` checkpoints), so that two processes
//! driving the same file take turns instead of losing one's update.
//!
//! The lock is `flock(2)` (through [`File::try_lock`]) on the file itself, as
//! SQLite locks its database. Since every write replaces the file (a
//! temporary file renamed over it, [`crate::write`]), the new file is locked
//! before the rename, so the lock passes from the old file to the new one
//! without a gap; a process that was waiting on the old file sees that the
//! path now names another file and waits on that one. Only processes that
//! take the lock are kept out: a file edited by hand meanwhile is not.

use crate::write::{Persist, Target, replace, sync_directory, target};
use anyhow::{Context as _, Result, bail};
use std::fs::File;
use std::io::{Read as _, Seek as _};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long a step waits for another process by default.
pub const DEFAULT_WAIT: Duration = Duration::from_secs(60);

/// A file held under an exclusive lock; see the module's documentation.
/// Dropping it releases the lock.
#[derive(Debug)]
pub struct LockedFile {
    /// The path as given.
    path: PathBuf,
    /// The locked file; `None` while no file exists at `path` (the first
    /// write then creates it, and fails if another process created it meanwhile).
    file: Option<File>,
}

/// Whether the open `file` is the file that `path` names now.
#[cfg(unix)]
fn is_current(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn is_current(_file: &File, _path: &Path) -> bool {
    true
}

impl LockedFile {
    /// Locks the file at `path` (which need not exist), waiting up to `wait`
    /// for the process that holds it. `what` names the file in messages, e.g.
    /// "the state file".
    pub fn acquire(path: &Path, what: &str, wait: Duration) -> Result<Self> {
        let started = Instant::now();
        loop {
            let file = match File::open(path) {
                Ok(f) => f,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    return Ok(LockedFile {
                        path: path.to_path_buf(),
                        file: None,
                    });
                }
                Err(e) => {
                    return Err(e)
                        .with_context(|| format!("cannot open {what} {}", path.display()));
                }
            };
            if !file.metadata().is_ok_and(|m| m.is_file()) {
                bail!(
                    "{what} {} is not a regular file; give the path of a file",
                    path.display()
                );
            }
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    if started.elapsed() >= wait {
                        bail!(
                            "another process holds {what} {} (waited {:.0} s): one process at a \
                             time drives a run; wait for it to finish",
                            path.display(),
                            wait.as_secs_f64()
                        );
                    }
                    std::thread::sleep(Duration::from_millis(10));
                    continue;
                }
                Err(std::fs::TryLockError::Error(e)) => {
                    return Err(e)
                        .with_context(|| format!("cannot lock {what} {}", path.display()));
                }
            }
            // While we waited, the holder may have replaced the file.
            if is_current(&file, path) {
                return Ok(LockedFile {
                    path: path.to_path_buf(),
                    file: Some(file),
                });
            }
        }
    }

    /// Whether a file existed at the path when it was locked (or has been
    /// written since).
    pub fn exists(&self) -> bool {
        self.file.is_some()
    }

    /// The content of the locked file (`None` if there is no file).
    pub fn read(&mut self) -> Result<Option<Vec<u8>>> {
        let Some(f) = self.file.as_mut() else {
            return Ok(None);
        };
        let mut bytes = Vec::new();
        f.rewind()
            .and_then(|_| f.read_to_end(&mut bytes))
            .with_context(|| format!("cannot read {}", self.path.display()))?;
        Ok(Some(bytes))
    }

    /// Replaces the file's content with `bytes`, atomically and durably,
    /// keeping the lock (the new file is locked before it takes the path).
    pub fn write(&mut self, bytes: &[u8]) -> Result<()> {
        let real = match target(&self.path)? {
            Target::Replace(real) => real,
            _ => bail!(
                "{} is not a regular file; give the path of a file",
                self.path.display()
            ),
        };
        let persist = if self.file.is_some() {
            Persist::Overwrite
        } else {
            Persist::New
        };
        let new = replace(
            &real,
            |tmp| {
                std::fs::write(tmp, bytes)?;
                Ok(())
            },
            |f| {
                f.lock()?;
                f.sync_all()?;
                Ok(())
            },
            persist,
        )?;
        sync_directory(&real);
        // Dropping the old file releases its lock; the new one holds it.
        self.file = Some(new);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_waits_then_gives_up_with_a_message() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.json");
        std::fs::write(&p, b"v1").unwrap();
        let mut held = LockedFile::acquire(&p, "the state file", Duration::ZERO).unwrap();
        let e = LockedFile::acquire(&p, "the state file", Duration::from_millis(50)).unwrap_err();
        assert!(e.to_string().contains("another process holds"), "{e}");
        // The lock survives the holder's write (the file is replaced).
        held.write(b"v2").unwrap();
        assert!(LockedFile::acquire(&p, "the state file", Duration::ZERO).is_err());
        drop(held);
        let mut again = LockedFile::acquire(&p, "the state file", Duration::ZERO).unwrap();
        assert_eq!(again.read().unwrap().unwrap(), b"v2");
    }

    #[test]
    fn a_waiter_reads_what_the_holder_wrote() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("run.json");
        std::fs::write(&p, b"0").unwrap();
        // Each thread adds one to the number in the file: no update is lost.
        let threads: Vec<_> = (0..8)
            .map(|_| {
                let p = p.clone();
                std::thread::spawn(move || {
                    let mut l =
                        LockedFile::acquire(&p, "the file", Duration::from_secs(30)).unwrap();
                    let n: u32 = String::from_utf8(l.read().unwrap().unwrap())
                        .unwrap()
                        .parse()
                        .unwrap();
                    l.write((n + 1).to_string().as_bytes()).unwrap();
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        assert_eq!(std::fs::read(&p).unwrap(), b"8");
    }

    #[test]
    fn a_new_file_is_not_created_twice() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("new.json");
        let mut a = LockedFile::acquire(&p, "the state file", Duration::ZERO).unwrap();
        let mut b = LockedFile::acquire(&p, "the state file", Duration::ZERO).unwrap();
        assert!(!a.exists() && !b.exists());
        a.write(b"a").unwrap();
        let e = b.write(b"b").unwrap_err();
        assert!(e.to_string().contains("created by another process"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"a");
    }
}
