//! The checks of the fuzz targets: one function per reader of outside input,
//! called on arbitrary bytes by the cargo-fuzz targets of `fuzz/` (libFuzzer,
//! nightly) and by the stable fuzzer `examples/fuzz_readers.rs` that CI runs.
//!
//! Each check feeds `data` to the readers the `infimix` command line calls
//! and panics when a reader panics or when an accepted input breaks what the
//! reader promises (finite values of the shape reported; a run file or state
//! file written back reads back to the same text). A check never panics on an
//! input a reader refuses with an error: the [`Outcome`] it returns lists, per
//! reader call, acceptance or the error's message, which the stable fuzzer
//! uses as a coarse signal of the paths an input took.

use crate::csv::{csv_row, parse_points, parse_rewards, parse_weights};
use crate::run_file::{config_to_toml, parse_run_file};
use infimix::persist::StateFile;

/// What the readers made of one input: one entry per reader call, `Ok` when
/// the reader accepted the input, else its error message.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outcome {
    /// Acceptance or the error's message, in the order of the calls.
    pub results: Vec<Result<(), String>>,
}

impl Outcome {
    fn push<T, E: std::fmt::Display>(&mut self, r: &Result<T, E>) {
        self.results
            .push(r.as_ref().map(|_| ()).map_err(|e| format!("{e:#}")));
    }

    /// Whether some reader accepted the input.
    pub fn accepted(&self) -> bool {
        self.results.iter().any(Result::is_ok)
    }
}

/// The CSV readers: points ([`parse_points`], the reader of
/// `read_points`), weights for 1 and 3 points ([`parse_weights`]) and rewards
/// for batches of 1 and 3 ([`parse_rewards`]). Accepted values are finite and
/// of the shape reported; accepted points written as rows by [`csv_row`] read
/// back to the same values.
pub fn check_csv(data: &[u8]) -> Outcome {
    let mut out = Outcome::default();
    let points = parse_points(data, "fuzz");
    out.push(&points);
    if let Ok(p) = points {
        assert!(p.n > 0 && p.d > 0, "points of shape {} x {}", p.n, p.d);
        assert_eq!(p.data.len(), p.n * p.d);
        assert!(p.data.iter().all(|v| v.is_finite()));
        let rows: String = (0..p.n).map(|i| csv_row(p.point(i)) + "\n").collect();
        let again = parse_points(rows.as_bytes(), "again")
            .unwrap_or_else(|e| panic!("our own points do not read back: {e:#}\n{rows}"));
        assert_eq!((again.n, again.d), (p.n, p.d));
        assert!(
            again
                .data
                .iter()
                .zip(&p.data)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "points written as rows read back to other values:\n{rows}"
        );
    }
    for n in [1, 3] {
        let weights = parse_weights(data, "fuzz", n, "data");
        out.push(&weights);
        if let Ok(w) = weights {
            assert_eq!(w.len(), n);
            assert!(w.iter().all(|v| v.is_finite() && *v >= 0.0));
            assert!(w.iter().any(|v| *v > 0.0));
        }
        let rewards = parse_rewards(data, "fuzz", n);
        out.push(&rewards);
        if let Ok(r) = rewards {
            assert_eq!(r.len(), n);
            assert!(r.iter().all(|v| v.is_finite()));
        }
    }
    out
}

/// The TOML run-file reader ([`parse_run_file`]) and the library's resolution
/// of its settings (`RunSpec::resolve`): an accepted configuration written back
/// by [`config_to_toml`] reads back to the same configuration and text.
pub fn check_toml(data: &[u8]) -> Outcome {
    let mut out = Outcome::default();
    let config = parse_run_file(data, "fuzz").and_then(|s| Ok(s.resolve()?));
    out.push(&config);
    let Ok(config) = config else {
        return out;
    };
    // Writing can refuse what TOML cannot hold (e.g. a seed above 2^63).
    let text = config_to_toml(&config);
    out.push(&text);
    let Ok(text) = text else {
        return out;
    };
    let again = parse_run_file(text.as_bytes(), "again")
        .and_then(|s| Ok(s.resolve()?))
        .unwrap_or_else(|e| panic!("our own run file does not read back: {e:#}\n{text}"));
    assert_eq!(again, config);
    let text2 = config_to_toml(&again).expect("writes again");
    assert_eq!(text, text2);
    out
}

/// The state-file reader ([`StateFile::from_text`]; JSON state files of
/// ask/tell runs and `solve` checkpoints, versions 1 to 3): an accepted state
/// written back reads back to the same text.
pub fn check_state(data: &[u8]) -> Outcome {
    let mut out = Outcome::default();
    let state = StateFile::from_text(data, "fuzz");
    out.push(&state);
    let Ok(state) = state else {
        return out;
    };
    let text = state.to_text().expect("an accepted state can be written");
    match StateFile::from_text(text.as_bytes(), "again") {
        Ok(again) => assert_eq!(again.to_text().expect("written again"), text),
        Err(e) => panic!("our own state file does not read back: {e}"),
    }
    out
}
