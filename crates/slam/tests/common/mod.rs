//! What the long simulated tests share: a cheap rig.

use slam_sim::{Imaging, Scenario, StereoRig};

/// Half EuRoC's 752x480.
pub const HALF_EUROC: (u32, u32) = (376, 240);

/// `scenario` seen by an ideal rectified stereo pair at [`HALF_EUROC`] running at `rate_hz`,
/// without anti-aliasing: cheap to render and to track.
pub fn half_resolution(mut scenario: Scenario, rate_hz: f64) -> Scenario {
    let Imaging::Stereo(full) = &scenario.imaging else {
        panic!("a stereo scenario")
    };
    let k = full.left.camera.pinhole();
    // Pixel centres at integer coordinates: (c + 0.5) / 2 - 0.5 at half the size.
    let half = |c: f64| (c + 0.5) / 2.0 - 0.5;
    let mut rig = StereoRig::rectify(&StereoRig::euroc(), k.fx / 2.0, half(k.cx), half(k.cy));
    for camera in [&mut rig.left, &mut rig.right] {
        camera.resolution = HALF_EUROC;
        camera.rate_hz = rate_hz;
    }
    scenario.imaging = Imaging::Stereo(rig);
    scenario.supersampling = 1;
    scenario
}
