//! Closed-form least-squares alignment of corresponding point sets: the rotation, translation
//! and optionally scale `S` minimising `Σ wᵢ |targetᵢ − S·sourceᵢ|²` (Umeyama 1991).
//!
//! [`umeyama`] is evo's `geometry.umeyama_alignment`: the same centroids and cross-covariance,
//! the same sign correction for a proper rotation, the same scale formula and the same rank
//! test, so trajectory errors agree with evo's. [`umeyama_weighted`] takes a weight per pair
//! and reports the rank instead of refusing a rotation the points leave partly free, for
//! callers that judge observability themselves.
//!
//! ```
//! use nalgebra::Vector3;
//! use slam_optim::align::umeyama;
//! use slam_optim::lie::{LieGroup, Sim3, So3};
//!
//! let s_true = Sim3::new(So3::exp(&Vector3::new(0.1, -0.4, 1.0)), Vector3::new(1.0, 2.0, 3.0), 2.0);
//! let source = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
//! let target: Vec<_> = source.iter().map(|p| s_true.act(p)).collect();
//! let s = umeyama(&source, &target, true)?;
//! assert!((s.scale - 2.0).abs() < 1e-12);
//! assert!((s.translation - s_true.translation).norm() < 1e-12);
//! # Ok::<(), slam_optim::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::lie::{Sim3, So3};
use nalgebra::{Matrix3, Vector3};

/// Fewest correspondences of any fit: fewer points always lie on a line.
pub const MIN_POINTS: usize = 3;

/// Iteration bound of the SVD: it converges in a few dozen; the bound only turns a
/// pathological input into an error instead of a hang.
const MAX_SVD_ITERATIONS: usize = 10_000;

/// A least-squares fit `targetᵢ ≈ s R sourceᵢ + t` and how well the points determine it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// `S = (R, t, s)` with `target ≈ S · source`; the scale is 1 for a rigid fit.
    pub transform: Sim3,
    /// Numerical rank of the cross-covariance (0 to 3): the rotation is unique from rank 2
    /// on; at rank 1 (points on a line) it is free about the line, at rank 0 entirely.
    pub rank: usize,
}

/// The similarity (`with_scale`) or rigid transform `S` minimising `Σ |targetᵢ − S·sourceᵢ|²`,
/// exactly as evo computes it. An error for fewer than [`MIN_POINTS`] points, sets of
/// different lengths, non-finite coordinates, or points that coincide or lie on a line (the
/// cross-covariance has rank below 2, the rotation is not determined).
pub fn umeyama(source: &[Vector3<f64>], target: &[Vector3<f64>], with_scale: bool) -> Result<Sim3> {
    let fit = fit(source, target, None, with_scale)?;
    if fit.rank < 2 {
        return Err(Error::Degenerate(format!(
            "the cross-covariance of the {} points has rank {}: they coincide or lie on a \
             line, which leaves the rotation free",
            source.len(),
            fit.rank
        )));
    }
    Ok(fit.transform)
}

/// The similarity (`with_scale`) or rigid transform `S` minimising
/// `Σ wᵢ |targetᵢ − S·sourceᵢ|²`, with the rank that says whether the rotation is determined.
/// Points on a line give a fit of rank 1 (one of the minimisers), not an error. An error for
/// fewer than [`MIN_POINTS`] points, lengths that differ, non-finite coordinates or weights,
/// weights that are not positive, or a scale the points do not determine (every source point
/// or every target point the same).
pub fn umeyama_weighted(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    weights: &[f64],
    with_scale: bool,
) -> Result<Fit> {
    if weights.len() != source.len() {
        return Err(Error::InvalidInput(format!(
            "{} weights for {} points",
            weights.len(),
            source.len()
        )));
    }
    fit(source, target, Some(weights), with_scale)
}

