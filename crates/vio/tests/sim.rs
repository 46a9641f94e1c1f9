//! Tracking with local mapping (sequential) on simulated sequences with exact ground truth
//! (slam-sim): never lost, ATE RMSE of the poses as tracked (SE(3) alignment, slam_eval) under
//! 1 cm for stereo and 6 mm for RGB-D (measured 3.3–7.0 and 2.9–4.0 mm on the 30 s runs; RGB-D was
//! 7–12 mm before its depth was weighed by the sensor's noise). Rendered without supersampling (rendering dominates the time). The short runs are
//! CI's; the 30 s runs on three seeds, stereo and RGB-D, take about a minute of CPU each and are
//! ignored tests (CI runs them with `--include-ignored`). The figures of the examples (final
//! trajectories, supersampled renders) are in `docs/BENCHMARKS.md`.

mod common;

use slam_vio::TrackingState;

/// The largest ATE RMSE a preset may reach, metres.
fn max_ate(preset: &str) -> f64 {
    if preset.starts_with("rgbd") {
        0.006
    } else {
        0.01
    }
}

fn check(preset: &str, secs: f64, seed: u64) {
    let run = common::run_sim(preset, secs, seed, 1);
    eprintln!(
        "{preset} {secs} s seed {seed}: {} frames, {} tracked, {} keyframes, ATE RMSE {:.4} m",
        run.frames,
        run.states
            .iter()
            .filter(|s| **s == TrackingState::Ok)
            .count(),
        run.keyframes,
        run.ate_rmse
    );
    assert_eq!(run.states[0], TrackingState::Ok);
    assert!(
        run.states.iter().all(|s| *s == TrackingState::Ok),
        "{preset} seed {seed}: lost at frame {:?}",
        run.states.iter().position(|s| *s != TrackingState::Ok)
    );
    assert!(
        run.ate_rmse < max_ate(preset),
        "{preset} seed {seed}: ATE {}",
        run.ate_rmse
    );
    assert!(run.keyframes > 1);
}

#[test]
fn stereo_indoor_easy_short() {
    check("indoor-easy", 4.0, 7);
}

#[test]
fn rgbd_easy_short() {
    check("rgbd-easy", 3.0, 7);
}

#[test]
#[ignore = "long: three 30 s stereo sequences, about a minute of CPU each"]
fn stereo_indoor_easy_30s_three_seeds() {
    for seed in [0, 3, 7] {
        check("indoor-easy", 30.0, seed);
    }
}

#[test]
#[ignore = "long: three 30 s RGB-D sequences, about a minute of CPU each"]
fn rgbd_easy_30s_three_seeds() {
    for seed in [0, 3, 7] {
        check("rgbd-easy", 30.0, seed);
    }
}
