//! slam-vio's monocular start (`monocular::initialise`): both RANSAC models on 200 shared
//! samples, the reconstruction of the chosen one, the two-view bundle adjustment and the
//! scaling, on 1000 constructed correspondences (`test_scene::MonocularPair`: 0.5 px noise,
//! 10 % outliers, a 0.4 m sideways step) of a scene with depth (the fundamental matrix is
//! chosen) and of a plane (the homography).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector6};
use slam_optim::lie::{LieGroup, Se3};
use slam_vio::monocular::{MonocularStartConfig, TwoViewModel, initialise};
use slam_vio::test_scene::{MonocularPair, points_with_depth};
use std::hint::black_box;

/// A pair seeing 1000 of `points`.
fn pair(points: &[Vector3<f64>]) -> MonocularPair {
    let t_cr = Se3::exp(&Vector6::new(0.03, -0.05, 0.02, -0.4, 0.05, 0.08));
    let mut pair = MonocularPair::new(points, &t_cr, 0.5, 0.1, 1);
    pair.matches.truncate(1000);
    assert_eq!(pair.matches.len(), 1000, "1000 points in both views");
    pair
}

fn bench(c: &mut Criterion) {
    let config = MonocularStartConfig::default();
    let depth = pair(&points_with_depth(1300, 0));
    // The same rays moved onto the plane z = 6 + 0.3 x.
    let plane: Vec<Vector3<f64>> = points_with_depth(1300, 0)
        .into_iter()
        .map(|p| {
            let ray = p / p.z;
            ray * (6.0 / (1.0 - 0.3 * ray.x))
        })
        .collect();
    let plane = pair(&plane);
    let mut group = c.benchmark_group("monocular_start");
    group.sample_size(20);
    for (name, pair, model) in [
        ("1000_matches_depth", &depth, TwoViewModel::Fundamental),
        ("1000_matches_plane", &plane, TwoViewModel::Homography),
    ] {
        let start = initialise(&pair.reference, &pair.current, &pair.matches, &config);
        assert_eq!(start.map(|s| s.model), Ok(model), "{name}");
        group.bench_function(name, |b| {
            b.iter(|| {
                initialise(
                    &pair.reference,
                    &pair.current,
                    black_box(&pair.matches),
                    &config,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
