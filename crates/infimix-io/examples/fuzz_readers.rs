//! A fuzzer of infimix's readers on the stable toolchain, run by CI: the checks
//! of the cargo-fuzz targets (`infimix_io::fuzz`) on inputs mutated from the
//! seed corpus `fuzz/seeds/<target>/`.
//!
//! ```sh
//! cargo run -p infimix-io --example fuzz_readers -- --seconds 15
//! target/debug/examples/fuzz_readers --target state --seconds 300 --seed 7
//! target/debug/examples/fuzz_readers --target state --replay fuzz/artifacts/stable/state/crash-...
//! ```
//!
//! Options: `--seconds S` and `--runs N` per target (whichever ends first;
//! 10 s when neither is given), `--seed N` (printed; default 1), `--target
//! NAME` (repeatable; default csv, toml and state), `--seeds DIR` and
//! `--artifacts DIR` (default `fuzz/seeds` and `fuzz/artifacts/stable`),
//! `--timeout S` (an execution longer than this is a failure; default 10),
//! `--trace` (write each input to `<artifacts>/<target>/current` before running
//! it), `--replay FILE...` (run the check on files, panics not caught).
//!
//! Without coverage instrumentation (that needs nightly and libFuzzer), the
//! feedback is the readers' answers: an input whose outcome (acceptance, or
//! the error message with numbers and quoted text left out) has not been seen
//! joins the corpus, and so do some accepted inputs (as many at most). Mutations: libFuzzer's byte-level ones (bit flips,
//! interesting bytes, inserts, deletes, copies, splices and crossovers with
//! other corpus entries), token-level ones (numbers replaced by values such as
//! NaN, inf, 1e308, -0 or 2^64; words by words of the corpus), line-level ones
//! (delete, duplicate, swap, BOM, CRLF, blank lines, unicode), and for state
//! files (JSON) and run files (TOML) structure-aware ones on the parsed tree
//! (a value replaced, scaled or retyped, an entry removed, duplicated,
//! renamed or added), written back as text.
//!
//! The sequence of inputs of a target is a function of the seed alone, so a
//! run that ends at execution k is replayed by the same `--seed` with `--runs
//! k`. A panic is caught, its input written to `<artifacts>/<target>/crash-<hash>`
//! and the process exits with status 1; so does an execution longer than
//! `--timeout`. An abort (stack overflow, or an allocation above 1 GiB, which
//! this fuzzer refuses) ends the process at once: rerun with `--trace` to keep
//! the input.

use infimix_io::fuzz::{Outcome, check_csv, check_state, check_toml};
use serde_json::Value;
use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::HashSet;
use std::io::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Allocations above this fail (and abort): an input must not make a reader
/// take the memory of a machine shared with other work.
const ALLOCATION_LIMIT: usize = 1 << 30;

struct Capped;

// SAFETY: forwards to the system allocator; refusing returns null, which the
// caller handles (`handle_alloc_error` aborts).
unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOCATION_LIMIT {
            return refuse(layout.size());
        }
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > ALLOCATION_LIMIT {
            return refuse(layout.size());
        }
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > ALLOCATION_LIMIT {
            return refuse(new_size);
        }
        // SAFETY: the caller's contract, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

fn refuse(size: usize) -> *mut u8 {
    let _ = writeln!(
        std::io::stderr(),
        "fuzz_readers: an input made a reader ask for {size} bytes (the limit is {ALLOCATION_LIMIT}); \
         rerun this target with the same --seed and --trace to keep the input"
    );
    std::ptr::null_mut()
}

#[global_allocator]
static ALLOCATOR: Capped = Capped;

/// SplitMix64 (Steele, Lea and Flood 2014): small, fast, and the same stream
/// on every platform and version, which is all a fuzzer needs.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`; the bias of the modulo is of no matter here).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// FNV-1a: a hash that is the same on every run (for signals and file names).
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[derive(Clone, Copy, PartialEq)]
enum Tree {
    Text,
    Json,
    Toml,
}

struct Target {
    name: &'static str,
    check: fn(&[u8]) -> Outcome,
    tree: Tree,
}

