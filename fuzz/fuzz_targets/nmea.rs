//! NMEA 0183 logs (`slam_dataset::gnss::parse_nmea`).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use slam_dataset::gnss::parse_nmea;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_nmea(text, Path::new("fuzz.nmea"));
    }
});
