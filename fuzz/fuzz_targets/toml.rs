//! The TOML run-file reader (`infimix_io::run_file::parse_run_file`) and the
//! library's resolution of its settings: any input gives a configuration or an
//! error, never a panic; an accepted configuration written back as TOML reads
//! back to the same configuration and text.
#![no_main]

use infimix_io::run_file::{config_to_toml, parse_run_file};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(config) = parse_run_file(data, "fuzz").and_then(|s| Ok(s.resolve()?)) else {
        return;
    };
    // Writing can refuse what TOML cannot hold (e.g. a seed above 2^63).
    let Ok(text) = config_to_toml(&config) else {
        return;
    };
    let again = parse_run_file(text.as_bytes(), "again")
        .and_then(|s| Ok(s.resolve()?))
        .unwrap_or_else(|e| panic!("our own run file does not read back: {e:#}\n{text}"));
    assert_eq!(again, config);
    let text2 = config_to_toml(&again).expect("writes again");
    assert_eq!(text, text2);
});