const TARGETS: [Target; 3] = [
    Target {
        name: "csv",
        check: check_csv,
        tree: Tree::Text,
    },
    Target {
        name: "toml",
        check: check_toml,
        tree: Tree::Toml,
    },
    Target {
        name: "state",
        check: check_state,
        tree: Tree::Json,
    },
];

/// Inputs longer than this are cut: the readers' paths do not need more.
const MAX_LEN: usize = 1 << 16;
/// The most inputs a target's corpus holds (the seeds are never dropped).
const MAX_CORPUS: usize = 2048;

const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-0.0",
    "0.0",
    "1",
    "-1",
    "2",
    "3",
    "7",
    "+1",
    ".5",
    "5.",
    "1e",
    "1e-",
    "00",
    "0x10",
    "1_000",
    "NaN",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "+inf",
    "Infinity",
    "1e308",
    "1.7976931348623157e308",
    "1.8e308",
    "-1e308",
    "1e400",
    "-1e400",
    "1e-300",
    "5e-324",
    "2.5e-324",
    "1e-400",
    "255",
    "256",
    "65535",
    "65536",
    "1000000",
    "1000000000",
    "2147483647",
    "2147483648",
    "4294967295",
    "4294967296",
    "9007199254740992",
    "9007199254740993",
    "9223372036854775807",
    "9223372036854775808",
    "-9223372036854775808",
    "-9223372036854775809",
    "18446744073709551615",
    "18446744073709551616",
    "100000000000000000000000000000",
    "0.1",
    "0.30000000000000004",
    "1e-8",
    "1e8",
];

const STRINGS: &[&str] = &[
    "",
    " ",
    "true",
    "false",
    "null",
    "NaN",
    "inf",
    "-inf",
    "\u{feff}",
    "\u{e9}",
    "\u{2028}",
    "\u{ff11}",
    "\u{663}",
    "\u{1f600}",
    "\u{0}",
    "\\",
    "\"",
    "'",
    "#",
    "x",
];

/// Bytes a reader treats specially somewhere.
const BYTES: &[u8] = b"\0\x7f\x80\xff\n\r\t ,;\"'#[]{}:=.-+eE0129_\\/";

/// The mutator of one target: its corpus, the words of its seeds, a stream.
struct Mutator {
    rng: SplitMix64,
    words: Vec<Vec<u8>>,
    tree: Tree,
}

impl Mutator {
    fn mutate(&mut self, input: &mut Vec<u8>, corpus: &[Vec<u8>]) {
        let rounds = 1 + self.rng.below(4);
        for _ in 0..rounds {
            // For state and run files, half the mutations are of the tree.
            let kind = if self.tree != Tree::Text && self.rng.chance(2) {
                12
            } else {
                self.rng.below(12)
            };
            match kind {
                0 => self.flip_bit(input),
                1 => self.set_byte(input),
                2 => self.insert_bytes(input),
                3 => self.delete_range(input),
                4 => self.copy_range(input),
                5 => self.splice(input, corpus),
                6 => self.crossover(input, corpus),
                7 => self.replace_number(input),
                8 => self.replace_word(input),
                9 => self.insert_word(input),
                10 => self.line_op(input, corpus),
                11 => self.text_op(input),
                _ => {
                    if !self.tree_op(input, corpus) {
                        self.replace_number(input);
                    }
                }
            }
        }
        input.truncate(MAX_LEN);
    }

    fn flip_bit(&mut self, input: &mut [u8]) {
        if !input.is_empty() {
            let i = self.rng.below(input.len());
            input[i] ^= 1 << self.rng.below(8);
        }
    }

    fn set_byte(&mut self, input: &mut [u8]) {
        if !input.is_empty() {
            let i = self.rng.below(input.len());
            input[i] = *self.rng.pick(BYTES);
        }
    }

    fn insert_bytes(&mut self, input: &mut Vec<u8>) {
        let at = self.rng.below(input.len() + 1);
        let n = 1 + self.rng.below(4);
        let bytes: Vec<u8> = (0..n)
            .map(|_| {
                if self.rng.chance(2) {
                    *self.rng.pick(BYTES)
                } else {
                    self.rng.next() as u8
                }
            })
            .collect();
        input.splice(at..at, bytes);
    }

    fn range(&mut self, len: usize) -> (usize, usize) {
        let start = self.rng.below(len);
        let max = (len - start).min(if self.rng.chance(4) { len } else { 16 });
        (start, start + 1 + self.rng.below(max))
    }

