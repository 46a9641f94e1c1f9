//! Pose-only optimisation of one frame: 500 observations (half monocular, half stereo), the
//! ORB-SLAM2 schedule of 4 rounds, without and with 30 % gross outliers.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector6;
use slam_optim::lie::LieGroup;
use slam_optim::pose_only::{PoseOnlyOptions, optimize_pose};
use slam_optim::synthetic::{EUROC_RECTIFIED, PoseOnlyScene};
use std::hint::black_box;

fn pose_only(c: &mut Criterion) {
    let truth_t_cw = PoseOnlyScene::default_t_cw();
    let initial_t_cw = truth_t_cw.plus(&Vector6::new(0.02, -0.03, 0.01, 0.05, 0.08, -0.1));
    let options = PoseOnlyOptions::default();
    let mut group = c.benchmark_group("pose_only");
    for (name, outliers) in [("500_obs", 0.0), ("500_obs_30pct_outliers", 0.3)] {
        let scene = PoseOnlyScene::generate(&truth_t_cw, 500, outliers, 7);
        group.bench_function(name, |b| {
            b.iter(|| {
                black_box(optimize_pose(
                    &EUROC_RECTIFIED,
                    &initial_t_cw,
                    &scene.observations,
                    &options,
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, pose_only);
criterion_main!(benches);
