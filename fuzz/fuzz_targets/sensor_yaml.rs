//! EuRoC `sensor.yaml` files (path only): as a camera's, an IMU's, and for `T_BS` alone.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::sensor::{read_camera_yaml, read_imu_yaml, read_t_bs};
use slam_fuzz::Scratch;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("sensor_yaml"));

fuzz_target!(|data: &[u8]| {
    let path = SCRATCH.write("sensor.yaml", data);
    let _ = read_camera_yaml(&path);
    let _ = read_imu_yaml(&path);
    let _ = read_t_bs(&path);
});
