//! The CSV readers (points, weights, rewards): see `infimix_io::fuzz::check_csv`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    infimix_io::fuzz::check_csv(data);
});