/// Umeyama's closed form, unweighted when `weights` is `None` (every weight 1: the same
/// floating-point operations as the unweighted formulas).
fn fit(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    weights: Option<&[f64]>,
    with_scale: bool,
) -> Result<Fit> {
    check_input(source, target, weights)?;
    let weight = |i: usize| weights.map_or(1.0, |w| w[i]);
    let total: f64 = (0..source.len()).map(weight).sum();
    let mean = |points: &[Vector3<f64>]| {
        let sum = points
            .iter()
            .enumerate()
            .fold(Vector3::zeros(), |sum, (i, p)| sum + p * weight(i));
        sum / total
    };
    let (mean_source, mean_target) = (mean(source), mean(target));
    let mut variance = 0.0;
    let mut covariance = Matrix3::zeros();
    for (i, (s, t)) in source.iter().zip(target).enumerate() {
        let (ds, dt) = (s - mean_source, t - mean_target);
        variance += weight(i) * ds.norm_squared();
        covariance += dt * ds.transpose() * weight(i);
    }
    variance /= total;
    covariance /= total;
    if !(variance.is_finite() && covariance.iter().all(|c| c.is_finite())) {
        return Err(Error::NonFinite {
            what: "cross-covariance of the alignment (coordinates too large)".into(),
        });
    }

    let svd = covariance
        .try_svd(true, true, f64::EPSILON * 5.0, MAX_SVD_ITERATIONS)
        .ok_or_else(|| {
            Error::Degenerate("the SVD of the cross-covariance did not converge".into())
        })?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::Degenerate("the SVD gave no singular vectors".into()));
    };
    let d = svd.singular_values;
    // numpy's matrix_rank, which evo's test uses: singular values above 3·ε·max.
    let tolerance = d.max() * 3.0 * f64::EPSILON;
    let rank = d.iter().filter(|&&s| s > tolerance).count();
    // A reflection is closer than any rotation: flip the direction of the smallest singular
    // value for the best proper rotation (Umeyama's S, as in Kabsch's algorithm).
    let mut sign = Vector3::repeat(1.0);
    if u.determinant() * v_t.determinant() < 0.0 {
        sign[d.imin()] = -1.0;
    }
    let rotation = u * Matrix3::from_diagonal(&sign) * v_t;
    let scale = if with_scale {
        d.dot(&sign) / variance
    } else {
        1.0
    };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Degenerate(format!(
            "the points do not determine a scale (source variance {variance:e}, scale {scale:e})"
        )));
    }
    let translation = mean_target - rotation * mean_source * scale;
    Ok(Fit {
        transform: Sim3::new(So3::from_matrix(&rotation), translation, scale),
        rank,
    })
}

