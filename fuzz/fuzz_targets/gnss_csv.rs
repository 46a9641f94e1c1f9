//! GNSS fix csv files (`slam_dataset::gnss::parse_fix_csv`).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use slam_dataset::gnss::parse_fix_csv;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_fix_csv(text, Path::new("fuzz.csv"));
    }
});
