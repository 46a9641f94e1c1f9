//! KITTI odometry folders through `Kitti::open`: one stereo pair of 1x1 images, the input as
//! `calib.txt`, then as `times.txt` beside a valid `calib.txt`.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::Kitti;
use slam_fuzz::{Scratch, tiny_png};

/// `P0` and `P1` of a rectified pair with a 0.5 m baseline.
const CALIB: &[u8] =
    b"P0: 700 0 600 0 0 700 180 0 0 0 1 0\nP1: 700 0 600 -350 0 700 180 0 0 0 1 0\n";

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| {
    let scratch = Scratch::new("kitti");
    scratch.write("image_0/000000.png", &tiny_png());
    scratch.write("image_1/000000.png", &tiny_png());
    scratch
});

fuzz_target!(|data: &[u8]| {
    SCRATCH.write("calib.txt", data);
    let _ = Kitti::open(SCRATCH.root());
    SCRATCH.write("calib.txt", CALIB);
    SCRATCH.write("times.txt", data);
    let _ = Kitti::open(SCRATCH.root());
    SCRATCH.remove("times.txt");
});