    fn delete_range(&mut self, input: &mut Vec<u8>) {
        if !input.is_empty() {
            let (a, b) = self.range(input.len());
            input.drain(a..b);
        }
    }

    fn copy_range(&mut self, input: &mut Vec<u8>) {
        if !input.is_empty() {
            let (a, b) = self.range(input.len());
            let chunk = input[a..b].to_vec();
            let at = self.rng.below(input.len() + 1);
            input.splice(at..at, chunk);
        }
    }

    fn splice(&mut self, input: &mut Vec<u8>, corpus: &[Vec<u8>]) {
        let other = self.rng.pick(corpus);
        if !other.is_empty() {
            let (a, b) = self.range(other.len());
            let at = self.rng.below(input.len() + 1);
            input.splice(at..at, other[a..b].iter().copied());
        }
    }

    fn crossover(&mut self, input: &mut Vec<u8>, corpus: &[Vec<u8>]) {
        let other = self.rng.pick(corpus);
        let cut = self.rng.below(input.len() + 1);
        let from = self.rng.below(other.len() + 1);
        input.truncate(cut);
        input.extend_from_slice(&other[from..]);
    }

    fn replace_number(&mut self, input: &mut Vec<u8>) {
        let spans = number_spans(input);
        if spans.is_empty() {
            return self.insert_word(input);
        }
        let (a, b) = *self.rng.pick(&spans);
        let new: Vec<u8> = match self.rng.below(4) {
            0 => {
                // A nearby or scaled value of the same number.
                let old = String::from_utf8_lossy(&input[a..b]).into_owned();
                match old.parse::<f64>() {
                    Ok(v) => {
                        let v = match self.rng.below(5) {
                            0 => v + 1.0,
                            1 => v - 1.0,
                            2 => -v,
                            3 => v * 1e10,
                            _ => v / 1e10,
                        };
                        format!("{v:?}").into_bytes()
                    }
                    Err(_) => self.rng.pick(NUMBERS).as_bytes().to_vec(),
                }
            }
            _ => self.rng.pick(NUMBERS).as_bytes().to_vec(),
        };
        input.splice(a..b, new);
    }

    fn replace_word(&mut self, input: &mut Vec<u8>) {
        let spans = word_spans(input);
        if spans.is_empty() || self.words.is_empty() {
            return self.insert_word(input);
        }
        let (a, b) = *self.rng.pick(&spans);
        let new = self.rng.pick(&self.words).clone();
        input.splice(a..b, new);
    }

    fn insert_word(&mut self, input: &mut Vec<u8>) {
        let word: Vec<u8> = match self.rng.below(3) {
            0 if !self.words.is_empty() => self.rng.pick(&self.words).clone(),
            1 => self.rng.pick(NUMBERS).as_bytes().to_vec(),
            _ => self.rng.pick(STRINGS).as_bytes().to_vec(),
        };
        let at = self.rng.below(input.len() + 1);
        input.splice(at..at, word);
    }

