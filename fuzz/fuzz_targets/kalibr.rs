//! Kalibr's `camchain.yaml` and `imu.yaml` (`parse_kalibr_camchain`, `parse_kalibr_imu`), the
//! same text as either.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use slam_dataset::{parse_kalibr_camchain, parse_kalibr_imu};

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_kalibr_camchain(Path::new("camchain.yaml"), text, 20.0);
        let _ = parse_kalibr_imu(Path::new("imu.yaml"), text);
    }
});
