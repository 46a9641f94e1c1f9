//! Trajectory files (`Trajectory::read`, path only) in each format, and the format guess.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_fuzz::Scratch;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("trajectory"));

fuzz_target!(|data: &[u8]| {
    let path = SCRATCH.write("trajectory.txt", data);
    for format in [
        TrajectoryFormat::Tum,
        TrajectoryFormat::Euroc,
        TrajectoryFormat::Kitti,
    ] {
        let _ = Trajectory::read(&path, format);
    }
    let _ = TrajectoryFormat::guess(&path);
});