    fn line_op(&mut self, input: &mut Vec<u8>, corpus: &[Vec<u8>]) {
        let mut lines: Vec<Vec<u8>> = input.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
        let i = self.rng.below(lines.len());
        match self.rng.below(5) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let line = lines[i].clone();
                lines.insert(i, line);
            }
            2 => {
                let j = self.rng.below(lines.len());
                lines.swap(i, j);
            }
            3 => {
                let other = self.rng.pick(corpus);
                let others: Vec<&[u8]> = other.split(|&b| b == b'\n').collect();
                lines.insert(i, self.rng.pick(&others).to_vec());
            }
            _ => lines.insert(i, Vec::new()),
        }
        *input = lines.join(&b'\n');
    }

    fn text_op(&mut self, input: &mut Vec<u8>) {
        match self.rng.below(6) {
            0 => {
                input.splice(0..0, "\u{feff}".bytes());
            }
            1 => {
                let crlf: Vec<u8> = input
                    .iter()
                    .flat_map(|&b| {
                        if b == b'\n' {
                            vec![b'\r', b'\n']
                        } else {
                            vec![b]
                        }
                    })
                    .collect();
                *input = crlf;
            }
            2 => {
                if input.last() == Some(&b'\n') {
                    input.pop();
                } else {
                    input.extend_from_slice(b"\n\n");
                }
            }
            3 => {
                let s = self.rng.pick(STRINGS).as_bytes();
                let at = self.rng.below(input.len() + 1);
                input.splice(at..at, s.iter().copied());
            }
            4 => {
                // Whitespace around a token.
                let at = self.rng.below(input.len() + 1);
                let choices: [&[u8]; 5] = [b" ", b"\t", b"  ", b"\r", b"\n"];
                let ws = *self.rng.pick(&choices);
                input.splice(at..at, ws.iter().copied());
            }
            _ => {
                // A run of bytes in upper case (NAN, INF, E notation).
                if !input.is_empty() {
                    let (a, b) = self.range(input.len());
                    input[a..b].make_ascii_uppercase();
                }
            }
        }
    }

    /// A mutation of the parsed tree; false when the input does not parse or
    /// the result cannot be written in the target's format.
    fn tree_op(&mut self, input: &mut Vec<u8>, corpus: &[Vec<u8>]) -> bool {
        let Some(mut tree) = parse_tree(self.tree, input) else {
            return false;
        };
        let donor = parse_tree(self.tree, self.rng.pick::<Vec<u8>>(corpus));
        let mut nodes = Vec::new();
        collect_pointers(&tree, String::new(), &mut nodes);
        let pointer = self.rng.pick(&nodes).clone();
        let replacement = self.tree_value(&tree, donor.as_ref());
        let Some(node) = tree.pointer_mut(&pointer) else {
            return false;
        };
        match node {
            Value::Array(items) if !items.is_empty() && self.rng.chance(2) => {
                let i = self.rng.below(items.len());
                match self.rng.below(4) {
                    0 => {
                        items.remove(i);
                    }
                    1 => {
                        let item = items[i].clone();
                        items.insert(i, item);
                    }
                    2 => items.truncate(i),
                    _ => items.push(replacement),
                }
            }
            Value::Object(map) if !map.is_empty() && self.rng.chance(2) => {
                let keys: Vec<String> = map.keys().cloned().collect();
                let key = self.rng.pick(&keys).clone();
                match self.rng.below(3) {
                    0 => {
                        map.remove(&key);
                    }
                    1 => {
                        let value = map.remove(&key).expect("a key of the map");
                        map.insert(self.word_string(), value);
                    }
                    _ => {
                        map.insert(self.word_string(), replacement);
                    }
                }
            }
            Value::Number(n) if self.rng.chance(2) => {
                let v = n.as_f64().unwrap_or(0.0);
                let scaled = match self.rng.below(6) {
                    0 => v * 2.0,
                    1 => v * 0.5,
                    2 => -v,
                    3 => v + 1.0,
                    4 => v * 1e100,
                    _ => v * 1e-100,
                };
                *node = if scaled.fract() == 0.0 && scaled.abs() < 1e18 && self.rng.chance(2) {
                    Value::from(scaled as i64)
                } else {
                    Value::from(scaled)
                };
            }
            _ => *node = replacement,
        }
        match write_tree(self.tree, &tree, self.rng.chance(2)) {
            Some(text) => {
                *input = text;
                true
            }
            None => false,
        }
    }

    /// A value to put somewhere in `tree`: an interesting scalar, a word, an
    /// empty container, or a copy of a node of `tree` or of `donor`.
    fn tree_value(&mut self, tree: &Value, donor: Option<&Value>) -> Value {
        match self.rng.below(8) {
            0 => Value::Null,
            1 => Value::Bool(self.rng.chance(2)),
            2 => {
                let ints = [0, 1, -1, 2, 3, i64::MAX, i64::MIN, 1 << 53, (1 << 53) + 1];
                Value::from(*self.rng.pick(&ints))
            }
            3 => {
                if self.rng.chance(2) {
                    Value::from(u64::MAX)
                } else {
                    let floats = [
                        -0.0,
                        0.5,
                        1e308,
                        -1e308,
                        f64::MAX,
                        5e-324,
                        1e-300,
                        f64::EPSILON,
                        0.1,
                    ];
                    Value::from(*self.rng.pick(&floats))
                }
            }
            4 => Value::String(self.word_string()),
            5 => {
                if self.rng.chance(2) {
                    Value::Array(Vec::new())
                } else {
                    Value::Object(serde_json::Map::new())
                }
            }
            _ => {
                let source = match donor {
                    Some(d) if self.rng.chance(2) => d,
                    _ => tree,
                };
                let mut nodes = Vec::new();
                collect_pointers(source, String::new(), &mut nodes);
                let p = self.rng.pick(&nodes);
                source.pointer(p).cloned().unwrap_or(Value::Null)
            }
        }
    }

    fn word_string(&mut self) -> String {
        if self.words.is_empty() || self.rng.chance(4) {
            self.rng.pick(STRINGS).to_string()
        } else {
            String::from_utf8_lossy(self.rng.pick::<Vec<u8>>(&self.words)).into_owned()
        }
    }
}

