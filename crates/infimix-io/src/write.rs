//! Writing outputs without ever leaving a half-written file, and without
//! replacing what is not ours to replace.
//!
//! An output path is first resolved to a [`Target`], as git and SQLite do:
//!
//! - `-` is standard output;
//! - an existing path that is not a regular file (a device such as
//!   `/dev/null`, a FIFO), and a path that names a file descriptor
//!   (`/dev/stdout`, `/dev/fd/N`, `/proc/self/fd/N`), is written in place: it
//!   is opened and written, never replaced;
//! - a regular file, or a path that does not exist yet, after following
//!   symbolic links (so a link keeps pointing at the file it names, which gets
//!   the new content), is written to a temporary file in the same directory
//!   that is renamed over it only once it is complete, so an error or a crash
//!   leaves the old file, or none, never a mixture. A regular file that cannot
//!   be written (read-only, e.g. mode 0444, or not the user's) is refused, not
//!   replaced.
//!
//! State files and checkpoints, written under their lock
//! ([`crate::lock::LockedFile::write`]), are also synced to disk before the
//! rename, and the directory after it.
//!
//! Temporary files are named `.infimix-*`; those that a killed process left
//! behind (untouched for [`STALE_AFTER`]) are removed the first time a process
//! writes into their directory.
//!
//! [`check_output`] and [`check_distinct`] let a command check its outputs
//! before it starts its work, so that a bad path is reported before the work is
//! done rather than after (when it would be lost).

use anyhow::{Context as _, Result, anyhow, bail};
use serde::Serialize;
use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

/// Temporary files older than this are left over from a killed process.
pub const STALE_AFTER: Duration = Duration::from_secs(3600);

/// The prefix of every temporary file of infimix.
const TEMP_PREFIX: &str = ".infimix-";

/// Where an output goes (see the module's documentation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// `-`: standard output.
    Stdout,
    /// An existing file that is not a regular file: written in place.
    InPlace(PathBuf),
    /// A regular file, existing or not, symbolic links followed: replaced
    /// atomically.
    Replace(PathBuf),
}

/// Follows the symbolic links of `path` (at most 40, as the kernel does) to
/// the path they name, which need not exist.
fn follow_links(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&p)
                    .with_context(|| format!("cannot read the link {}", p.display()))?;
                p = if to.is_absolute() {
                    to
                } else {
                    p.parent().unwrap_or(Path::new("")).join(to)
                };
            }
            _ => return Ok(p),
        }
    }
    bail!(
        "{}: too many levels of symbolic links; give the file itself",
        path.display()
    )
}

/// Whether `path`, as given, names an open file descriptor (`/dev/stdout`,
/// `/dev/stderr`, `/dev/fd/N`, `/proc/self/fd/N`, `/proc/PID/fd/N`): written
/// in place even when the descriptor is a regular file (a shell's `> file`),
/// which a rename would detach from the descriptor. Other paths under `/dev`
/// (e.g. files in `/dev/shm`) are treated like any other path.
fn names_a_descriptor(path: &Path) -> bool {
    let c: Vec<_> = path.components().map(|c| c.as_os_str()).collect();
    let s = |i: usize| c.get(i).and_then(|x| x.to_str());
    if !path.is_absolute() {
        return false;
    }
    match (s(1), s(2), s(3)) {
        (Some("dev"), Some("stdin" | "stdout" | "stderr"), None) => true,
        (Some("dev"), Some("fd"), Some(_)) => true,
        (Some("proc"), Some(_), Some("fd")) => c.len() == 5,
        _ => false,
    }
}

/// Resolves an output path (see the module's documentation). Refuses a
/// directory and a regular file that cannot be written.
pub fn target(path: &Path) -> Result<Target> {
    if path.as_os_str() == "-" {
        return Ok(Target::Stdout);
    }
    if path.as_os_str().is_empty() {
        bail!("an output path is empty; give a file name, or - for standard output");
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => bail!(
            "{} is a directory; give a file name for the output",
            path.display()
        ),
        Ok(_) if names_a_descriptor(path) => Ok(Target::InPlace(path.to_path_buf())),
        Ok(m) if !m.is_file() => Ok(Target::InPlace(path.to_path_buf())),
        Ok(m) => {
            let real = follow_links(path)?;
            if m.permissions().readonly() {
                bail!(
                    "{} is read-only; make it writable (chmod u+w) or choose another output",
                    real.display()
                );
            }
            // Opening for writing (without truncating) asks the system whether
            // this user may write the file.
            if let Err(e) = OpenOptions::new().write(true).open(&real)
                && e.kind() == std::io::ErrorKind::PermissionDenied
            {
                bail!(
                    "{} cannot be written by this user ({e}); choose another output",
                    real.display()
                );
            }
            Ok(Target::Replace(real))
        }
        Err(_) if names_a_descriptor(path) => Ok(Target::InPlace(path.to_path_buf())),
        Err(_) => Ok(Target::Replace(follow_links(path)?)),
    }
}

