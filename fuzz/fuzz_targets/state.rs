//! The state-file reader: see `infimix_io::fuzz::check_state`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    infimix_io::fuzz::check_state(data);
});