fn parse_tree(tree: Tree, input: &[u8]) -> Option<Value> {
    match tree {
        Tree::Text => None,
        Tree::Json => serde_json::from_slice(input).ok(),
        Tree::Toml => {
            let table: toml::Table = toml::from_str(std::str::from_utf8(input).ok()?).ok()?;
            serde_json::to_value(table).ok()
        }
    }
}

fn write_tree(tree: Tree, value: &Value, pretty: bool) -> Option<Vec<u8>> {
    match tree {
        Tree::Text => None,
        Tree::Json if pretty => serde_json::to_vec_pretty(value).ok(),
        Tree::Json => serde_json::to_vec(value).ok(),
        Tree::Toml => {
            let table = toml::Table::try_from(value).ok()?;
            let text = if pretty {
                toml::to_string_pretty(&table)
            } else {
                toml::to_string(&table)
            };
            text.ok().map(String::into_bytes)
        }
    }
}

/// The JSON pointers of every node of `value` (at most 4096).
fn collect_pointers(value: &Value, at: String, out: &mut Vec<String>) {
    if out.len() >= 4096 {
        return;
    }
    match value {
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                collect_pointers(v, format!("{at}/{i}"), out);
            }
        }
        Value::Object(map) => {
            for (k, v) in map {
                let key = k.replace('~', "~0").replace('/', "~1");
                collect_pointers(v, format!("{at}/{key}"), out);
            }
        }
        _ => {}
    }
    out.push(at);
}

