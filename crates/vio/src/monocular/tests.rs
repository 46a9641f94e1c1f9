use nalgebra::{Vector3, Vector6};
use slam_optim::lie::{LieGroup, Se3};

use super::*;
use crate::test_scene::{MonocularPair, points_with_depth};

/// Rotation error (degrees) and angle between the translation directions (degrees).
fn motion_errors(estimate: &Se3, truth: &Se3) -> (f64, f64) {
    let rotation = estimate.rotation.inverse().compose(&truth.rotation).angle();
    let cos = estimate
        .translation
        .normalize()
        .dot(&truth.translation.normalize());
    (
        rotation.to_degrees(),
        cos.clamp(-1.0, 1.0).acos().to_degrees(),
    )
}

/// A sideways step with a small turn: 0.4 m, about 3.4°.
fn sideways() -> Se3 {
    Se3::exp(&Vector6::new(0.03, -0.05, 0.02, -0.4, 0.05, 0.08))
}

/// The points of `points_with_depth` moved along their rays onto the plane `z = 6 + 0.3 x`.
fn planar(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    points_with_depth(n, seed)
        .into_iter()
        .map(|p| {
            let ray = p / p.z;
            ray * (6.0 / (1.0 - 0.3 * ray.x))
        })
        .collect()
}

fn start(pair: &MonocularPair) -> Result<TwoViewStart, NotYet> {
    initialise(
        &pair.reference,
        &pair.current,
        &pair.matches,
        &MonocularStartConfig::default(),
    )
}

/// The start's translation at the scale of the truth: times the true median depth of its
/// points, which [`initialise`] divided out.
fn metric_translation(start: &TwoViewStart, pair: &MonocularPair) -> Vector3<f64> {
    let mut depths: Vec<f64> = start
        .points
        .iter()
        .map(|p| pair.points[p.reference].z)
        .collect();
    depths.sort_by(f64::total_cmp);
    start.t_cr.translation * depths[(depths.len() - 1) / 2]
}

#[test]
fn a_scene_with_depth_starts_from_the_fundamental_matrix() {
    let truth = sideways();
    let pair = MonocularPair::new(&points_with_depth(400, 1), &truth, 0.5, 0.1, 2);
    let start = start(&pair).unwrap();
    assert_eq!(
        start.model,
        TwoViewModel::Fundamental,
        "R_H {}",
        start.homography_ratio
    );
    assert!(start.homography_ratio < 0.4);
    let (rotation, direction) = motion_errors(&start.t_cr, &truth);
    assert!(rotation < 0.1, "rotation off by {rotation}°");
    assert!(direction < 1.0, "translation direction off by {direction}°");
    assert!(start.parallax_deg > 1.0);
    // Most inliers make points, outliers hardly any.
    let inliers = pair.outlier.iter().filter(|o| !**o).count();
    assert!(
        start.points.len() as f64 > 0.9 * inliers as f64,
        "{}",
        start.points.len()
    );
    let wrong = start
        .points
        .iter()
        .filter(|p| pair.outlier[p.reference])
        .count();
    assert!(wrong <= 2, "{wrong} outliers triangulated");
}

#[test]
fn the_start_has_median_depth_one_and_the_true_shape() {
    let truth = sideways();
    let pair = MonocularPair::new(&points_with_depth(400, 3), &truth, 0.5, 0.1, 4);
    let start = start(&pair).unwrap();
    let mut depths: Vec<f64> = start.points.iter().map(|p| p.p_r.z).collect();
    depths.sort_by(f64::total_cmp);
    assert!((depths[(depths.len() - 1) / 2] - 1.0).abs() < 1e-12);
    // Scaled back by the true median depth, the baseline and the points are the true ones.
    let t = metric_translation(&start, &pair);
    assert!(
        (t - truth.translation).norm() < 0.02 * truth.translation.norm(),
        "{t}"
    );
    let scale = t.norm() / start.t_cr.translation.norm();
    let mut errors: Vec<f64> = start
        .points
        .iter()
        .filter(|p| !pair.outlier[p.reference])
        .map(|p| {
            let real = pair.points[p.reference];
            (p.p_r * scale - real).norm() / real.norm()
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    // 0.5 px at 400 px focal length over a 0.4 m baseline: σ_z / z = z / 320, 1.3 % at 4 m
    // and 3.1 % at 10 m.
    let median_error = errors[errors.len() / 2];
    assert!(
        median_error < 0.04,
        "median relative point error {median_error}"
    );
}

#[test]
fn a_plane_starts_from_the_homography() {
    let truth = sideways();
    let pair = MonocularPair::new(&planar(400, 5), &truth, 0.5, 0.1, 6);
    let start = start(&pair).unwrap();
    assert_eq!(
        start.model,
        TwoViewModel::Homography,
        "R_H {}",
        start.homography_ratio
    );
    let (rotation, direction) = motion_errors(&start.t_cr, &truth);
    // One plane filling a narrow view couples a sideways step with a turn about the
    // perpendicular axis more than a scene with depth does: here 0.14° and 2.0° (exact at no
    // noise, 0.018° and 0.29° at 0.1 px).
    assert!(rotation < 0.25, "rotation off by {rotation}°");
    assert!(direction < 3.0, "translation direction off by {direction}°");
    // The 2° of direction alone are 3.5 % of the baseline.
    let t = metric_translation(&start, &pair);
    assert!(
        (t - truth.translation).norm() < 0.05 * truth.translation.norm(),
        "{t}"
    );
}

#[test]
fn a_pure_rotation_waits() {
    let truth = Se3::exp(&Vector6::new(0.03, -0.06, 0.02, 0.0, 0.0, 0.0));
    for seed in 0..3 {
        let pair = MonocularPair::new(&points_with_depth(400, seed), &truth, 0.5, 0.1, seed);
        let outcome = start(&pair);
        assert!(outcome.is_err(), "a map from a rotation: {outcome:?}");
    }
}

#[test]
fn too_little_parallax_waits() {
    // 2 cm at 4-10 m: at most 0.3° of parallax.
    let truth = Se3::exp(&Vector6::new(0.01, -0.02, 0.0, -0.02, 0.0, 0.0));
    for seed in 0..3 {
        let pair = MonocularPair::new(&points_with_depth(400, seed), &truth, 0.5, 0.1, seed);
        let outcome = start(&pair);
        assert!(outcome.is_err(), "a map without parallax: {outcome:?}");
    }
}

#[test]
fn too_few_matches_wait_and_bad_indices_are_ignored() {
    let pair = MonocularPair::new(&points_with_depth(400, 7), &sideways(), 0.5, 0.0, 8);
    let mut matches = pair.matches[..60].to_vec();
    matches.push((100_000, 0));
    let outcome = initialise(
        &pair.reference,
        &pair.current,
        &matches,
        &MonocularStartConfig::default(),
    );
    let expected = NotYet::TooFewMatches {
        matches: 60,
        required: 100,
    };
    assert_eq!(outcome.unwrap_err(), expected);
}

#[test]
fn the_same_input_gives_the_same_start() {
    let pair = MonocularPair::new(&points_with_depth(300, 9), &sideways(), 0.5, 0.1, 10);
    let (a, b) = (start(&pair).unwrap(), start(&pair).unwrap());
    assert_eq!(a.t_cr.log(), b.t_cr.log());
    assert_eq!(a.points, b.points);
}