/// Lengths that match, at least [`MIN_POINTS`] points, finite coordinates and finite positive
/// weights: the SVD would panic on NaN.
fn check_input(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    weights: Option<&[f64]>,
) -> Result<()> {
    if source.len() != target.len() {
        return Err(Error::InvalidInput(format!(
            "{} source points for {} target points",
            source.len(),
            target.len()
        )));
    }
    if source.len() < MIN_POINTS {
        return Err(Error::Degenerate(format!(
            "an alignment needs at least {MIN_POINTS} points, got {}",
            source.len()
        )));
    }
    for (side, points) in [("source", source), ("target", target)] {
        if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::NonFinite {
                what: format!("{side} point {i} of the alignment"),
            });
        }
    }
    if let Some(weights) = weights
        && let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0))
    {
        return Err(Error::InvalidInput(format!(
            "weight {i} of the alignment is {}, not finite and positive",
            weights[i]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::LieGroup;
    use crate::lie::laws::{arb_rotation, arb_sim3, arb_vec3};
    use nalgebra::SVector;
    use proptest::prelude::*;

    /// A spread-out, non-planar cloud.
    fn cloud(n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|i| {
                let t = i as f64;
                Vector3::new(t.sin() * 3.0, (0.3 * t).cos() * 2.0, 0.1 * t - 1.0)
            })
            .collect()
    }

    fn mapped(s: &Sim3, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        points.iter().map(|p| s.act(p)).collect()
    }

    /// Weighted sum of squared residuals of `target ≈ s · source`.
    fn cost(s: &Sim3, source: &[Vector3<f64>], target: &[Vector3<f64>], w: &[f64]) -> f64 {
        source
            .iter()
            .zip(target)
            .zip(w)
            .map(|((a, b), w)| w * (b - s.act(a)).norm_squared())
            .sum()
    }

    fn assert_same(a: &Sim3, b: &Sim3, tolerance: f64) {
        assert!(
            (a.rotation.matrix() - b.rotation.matrix()).amax() < tolerance
                && (a.translation - b.translation).amax() < tolerance
                && (a.scale - b.scale).abs() < tolerance,
            "{a:?} != {b:?}"
        );
    }

    #[test]
    fn recovers_a_known_similarity_and_rigid_transform() {
        let source = cloud(20);
        let truth = Sim3::new(
            So3::exp(&Vector3::new(0.3, -1.2, 2.0)),
            Vector3::new(1.0, 2.0, -3.0),
            2.5,
        );
        let s = umeyama(&source, &mapped(&truth, &source), true).unwrap();
        assert_same(&s, &truth, 1e-12);
        let rigid = Sim3 {
            scale: 1.0,
            ..truth
        };
        let r = umeyama(&source, &mapped(&rigid, &source), false).unwrap();
        assert_eq!(r.scale, 1.0);
        assert_same(&r, &rigid, 1e-12);
        // Weights change nothing on exact correspondences.
        let w: Vec<f64> = (0..20).map(|i| 0.1 + i as f64).collect();
        let fit = umeyama_weighted(&source, &mapped(&truth, &source), &w, true).unwrap();
        assert_eq!(fit.rank, 3);
        assert_same(&fit.transform, &truth, 1e-12);
    }

    #[test]
    fn unit_weights_are_the_unweighted_fit_bit_for_bit() {
        let source = cloud(30);
        let target: Vec<_> = cloud(30)
            .iter()
            .enumerate()
            .map(|(i, p)| p.yzx() * 1.5 + Vector3::repeat((i as f64).cos() * 0.1))
            .collect();
        for with_scale in [false, true] {
            let plain = umeyama(&source, &target, with_scale).unwrap();
            let weighted = umeyama_weighted(&source, &target, &[1.0; 30], with_scale).unwrap();
            assert_eq!(plain, weighted.transform);
        }
    }

    #[test]
    fn a_mirror_image_gets_the_best_proper_rotation() {
        let source = cloud(15);
        let target: Vec<_> = source
            .iter()
            .map(|p| Vector3::new(p.x, p.y, -p.z))
            .collect();
        let s = umeyama(&source, &target, false).unwrap();
        assert!((s.rotation.matrix().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let p = cloud(5);
        assert!(matches!(
            umeyama(&[], &[], false),
            Err(Error::Degenerate(_))
        ));
        assert!(matches!(
            umeyama(&p[..2], &p[..2], true),
            Err(Error::Degenerate(_))
        ));
        assert!(matches!(
            umeyama(&p, &p[..4], false),
            Err(Error::InvalidInput(_))
        ));
        let same = vec![Vector3::new(1.0, 2.0, 3.0); 5];
        assert!(matches!(
            umeyama(&same, &same, true),
            Err(Error::Degenerate(_))
        ));
        assert!(matches!(
            umeyama(&same, &same, false),
            Err(Error::Degenerate(_))
        ));
        // Everything mapped onto one point: no scale.
        let w = [1.0; 5];
        let collapsed = umeyama_weighted(&p, &same, &w, true);
        assert!(matches!(collapsed, Err(Error::Degenerate(_))));
        for bad in [f64::NAN, f64::INFINITY] {
            let mut q = p.clone();
            q[3].y = bad;
            assert!(matches!(
                umeyama(&q, &p, true),
                Err(Error::NonFinite { .. })
            ));
            assert!(matches!(
                umeyama(&p, &q, false),
                Err(Error::NonFinite { .. })
            ));
            let mut w = [1.0; 5];
            w[2] = bad;
            let weighted = umeyama_weighted(&p, &p, &w, false);
            assert!(matches!(weighted, Err(Error::InvalidInput(_))));
        }
        let huge: Vec<_> = p.iter().map(|v| v * 1e300).collect();
        assert!(matches!(
            umeyama(&huge, &huge, true),
            Err(Error::NonFinite { .. })
        ));
        for w in [[1.0, 0.0, 1.0, 1.0, 1.0], [1.0, 1.0, -2.0, 1.0, 1.0]] {
            let weighted = umeyama_weighted(&p, &p, &w, true);
            assert!(matches!(weighted, Err(Error::InvalidInput(_))));
        }
        assert!(matches!(
            umeyama_weighted(&p, &p, &w[..4], true),
            Err(Error::InvalidInput(_))
        ));
    }

    #[test]
    fn points_on_a_line_leave_the_rotation_free() {
        let truth = Sim3::new(So3::exp(&Vector3::new(0.2, 0.5, -0.3)), Vector3::x(), 1.0);
        let line: Vec<_> = (0..10).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        let target = mapped(&truth, &line);
        assert!(matches!(
            umeyama(&line, &target, false),
            Err(Error::Degenerate(_))
        ));
        // The weighted fit reports rank 1 and is still one of the exact minimisers.
        let fit = umeyama_weighted(&line, &target, &[1.0; 10], false).unwrap();
        assert_eq!(fit.rank, 1);
        assert!(cost(&fit.transform, &line, &target, &[1.0; 10]) < 1e-20);
    }

    /// Point clouds of `min` to 40 points in a 10 m cube, spread at least 1 m in two directions
    /// (planar clouds determine the fit; its accuracy degrades towards a line or a point).
    fn arb_cloud(min: usize) -> impl Strategy<Value = Vec<Vector3<f64>>> {
        prop::collection::vec(arb_vec3(10.0), min..40).prop_filter("spread", |points| {
            let mean = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
            let scatter: Matrix3<f64> = points
                .iter()
                .map(|p| (p - mean) * (p - mean).transpose())
                .sum();
            let mut spread: Vec<f64> = scatter.symmetric_eigenvalues().iter().copied().collect();
            spread.sort_by(f64::total_cmp);
            spread[1] / points.len() as f64 > 1.0
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn recovers_random_transforms(xi in arb_sim3(), source in arb_cloud(3)) {
            let truth = Sim3::exp(&xi);
            let target = mapped(&truth, &source);
            let s = umeyama(&source, &target, true).unwrap();
            let tolerance = 1e-8 * (1.0 + truth.scale + truth.translation.norm());
            assert_same(&s, &truth, tolerance);
            let rigid = Sim3 { scale: 1.0, ..truth };
            let r = umeyama(&source, &mapped(&rigid, &source), false).unwrap();
            assert_same(&r, &rigid, tolerance);
        }

        #[test]
        fn noisy_fits_are_least_squares_minima(
            w in arb_rotation(),
            t in arb_vec3(5.0),
            source in arb_cloud(8),
            seed in 0u64..1000,
            delta in arb_vec3(1.0),
            with_scale in any::<bool>(),
        ) {
            let truth = Sim3::new(So3::exp(&w), t, if with_scale { 0.7 } else { 1.0 });
            let noise = |i: usize, k: usize| (((seed + 7 * i as u64) * 31 + k as u64) as f64).sin() * 0.3;
            let target: Vec<_> = mapped(&truth, &source)
                .iter()
                .enumerate()
                .map(|(i, p)| p + Vector3::from_fn(|k, _| noise(i, k)))
                .collect();
            let weights: Vec<f64> = (0..source.len()).map(|i| 0.5 + noise(i, 3).abs()).collect();
            let fit = umeyama_weighted(&source, &target, &weights, with_scale).unwrap();
            let best = cost(&fit.transform, &source, &target, &weights);
            // Any small change of rotation, translation (and scale) costs more.
            let dims = if with_scale { 7 } else { 6 };
            for k in 0..dims {
                let mut xi = SVector::<f64, 7>::zeros();
                xi[k] = 1e-4 * (1.0 + delta[k % 3].abs());
                for sign in [-1.0, 1.0] {
                    let perturbed = fit.transform.plus(&(xi * sign));
                    prop_assert!(cost(&perturbed, &source, &target, &weights) >= best);
                }
            }
        }
    }
}
