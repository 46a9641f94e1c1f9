//! Support shared by the image tests (geometry, ORB).

use slam_sim::{Scenario, Simulation, StereoRig};

/// The simulation of a preset scenario.
pub fn simulate(preset: &str, seconds: f64, seed: u64) -> Simulation {
    Simulation::new(&Scenario::preset(preset, seconds, seed).unwrap()).unwrap()
}

/// The rig of the rectified presets and its `fx · baseline` (disparity = fb / depth).
pub fn rectified_rig() -> (StereoRig, f64) {
    let rig = StereoRig::euroc_rectified();
    let fb = rig.left.camera.pinhole().fx * rig.baseline();
    (rig, fb)
}
