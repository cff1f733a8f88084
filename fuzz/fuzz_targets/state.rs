//! The state-file reader (`infimix::persist::StateFile::from_text`): any input
//! gives a state or an error, never a panic; an accepted state written back
//! reads back to the same text.
#![no_main]

use infimix::persist::StateFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(state) = StateFile::from_text(data, "fuzz") else {
        return;
    };
    let text = state.to_text().expect("an accepted state can be written");
    match StateFile::from_text(text.as_bytes(), "again") {
        Ok(again) => assert_eq!(again.to_text().expect("written again"), text),
        Err(e) => panic!("our own state file does not read back: {e}"),
    }
});
