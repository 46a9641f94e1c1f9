//! IMU csv files (`imu::read_csv_with`, path only), with each time unit.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::imu::{TimeUnit, read_csv_with};
use slam_fuzz::Scratch;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("imu_csv"));

fuzz_target!(|data: &[u8]| {
    let path = SCRATCH.write("imu.csv", data);
    for unit in [TimeUnit::Auto, TimeUnit::Nanoseconds, TimeUnit::Seconds] {
        let _ = read_csv_with(&path, unit, |_, _| {});
    }
});
