//! TUM RGB-D listings through `TumRgbd::open` (a folder): the input as `rgb.txt` (beside an
//! empty `depth.txt`), then as `accelerometer.txt` (beside empty lists). An image a listing
//! names must exist: `frame.png` does, so inputs that list it get past the first row.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::TumRgbd;
use slam_dataset::tum::DEFAULT_MAX_DIFFERENCE;
use slam_fuzz::{Scratch, tiny_png};

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| {
    let scratch = Scratch::new("tum");
    scratch.write("frame.png", &tiny_png());
    scratch
});

fuzz_target!(|data: &[u8]| {
    SCRATCH.write("depth.txt", b"");
    SCRATCH.write("rgb.txt", data);
    if let Ok(tum) = TumRgbd::open(SCRATCH.root()) {
        let _ = tum.associate(DEFAULT_MAX_DIFFERENCE, 0.0);
    }
    SCRATCH.write("rgb.txt", b"");
    SCRATCH.write("accelerometer.txt", data);
    let _ = TumRgbd::open(SCRATCH.root());
    SCRATCH.remove("accelerometer.txt");
});
