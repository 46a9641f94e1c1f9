//! Tracking on simulated sequences with exact ground truth (slam-sim): never lost, small ATE.
//! The CI tests run a few seconds rendered without supersampling (rendering dominates their
//! time). The 30 s runs are not met yet and are measured by the `euroc` and `tum_rgbd`
//! examples instead of asserted here: stereo drifts to an ATE of 16 cm with seed 7 (3.6 cm with
//! seed 0), and RGB-D loses tracking after about 12 s (see the README).

mod common;

use slam_vio::TrackingState;

fn check(preset: &str, secs: f64, supersampling: usize) {
    let run = common::run_sim(preset, secs, 7, supersampling);
    eprintln!(
        "{preset} {secs} s: {} frames, {} keyframes, ATE RMSE {:.4} m",
        run.frames, run.keyframes, run.ate_rmse
    );
    assert_eq!(run.states[0], TrackingState::Ok);
    assert!(run.states.iter().all(|s| *s == TrackingState::Ok));
    assert!(run.ate_rmse < 0.05, "ATE {}", run.ate_rmse);
    assert!(run.keyframes > 1);
}

#[test]
fn stereo_indoor_easy_short() {
    check("indoor-easy", 4.0, 1);
}

#[test]
fn rgbd_easy_short() {
    check("rgbd-easy", 3.0, 1);
}