/// The directory of a file path (`.` for a bare file name).
fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Checks, before any work, that `path` can be written: its target resolves,
/// its directory exists and takes a new file, and (when `extensions` is given)
/// its extension is one of them. Writes nothing that stays.
pub fn check_output(path: &Path, what: &str, extensions: Option<&[&str]>) -> Result<()> {
    if let Some(exts) = extensions {
        let ok = path
            .extension()
            .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)));
        if !ok {
            bail!(
                "{what} {}: the extension must be one of .{}",
                path.display(),
                exts.join(", .")
            );
        }
    }
    match target(path).with_context(|| what.to_string())? {
        Target::Stdout | Target::InPlace(_) => Ok(()),
        Target::Replace(real) => {
            let dir = directory_of(&real);
            if !dir.is_dir() {
                bail!(
                    "{what} {}: the directory {} does not exist; create it first",
                    path.display(),
                    dir.display()
                );
            }
            new_temp(dir, &real)
                .map(drop)
                .with_context(|| what.to_string())
        }
    }
}

/// The identity (device, inode) of an existing file, symbolic links followed.
#[cfg(unix)]
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(path: &Path) -> Option<PathBuf> {
    std::fs::canonicalize(path).ok()
}

/// Refuses an output that is one of the inputs, or that another output also
/// names (after symbolic links, hard links included), so that a run never
/// overwrites its own data. Each entry is (the option's name, the path).
/// Standard output and devices may be named more than once.
pub fn check_distinct(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<()> {
    /// A regular file an output replaces: an existing one by its identity, a
    /// new one by its absolute path.
    #[derive(PartialEq)]
    enum Key<I> {
        Existing(I),
        New(PathBuf),
    }
    let file_key = |p: &Path| match target(p).ok()? {
        Target::Replace(real) => match identity(&real) {
            Some(id) => Some(Key::Existing(id)),
            None => std::path::absolute(&real).ok().map(Key::New),
        },
        _ => None,
    };
    for (i, (name, out)) in outputs.iter().enumerate() {
        let Some(key) = file_key(out) else { continue };
        for (in_name, input) in inputs {
            if identity(input).is_some_and(|id| key == Key::Existing(id)) {
                bail!(
                    "{name} {} is the input {in_name}; writing it would destroy the input: choose another file",
                    out.display()
                );
            }
        }
        for (other, p) in &outputs[..i] {
            if file_key(p).is_some_and(|k| k == key) {
                bail!(
                    "{other} and {name} name the same file {}; give each output its own file",
                    out.display()
                );
            }
        }
    }
    Ok(())
}

/// Checks a command's outputs before its work: each with [`check_output`]
/// (an option listed in `extensions` must have one of its extensions, e.g.
/// `("--plot", figures::FIGURE_EXTENSIONS)`), and all with [`check_distinct`]
/// against each other and the inputs. Options not given are `None`.
pub fn check_outputs(
    outputs: &[(&str, Option<&Path>)],
    extensions: &[(&str, &[&str])],
    inputs: &[(&str, Option<&Path>)],
) -> Result<()> {
    fn given<'a>(list: &[(&'a str, Option<&'a Path>)]) -> Vec<(&'a str, &'a Path)> {
        list.iter()
            .filter_map(|&(n, p)| p.map(|p| (n, p)))
            .collect()
    }
    let (outputs, inputs) = (given(outputs), given(inputs));
    for &(name, path) in &outputs {
        let allowed = extensions.iter().find(|(n, _)| *n == name).map(|e| e.1);
        check_output(path, name, allowed)?;
    }
    check_distinct(&outputs, &inputs)
}

