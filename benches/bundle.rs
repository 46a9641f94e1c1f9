//! Bundle adjustment through the Schur complement, single-threaded: the 50-camera /
//! 20 000-point problem in BAL form (compare with Ceres's SPARSE_SCHUR on the file
//! `bundle_adjust --write-problem` writes), and a local-BA-shaped problem (10 free keyframes,
//! 10 fixed, 2000 points, `T_cw` poses and monocular reprojections).

use criterion::{Criterion, criterion_group, criterion_main};
use slam_optim::synthetic::BundleScene;
use slam_optim::{Solver, SolverOptions};
use std::hint::black_box;

fn bundle(c: &mut Criterion) {
    // Ceres's initial damping (trust region radius 1e4), as `bundle_adjust` uses.
    let serial = Solver::new(SolverOptions {
        parallel: false,
        initial_lambda: 1e-4,
        ..SolverOptions::default()
    });
    let mut group = c.benchmark_group("bundle");
    group.sample_size(10);

    let bal = BundleScene::default().generate().to_bal();
    group.bench_function("bal_50_cameras_20000_points", |b| {
        b.iter_batched(
            || bal.build().expect("valid problem").0,
            |mut graph| black_box(serial.solve(&mut graph).expect("solvable")),
            criterion::BatchSize::LargeInput,
        )
    });

    let local = BundleScene {
        cameras: 20,
        points: 2000,
        ..BundleScene::default()
    }
    .generate();
    let fixed: Vec<usize> = (0..10).collect();
    group.bench_function("local_ba_10_free_10_fixed_2000_points", |b| {
        b.iter_batched(
            || local.build(&fixed).expect("valid problem").0,
            |mut graph| black_box(serial.solve(&mut graph).expect("solvable")),
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bundle);
criterion_main!(benches);
