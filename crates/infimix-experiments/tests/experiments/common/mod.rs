//! Helpers shared by the experiments' tests: settings parsed as the command
//! line parses them, runs checkpoints read and cut, and output files compared
//! without their timing.

#![allow(dead_code)] // each test binary uses its own part

use clap::Parser;
use std::fs;
use std::path::Path;

/// An experiment's arguments parsed from `cli` (the flags after the command's
/// name), with the command line's defaults for the others.
pub fn args<A: clap::Args>(cli: &[&str]) -> A {
    #[derive(Parser)]
    struct Cli<A: clap::Args> {
        #[command(flatten)]
        args: A,
    }
    Cli::<A>::try_parse_from(std::iter::once("test").chain(cli.iter().copied()))
        .unwrap_or_else(|e| panic!("{cli:?}: {e}"))
        .args
}

/// The same arguments with `--out DIR` added.
pub fn args_out<A: clap::Args>(cli: &[&str], out: &Path) -> A {
    let mut all = cli.to_vec();
    all.extend(["--out", out.to_str().unwrap()]);
    args(&all)
}

/// A runs checkpoint (`OUT/checkpoint.cbor`) read as a CBOR tree, and its
/// list of finished runs.
fn done_runs(tree: &mut ciborium::Value) -> &mut Vec<ciborium::Value> {
    let ciborium::Value::Map(entries) = tree else {
        panic!("a runs checkpoint is a map");
    };
    entries
        .iter_mut()
        .find(|(k, _)| k.as_text() == Some("done"))
        .and_then(|(_, v)| v.as_array_mut())
        .expect("a runs checkpoint has a list `done`")
}

fn read_tree(path: &Path) -> ciborium::Value {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ciborium::from_reader(bytes.as_slice()).unwrap()
}

/// The number of finished runs saved in a runs checkpoint.
pub fn saved_runs(path: &Path) -> usize {
    done_runs(&mut read_tree(path)).len()
}

/// Keeps the first `k` finished runs of a runs checkpoint (of more than `k`):
/// the state a kill after `k` runs leaves, since every run is saved
/// atomically as it finishes.
pub fn cut_checkpoint(path: &Path, k: usize) {
    let mut tree = read_tree(path);
    let done = done_runs(&mut tree);
    assert!(done.len() > k, "{} runs saved, cut to {k}", done.len());
    done.truncate(k);
    let mut bytes = Vec::new();
    ciborium::into_writer(&tree, &mut bytes).unwrap();
    fs::write(path, bytes).unwrap();
}

/// The bytes of `files` in `dir`.
pub fn read_files(dir: &Path, files: &[&str]) -> Vec<(String, Vec<u8>)> {
    files
        .iter()
        .map(|f| {
            let bytes = fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
            (f.to_string(), bytes)
        })
        .collect()
}

/// Asserts that the files in `dir` are byte for byte `reference`.
pub fn same_files(dir: &Path, reference: &[(String, Vec<u8>)], what: &str) {
    for (f, bytes) in reference {
        let now = fs::read(dir.join(f)).unwrap();
        assert!(now == *bytes, "{f} differs {what}");
    }
}

/// A JSON file without its timing fields (keys that contain `seconds`).
pub fn json_without_timing(path: &Path) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.retain(|k, _| !k.contains("seconds"));
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = json(path);
    strip(&mut v);
    v
}

/// A JSON file.
pub fn json(path: &Path) -> serde_json::Value {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap()
}

/// A CSV file's records without its `seconds` column.
pub fn csv_without_timing(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .unwrap();
    let records: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let col = records[0].iter().position(|h| h == "seconds");
    assert!(col.is_some(), "{} has no seconds column", path.display());
    records
        .iter()
        .map(|rec| {
            rec.iter()
                .enumerate()
                .filter(|(i, _)| Some(*i) != col)
                .map(|(_, f)| f.to_string())
                .collect()
        })
        .collect()
}

/// A CSV file's records (header first).
pub fn csv_records(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    r.records()
        .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
        .collect()
}

/// Asserts that `path` is a non-empty PNG file.
pub fn is_png(path: &Path) {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(bytes.len() > 100, "{} is nearly empty", path.display());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
}

/// A run with `threads` worker threads (the experiments run on the current
/// rayon pool unless they take a `--threads`).
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
