//! `sensor_msgs/Imu` in MCAP recordings (`imu::read_mcap_with`, path only): the only IMU
//! topic, and a named one.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::imu::read_mcap_with;
use slam_fuzz::Scratch;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("imu_mcap"));

fuzz_target!(|data: &[u8]| {
    let path = SCRATCH.write("imu.mcap", data);
    let _ = read_mcap_with(&path, None, |_, _| {});
    let _ = read_mcap_with(&path, Some("/imu0"), |_, _| {});
});