/// Removes the temporary files that killed processes left in `dir`, once per
/// directory and process.
fn sweep_stale_temporaries(dir: &Path) {
    static SWEPT: Mutex<Option<HashSet<PathBuf>>> = Mutex::new(None);
    let key = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    {
        let mut swept = SWEPT.lock().unwrap_or_else(|e| e.into_inner());
        if !swept.get_or_insert_with(HashSet::new).insert(key) {
            return;
        }
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let stale = e.file_name().to_string_lossy().starts_with(TEMP_PREFIX)
            && e.file_type().is_ok_and(|t| t.is_file())
            && e.metadata()
                .and_then(|m| m.modified())
                .is_ok_and(|t| t.elapsed().is_ok_and(|age| age > STALE_AFTER));
        if stale {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// A fresh temporary file in `dir` for writing `path` (same extension).
fn new_temp(dir: &Path, path: &Path) -> Result<tempfile::NamedTempFile> {
    let suffix = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let mut builder = tempfile::Builder::new();
    builder.prefix(TEMP_PREFIX).suffix(&suffix);
    // An ordinary new file (0o666 less the umask), not tempfile's private 0o600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(dir).with_context(|| {
        format!(
            "cannot create a file in {} to write {}",
            dir.display(),
            path.display()
        )
    })
}

/// How [`replace`] puts the complete temporary file in place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Persist {
    /// Rename over whatever is there.
    Overwrite,
    /// Only if nothing is there yet (an error otherwise).
    New,
}

/// Writes a regular file `real` through a temporary file beside it: `write`
/// fills the temporary file, `before_rename` sees it complete (to lock or
/// sync it), then it is renamed over `real` (see [`Persist`]). Returns the
/// open file, now at `real`.
pub(crate) fn replace(
    real: &Path,
    write: impl FnOnce(&Path) -> Result<()>,
    before_rename: impl FnOnce(&File) -> Result<()>,
    persist: Persist,
) -> Result<File> {
    let dir = directory_of(real);
    sweep_stale_temporaries(dir);
    let tmp = new_temp(dir, real)?;
    write(tmp.path()).with_context(|| format!("cannot write {}", real.display()))?;
    // Replacing a file keeps its permissions.
    if let Ok(meta) = std::fs::metadata(real) {
        std::fs::set_permissions(tmp.path(), meta.permissions()).ok();
    }
    before_rename(tmp.as_file())?;
    match persist {
        Persist::Overwrite => tmp
            .persist(real)
            .map_err(|e| anyhow!("cannot write {}: {}", real.display(), e.error)),
        Persist::New => tmp.persist_noclobber(real).map_err(|e| {
            if e.error.kind() == std::io::ErrorKind::AlreadyExists {
                anyhow!(
                    "{} was created by another process meanwhile; nothing was written",
                    real.display()
                )
            } else {
                anyhow!("cannot write {}: {}", real.display(), e.error)
            }
        }),
    }
}

/// Writes `bytes` to a target that is written in place.
fn write_in_place(target: &Target, bytes: &[u8]) -> Result<()> {
    match target {
        Target::Stdout => {
            let mut so = std::io::stdout().lock();
            so.write_all(bytes)
                .and_then(|()| so.flush())
                .context("cannot write to standard output")
        }
        Target::InPlace(p) => {
            let mut f = OpenOptions::new()
                .write(true)
                .truncate(true)
                .open(p)
                .with_context(|| format!("cannot open {} for writing", p.display()))?;
            f.write_all(bytes)
                .and_then(|()| f.flush())
                .with_context(|| format!("cannot write {}", p.display()))
        }
        Target::Replace(_) => unreachable!("a replaced target is written through a temporary file"),
    }
}

/// Calls `write` with the path of a file to fill, and puts its content at
/// `path` (see the module's documentation): a temporary file renamed over a
/// regular file; for standard output and non-regular files, a private
/// temporary file whose content is then written in place. On error the
/// temporary file is removed and `path` is untouched.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    match target(path)? {
        Target::Replace(real) => {
            replace(&real, write, |_| Ok(()), Persist::Overwrite)?;
            Ok(())
        }
        t => {
            let tmp = tempfile::NamedTempFile::new()
                .context("cannot create a temporary file to prepare the output")?;
            write(tmp.path()).with_context(|| format!("cannot write {}", path.display()))?;
            let bytes = std::fs::read(tmp.path())
                .with_context(|| format!("cannot read back the output for {}", path.display()))?;
            write_in_place(&t, &bytes)
        }
    }
}

/// Fills a temporary file with `bytes` and syncs it.
fn fill(tmp: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = File::create(tmp)?;
    f.write_all(bytes)?;
    f.sync_all()?;
    Ok(())
}

/// Writes `bytes` to `path` (see [`write_atomic_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    match target(path)? {
        Target::Replace(real) => {
            replace(
                &real,
                |tmp| fill(tmp, bytes),
                |_| Ok(()),
                Persist::Overwrite,
            )?;
            Ok(())
        }
        t => write_in_place(&t, bytes),
    }
}

