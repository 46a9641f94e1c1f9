//! IMU noise parameters of Kalibr's `imu.yaml` or EuRoC's `imu0/sensor.yaml`
//! (`ImuNoise::from_yaml_str`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use slam_preint::ImuNoise;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = ImuNoise::from_yaml_str(text);
    }
});