/// The byte ranges of the numbers of `input` (not parts of words like `v1`).
fn number_spans(input: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < input.len() {
        let b = input[i];
        let starts = b.is_ascii_digit()
            || (matches!(b, b'-' | b'+' | b'.')
                && input.get(i + 1).is_some_and(u8::is_ascii_digit));
        let in_word = i > 0 && (input[i - 1].is_ascii_alphanumeric() || input[i - 1] == b'_');
        if starts && !in_word {
            let start = i;
            i += 1;
            while i < input.len()
                && (input[i].is_ascii_digit() || matches!(input[i], b'.' | b'e' | b'E' | b'_'))
                || (i < input.len()
                    && matches!(input[i], b'-' | b'+')
                    && matches!(input[i - 1], b'e' | b'E'))
            {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// The byte ranges of the words of `input` (letters, digits, `_` and `-`,
/// starting with a letter or `_`).
fn word_spans(input: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < input.len() {
        if input[i].is_ascii_alphabetic() || input[i] == b'_' {
            let start = i;
            while i < input.len()
                && (input[i].is_ascii_alphanumeric() || matches!(input[i], b'_' | b'-'))
            {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// The features of an outcome, one per reader call: its index and its answer
/// (acceptance, or the error message without numbers, quoted text and the
/// excerpt of the input that TOML errors show), hashed. An input with a
/// feature not seen before joins the corpus.
fn features(outcome: &Outcome) -> Vec<u64> {
    let mut out = Vec::with_capacity(outcome.results.len());
    for (i, r) in outcome.results.iter().enumerate() {
        let mut shape = vec![i as u8];
        match r {
            Ok(()) => shape.extend_from_slice(b"ok"),
            Err(e) => {
                for line in e.lines() {
                    let t = line.trim_start();
                    let excerpt = t.starts_with('|')
                        || (t.starts_with(|c: char| c.is_ascii_digit()) && t.contains(" |"));
                    if !excerpt {
                        shape_of(line, &mut shape);
                        shape.push(b'\n');
                    }
                }
            }
        }
        out.push(fnv(&shape));
    }
    out
}

/// `line` without numbers (`#` in place of each), quoted text (`"..."`, with
/// escapes, `` `...` `` and `'...'`) and values echoed in braces or brackets
/// (a bracketed name such as `[algorithm]` stays), at most 120 bytes.
fn shape_of(line: &str, shape: &mut Vec<u8>) {
    let mut quote = None;
    let mut escaped = false;
    let mut depth = 0usize;
    let mut inside = Vec::new();
    let mut number = false;
    let start = shape.len();
    for b in line.bytes() {
        if shape.len() - start >= 120 {
            break;
        }
        let digit = b.is_ascii_digit() || (number && matches!(b, b'.' | b'e' | b'E' | b'-' | b'+'));
        match quote {
            Some(_) if escaped => escaped = false,
            Some(_) if b == b'\\' => escaped = true,
            Some(q) if b == q => quote = None,
            Some(_) => {}
            None if b == b'"' || b == b'`' => quote = Some(b),
            // An opening single quote, not an apostrophe.
            None if b == b'\'' && matches!(shape.last(), None | Some(b' ' | b'(')) => {
                quote = Some(b)
            }
            None if b == b'{' || b == b'[' => {
                if depth == 0 {
                    inside.clear();
                }
                depth += 1;
                inside.push(b);
            }
            None if depth > 0 && (b == b'}' || b == b']') => {
                depth -= 1;
                if depth > 0 {
                    inside.push(b);
                    continue;
                }
                let name = inside.len() > 1
                    && inside[0] == b'['
                    && inside[1..]
                        .iter()
                        .all(|c| c.is_ascii_alphabetic() || matches!(c, b'.' | b'_' | b'-'));
                if name {
                    shape.extend_from_slice(&inside);
                } else {
                    shape.push(inside[0]);
                }
                shape.push(b);
            }
            None if depth > 0 => inside.push(b),
            None if digit => {
                if !number {
                    shape.push(b'#');
                }
            }
            None => shape.push(b),
        }
        number = digit && quote.is_none() && depth == 0;
    }
}

/// The message of the last panic, recorded by the hook instead of printed.
static PANIC: Mutex<Option<String>> = Mutex::new(None);
/// The input being run, for the watchdog.
static CURRENT: Mutex<Vec<u8>> = Mutex::new(Vec::new());
/// When the current execution began (milliseconds since START_MS's origin),
/// 0 between executions.
static EXEC_START_MS: AtomicU64 = AtomicU64::new(0);
static DONE: AtomicBool = AtomicBool::new(false);

struct Options {
    seconds: f64,
    runs: u64,
    seed: u64,
    targets: Vec<&'static Target>,
    seeds: PathBuf,
    artifacts: PathBuf,
    timeout: f64,
    trace: bool,
    replay: Vec<PathBuf>,
}

fn parse_args() -> Result<Options, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let root = root.canonicalize().unwrap_or(root);
    let mut o = Options {
        seconds: f64::NAN,
        runs: u64::MAX,
        seed: 1,
        targets: Vec::new(),
        seeds: root.join("seeds"),
        artifacts: root.join("artifacts/stable"),
        timeout: 10.0,
        trace: false,
        replay: Vec::new(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--seconds" => o.seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--runs" => o.runs = value()?.parse().map_err(|e| format!("--runs: {e}"))?,
            "--seed" => o.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--timeout" => o.timeout = value()?.parse().map_err(|e| format!("--timeout: {e}"))?,
            "--seeds" => o.seeds = value()?.into(),
            "--artifacts" => o.artifacts = value()?.into(),
            "--trace" => o.trace = true,
            "--target" => {
                let name = value()?;
                let t = TARGETS.iter().find(|t| t.name == name).ok_or(format!(
                    "unknown target {name:?}; the targets are csv, toml and state"
                ))?;
                o.targets.push(t);
            }
            "--replay" => {
                o.replay.push(value()?.into());
                o.replay.extend(args.by_ref().map(PathBuf::from));
            }
            _ => {
                return Err(format!(
                    "unknown argument {a:?} (see the example's documentation)"
                ));
            }
        }
    }
    if o.seconds.is_nan() {
        o.seconds = if o.runs == u64::MAX {
            10.0
        } else {
            f64::INFINITY
        };
    }
    if o.targets.is_empty() {
        o.targets = TARGETS.iter().collect();
    }
    Ok(o)
}

fn main() {
    let o = match parse_args() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("fuzz_readers: {e}");
            std::process::exit(2);
        }
    };
    if !o.replay.is_empty() {
        let [target] = o.targets[..] else {
            eprintln!("fuzz_readers: --replay needs one --target");
            std::process::exit(2);
        };
        for file in &o.replay {
            let data = std::fs::read(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
            let outcome = (target.check)(&data);
            println!("{}: {:?}", file.display(), outcome.results);
        }
        return;
    }
    std::panic::set_hook(Box::new(|info| {
        *PANIC.lock().unwrap_or_else(|e| e.into_inner()) = Some(info.to_string());
    }));
    let origin = Instant::now();
    let now_ms = move || origin.elapsed().as_millis() as u64 + 1;
    let seconds = if o.seconds.is_finite() {
        format!("{} s", o.seconds)
    } else {
        "no time limit".to_string()
    };
    let runs = if o.runs == u64::MAX {
        String::new()
    } else {
        format!(", at most {} runs", o.runs)
    };
    println!("fuzz_readers: seed {}, {seconds}{runs} per target", o.seed);
    println!(
        "{:<6} {:>10} {:>8} {:>9} {:>8} {:>7} {:>8} {:>8} {:>7}",
        "target",
        "executions",
        "seconds",
        "per s",
        "accepted",
        "corpus",
        "signals",
        "slowest",
        "crashes"
    );
    let mut failed = false;
    for target in &o.targets {
        DONE.store(false, Ordering::SeqCst);
        let timeout_ms = (o.timeout * 1000.0) as u64;
        let result = std::thread::scope(|s| {
            let worker = std::thread::Builder::new()
                .name(target.name.into())
                .stack_size(8 << 20)
                .spawn_scoped(s, || run_target(target, &o, now_ms))
                .expect("a worker thread");
            while !DONE.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(20));
                let start = EXEC_START_MS.load(Ordering::SeqCst);
                if start != 0 && now_ms().saturating_sub(start) > timeout_ms {
                    let input = CURRENT.lock().unwrap_or_else(|e| e.into_inner()).clone();
                    let file = save(&o.artifacts, target.name, "timeout", &input);
                    println!(
                        "{}: an execution ran longer than {} s; its input is {}",
                        target.name,
                        o.timeout,
                        file.display()
                    );
                    std::process::exit(1);
                }
            }
            worker.join().unwrap_or_else(|_| {
                let message = PANIC.lock().unwrap_or_else(|e| e.into_inner()).take();
                panic!("the fuzzer itself panicked: {message:?}")
            })
        });
        match result {
            Ok(stats) => {
                println!(
                    "{:<6} {:>10} {:>8.1} {:>9.0} {:>8} {:>7} {:>8} {:>7.3}s {:>7}",
                    target.name,
                    stats.executions,
                    stats.seconds,
                    stats.executions as f64 / stats.seconds.max(1e-9),
                    stats.accepted,
                    stats.corpus,
                    stats.signals,
                    stats.slowest,
                    stats.crashes.len()
                );
                for (file, message) in &stats.crashes {
                    failed = true;
                    println!(
                        "{}: crash, input in {}:\n{message}",
                        target.name,
                        file.display()
                    );
                }
            }
            Err(e) => {
                eprintln!("fuzz_readers: {}: {e}", target.name);
                std::process::exit(2);
            }
        }
    }
    if failed {
        println!(
            "replay a crash with: cargo run -p infimix-io --example fuzz_readers -- --target NAME --replay FILE"
        );
        std::process::exit(1);
    }
}

struct Stats {
    executions: u64,
    seconds: f64,
    accepted: u64,
    corpus: usize,
    signals: usize,
    slowest: f64,
    crashes: Vec<(PathBuf, String)>,
}

fn run_target(target: &Target, o: &Options, now_ms: impl Fn() -> u64) -> Result<Stats, String> {
    let result = run_target_inner(target, o, now_ms);
    DONE.store(true, Ordering::SeqCst);
    result
}

fn run_target_inner(
    target: &Target,
    o: &Options,
    now_ms: impl Fn() -> u64,
) -> Result<Stats, String> {
    let dir = o.seeds.join(target.name);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("cannot read the seeds {}: {e}", dir.display()))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    files.sort();
    let mut corpus = Vec::new();
    for f in &files {
        corpus.push(std::fs::read(f).map_err(|e| format!("{}: {e}", f.display()))?);
    }
    if corpus.is_empty() {
        return Err(format!("no seeds in {}", dir.display()));
    }
    let seeds = corpus.len();
    let mut words: HashSet<Vec<u8>> = HashSet::new();
    for input in &corpus {
        for (a, b) in word_spans(input) {
            words.insert(input[a..b].to_vec());
        }
    }
    let mut words: Vec<Vec<u8>> = words.into_iter().collect();
    words.sort();
    let mut mutator = Mutator {
        rng: SplitMix64(o.seed ^ fnv(target.name.as_bytes())),
        words,
        tree: target.tree,
    };
    let trace = o.artifacts.join(target.name).join("current");
    if o.trace {
        std::fs::create_dir_all(trace.parent().expect("a directory"))
            .map_err(|e| format!("{}: {e}", trace.display()))?;
    }
    let start = Instant::now();
    let mut stats = Stats {
        executions: 0,
        seconds: 0.0,
        accepted: 0,
        corpus: 0,
        signals: 0,
        slowest: 0.0,
        crashes: Vec::new(),
    };
    let mut signals = HashSet::new();
    let (mut kept_new, mut kept_accepted) = (0usize, 0usize);
    let mut input = Vec::new();
    let mut i = 0;
    while stats.executions < o.runs && start.elapsed().as_secs_f64() < o.seconds {
        let mutated = i >= seeds;
        if !mutated {
            input.clone_from(&corpus[i]);
            i += 1;
        } else {
            input.clone_from(mutator.rng.pick(&corpus));
            mutator.mutate(&mut input, &corpus);
        }
        CURRENT
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone_from(&input);
        if o.trace {
            std::fs::write(&trace, &input).map_err(|e| format!("{}: {e}", trace.display()))?;
        }
        let began = Instant::now();
        EXEC_START_MS.store(now_ms(), Ordering::SeqCst);
        let result = catch_unwind(AssertUnwindSafe(|| (target.check)(&input)));
        EXEC_START_MS.store(0, Ordering::SeqCst);
        stats.slowest = stats.slowest.max(began.elapsed().as_secs_f64());
        stats.executions += 1;
        match result {
            Ok(outcome) => {
                stats.accepted += u64::from(outcome.accepted());
                let mut new = false;
                for f in features(&outcome) {
                    new |= signals.insert(f);
                }
                // Accepted inputs go deeper than refused ones: keep some of
                // them even when they bring nothing new (at most as many as
                // the inputs kept for something new).
                let also = outcome.accepted() && kept_accepted < kept_new && mutator.rng.chance(8);
                if mutated && (new || also) {
                    if new {
                        kept_new += 1;
                    } else {
                        kept_accepted += 1;
                    }
                    if corpus.len() < MAX_CORPUS {
                        corpus.push(input.clone());
                    } else {
                        let j = seeds + mutator.rng.below(MAX_CORPUS - seeds);
                        corpus[j].clone_from(&input);
                    }
                }
            }
            Err(_) => {
                let message = PANIC
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .take()
                    .unwrap_or_else(|| "a panic without a message".into());
                let file = save(&o.artifacts, target.name, "crash", &input);
                stats.crashes.push((file, message));
                break;
            }
        }
    }
    stats.seconds = start.elapsed().as_secs_f64();
    stats.corpus = corpus.len();
    stats.signals = signals.len();
    Ok(stats)
}

/// Writes `input` to `<artifacts>/<target>/<kind>-<hash>` and returns the path.
fn save(artifacts: &Path, target: &str, kind: &str, input: &[u8]) -> PathBuf {
    let dir = artifacts.join(target);
    let file = dir.join(format!("{kind}-{:016x}", fnv(input)));
    if let Err(e) = std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&file, input)) {
        eprintln!("fuzz_readers: cannot write {}: {e}", file.display());
    }
    file
}
