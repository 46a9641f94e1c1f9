//! Trajectory evaluation of a 30 000-pose estimate against a 30 000-pose ground truth
//! (association, Umeyama, APE, RPE over one frame), and reading the two TUM files.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector6};
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_eval::{Alignment, DeltaUnit, EvalSettings, RpeSettings, evaluate};
use slam_optim::lie::{LieGroup, Se3, So3};
use std::hint::black_box;

const POSES: usize = 30_000;

/// A 25 min wavy path at 20 Hz and a similarity-transformed, noisy copy with stamp jitter.
fn trajectories() -> (Trajectory, Trajectory) {
    let wiggle = |i: usize, k: f64| ((i as f64) * k).sin();
    let gt_stamps: Vec<f64> = (0..POSES).map(|i| 1.4e9 + i as f64 * 0.05).collect();
    let gt_poses: Vec<Se3> = (0..POSES)
        .map(|i| {
            let t = i as f64 * 0.05;
            Se3::exp(&Vector6::new(
                0.1 * (0.3 * t).sin(),
                0.05 * t.cos(),
                0.2 * t,
                3.0 * (0.02 * t).sin(),
                2.0 * (0.03 * t).cos(),
                0.2 * (0.1 * t).sin(),
            ))
        })
        .collect();
    let s = slam_optim::lie::Sim3::new(
        So3::exp(&Vector3::new(0.1, -0.2, 0.8)),
        Vector3::new(2.0, -1.0, 0.5),
        0.7,
    );
    let est_stamps: Vec<f64> = gt_stamps
        .iter()
        .enumerate()
        .map(|(i, t)| t + 0.004 * wiggle(i, 0.7))
        .collect();
    let est_poses = gt_poses
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let noise =
                Vector3::new(wiggle(i, 12.9898), wiggle(i, 78.233), wiggle(i, 37.719)) * 0.01;
            Se3::new(
                s.rotation.compose(&p.rotation),
                s.act(&(p.translation + noise)),
            )
        })
        .collect();
    (
        Trajectory::stamped(gt_stamps, gt_poses).expect("increasing"),
        Trajectory::stamped(est_stamps, est_poses).expect("increasing"),
    )
}

fn eval(c: &mut Criterion) {
    let (gt, est) = trajectories();
    let mut group = c.benchmark_group("eval_30k");
    for (name, align) in [("se3", Alignment::Se3), ("sim3", Alignment::Sim3)] {
        let settings = EvalSettings {
            align,
            ..EvalSettings::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| black_box(evaluate(&gt, &est, &settings).expect("evaluated")))
        });
    }
    let metres = EvalSettings {
        align: Alignment::Sim3,
        rpe: RpeSettings {
            delta: 1.0,
            unit: DeltaUnit::Metres,
            all_pairs: true,
            ..RpeSettings::default()
        },
        ..EvalSettings::default()
    };
    group.bench_function("sim3_rpe_1m_all_pairs", |b| {
        b.iter(|| black_box(evaluate(&gt, &est, &metres).expect("evaluated")))
    });
    let dir = std::env::temp_dir().join("slam_eval_bench");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (gt_path, est_path) = (dir.join("gt.tum"), dir.join("est.tum"));
    gt.write(&gt_path, TrajectoryFormat::Tum).expect("written");
    est.write(&est_path, TrajectoryFormat::Tum)
        .expect("written");
    group.bench_function("read_two_tum_files", |b| {
        b.iter(|| {
            black_box((
                Trajectory::read(&gt_path, TrajectoryFormat::Tum).expect("read"),
                Trajectory::read(&est_path, TrajectoryFormat::Tum).expect("read"),
            ))
        })
    });
    group.finish();
}

criterion_group!(benches, eval);
criterion_main!(benches);
