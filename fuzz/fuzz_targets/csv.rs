//! The CSV readers: points (`infimix_io::csv::read_points`, line-numbered
//! errors) and rewards (`infimix_io::csv::parse_rewards`). Any input must give
//! a value or an error, never a panic; accepted values are finite and of the
//! right shape.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn scratch() -> &'static std::path::Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| tempfile::tempdir().expect("a temporary directory"))
        .path()
}

fuzz_target!(|data: &[u8]| {
    let path = scratch().join("points.csv");
    std::fs::write(&path, data).expect("write the input");
    if let Ok(p) = infimix_io::csv::read_points(&path) {
        assert!(p.n > 0 && p.d > 0);
        assert_eq!(p.data.len(), p.n * p.d);
        assert!(p.data.iter().all(|v| v.is_finite()));
    }
    for expected in [1, 3] {
        if let Ok(r) = infimix_io::csv::parse_rewards(data, "fuzz", expected) {
            assert_eq!(r.len(), expected);
            assert!(r.iter().all(|v| v.is_finite()));
        }
    }
});
