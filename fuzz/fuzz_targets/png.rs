//! PNG images of any size, bit depth and colour type through the project's loaders (path
//! only): ORB's gray loader, a EuRoC stereo pair, a TUM colour and depth image.
#![no_main]

use std::sync::LazyLock;

use libfuzzer_sys::fuzz_target;
use slam_dataset::StereoFrame;
use slam_dataset::tum::StampedImage;
use slam_fuzz::Scratch;

static SCRATCH: LazyLock<Scratch> = LazyLock::new(|| Scratch::new("png"));

fuzz_target!(|data: &[u8]| {
    let path = SCRATCH.write("image.png", data);
    let _ = slam_orb::images::load_gray(&path);
    let pair = StereoFrame {
        stamp_ns: 0,
        left: path.clone(),
        right: path.clone(),
    };
    let _ = pair.load();
    let listed = StampedImage {
        stamp: 0.0,
        path,
        line: 1,
    };
    let _ = listed.load_rgb();
    let _ = listed.load_depth();
});
