//! Writing files without ever leaving a half-written one: every output goes
//! to a temporary file in the destination's directory that is renamed over the
//! destination only once it is complete, so an error (or a crash) leaves the
//! old file, or none, never a mixture. State files and checkpoints are also
//! flushed and synced to disk before the rename, and the directory after it.

use anyhow::{Context as _, Result, anyhow};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Calls `write` with the path of a fresh temporary file in `path`'s directory
/// (with the same extension), then renames it over `path`. On error the
/// temporary file is removed and `path` is untouched.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let suffix = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let mut builder = tempfile::Builder::new();
    builder.prefix(".infimix-").suffix(&suffix);
    // An ordinary new file (0o666 less the umask), not tempfile's private 0o600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).with_context(|| {
        format!(
            "cannot create a temporary file in {} to write {}",
            dir.display(),
            path.display()
        )
    })?;
    write(tmp.path()).with_context(|| format!("cannot write {}", path.display()))?;
    // Replacing a file keeps its permissions.
    if let Ok(meta) = std::fs::metadata(path) {
        std::fs::set_permissions(tmp.path(), meta.permissions()).ok();
    }
    tmp.persist(path)
        .map_err(|e| anyhow!("cannot write {}: {}", path.display(), e.error))?;
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    })
}

/// Writes `value` as pretty-printed JSON (with a final newline).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    write_bytes(path, s.as_bytes())
}

/// Writes `text` to `path` atomically and durably (see [`write_bytes_durably`]).
pub fn write_text_durably(path: &Path, text: &str) -> Result<()> {
    write_bytes_durably(path, text.as_bytes())
}

/// Writes `bytes` to `path` as [`write_bytes`] does (temporary file, flush,
/// fsync, rename), then syncs the directory, so that the rename itself
/// survives a crash.
pub fn write_bytes_durably(path: &Path, bytes: &[u8]) -> Result<()> {
    write_bytes(path, bytes)?;
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        // Not every file system supports syncing a directory.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::bail;

    #[test]
    fn atomic_write_leaves_old_file_on_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_bytes(&p, b"old").unwrap();
        let r = write_atomic_with(&p, |tmp| {
            std::fs::write(tmp, b"partial")?;
            bail!("boom")
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn new_outputs_are_not_private() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        write_bytes(&p, b"x").unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode();
        // Whatever the umask, the owner can read and write and the mode is not
        // tempfile's 0o600 unless the umask says so.
        assert_eq!(mode & 0o600, 0o600);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_bytes(&p, b"y").unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o640);
    }
}