/// Writes `value` as pretty-printed JSON (with a final newline).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    write_bytes(path, s.as_bytes())
}

/// Syncs the directory of `path`, so that a rename in it survives a crash.
pub(crate) fn sync_directory(path: &Path) {
    #[cfg(unix)]
    {
        // Not every file system supports syncing a directory.
        if let Ok(d) = File::open(directory_of(path)) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_keeps_naming_the_file_it_names() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.json");
        let link = dir.path().join("link.json");
        std::fs::write(&real, b"old").unwrap();
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_bytes(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        // A dangling link: the file it names is created.
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink("made.csv", &dangling).unwrap();
        write_bytes(&dangling, b"x").unwrap();
        assert_eq!(std::fs::read(dir.path().join("made.csv")).unwrap(), b"x");
        assert!(
            std::fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }

    #[cfg(unix)]
    #[test]
    fn read_only_files_and_directories_are_refused_and_left_alone() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("ro.json");
        std::fs::write(&p, b"keep").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = format!("{:#}", write_bytes(&p, b"lost").unwrap_err());
        assert!(e.contains("read-only"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"keep");
        assert!(check_output(&p, "--json", None).is_err());
        let e = format!("{:#}", write_bytes(dir.path(), b"x").unwrap_err());
        assert!(e.contains("is a directory"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_written_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        assert_eq!(target(&fifo).unwrap(), Target::InPlace(fifo.clone()));
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        write_bytes(&fifo, b"1,2\n").unwrap();
        assert_eq!(reader.join().unwrap(), b"1,2\n");
        use std::os::unix::fs::FileTypeExt as _;
        assert!(
            std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo()
        );
    }

    #[test]
    fn descriptors_are_written_in_place_other_system_paths_are_not() {
        for p in [
            "/dev/stdout",
            "/dev/stderr",
            "/dev/fd/1",
            "/proc/self/fd/1",
            "/proc/42/fd/3",
        ] {
            assert!(names_a_descriptor(Path::new(p)), "{p}");
        }
        for p in [
            "/dev/shm/run.json",
            "/dev",
            "/proc/self/status",
            "dev/stdout",
            "/tmp/fd/1",
        ] {
            assert!(!names_a_descriptor(Path::new(p)), "{p}");
        }
    }

    #[test]
    fn outputs_are_checked_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("no/such/dir/out.json");
        let e = format!("{:#}", check_output(&missing, "--json", None).unwrap_err());
        assert!(e.contains("does not exist"), "{e}");
        let bmp = dir.path().join("fig.bmp");
        let e = format!(
            "{:#}",
            check_output(&bmp, "--plot", Some(&["png", "svg"])).unwrap_err()
        );
        assert!(e.contains(".png, .svg"), "{e}");
        check_output(&dir.path().join("fig.PNG"), "--plot", Some(&["png", "svg"])).unwrap();
        check_output(Path::new("-"), "--output", None).unwrap();
        // The check leaves nothing behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn an_output_that_is_an_input_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let x = dir.path().join("x.csv");
        std::fs::write(&x, b"1\n").unwrap();
        let y = dir.path().join("y.csv");
        let e = check_distinct(&[("--labels", &x)], &[("--input", &x)]).unwrap_err();
        assert!(e.to_string().contains("is the input --input"), "{e}");
        // Through another spelling of the same path.
        let x2 = dir.path().join(".").join("x.csv");
        assert!(check_distinct(&[("--labels", &x2)], &[("--input", &x)]).is_err());
        let e = check_distinct(&[("--json", &y), ("--csv", &y)], &[]).unwrap_err();
        assert!(e.to_string().contains("name the same file"), "{e}");
        check_distinct(&[("--labels", &y)], &[("--input", &x)]).unwrap();
        check_distinct(
            &[("--json", Path::new("-")), ("--csv", Path::new("-"))],
            &[],
        )
        .unwrap();
    }

    #[test]
    fn stale_temporaries_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let stale = dir.path().join(".infimix-old.json");
        let fresh = dir.path().join(".infimix-new.json");
        for p in [&stale, &fresh] {
            std::fs::write(p, b"{").unwrap();
        }
        let old = std::time::SystemTime::now() - STALE_AFTER - Duration::from_secs(60);
        File::options()
            .write(true)
            .open(&stale)
            .unwrap()
            .set_modified(old)
            .unwrap();
        write_bytes(&dir.path().join("out.json"), b"{}").unwrap();
        assert!(!stale.exists());
        assert!(fresh.exists(), "a temporary file in use is left alone");
    }
}
