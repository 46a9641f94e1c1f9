//! ORB-SLAM3's settings files, both dialects (`parse_orb_slam_settings`: OpenCV's YAML
//! pre-pass, then the keys).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use slam_dataset::parse_orb_slam_settings;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_orb_slam_settings(Path::new("settings.yaml"), text);
    }
});
