//! The TOML run-file reader and the resolution of its settings: see
//! `infimix_io::fuzz::check_toml`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    infimix_io::fuzz::check_toml(data);
});
