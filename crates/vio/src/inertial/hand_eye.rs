//! The check of the calibrated camera-to-IMU rotation against the gyroscope: the hand-eye
//! rotation `R_bc` solved from the keyframes' relative rotations seen by vision (`R_c`) and
//! integrated by the gyro (`R_b`), `R_b · R_bc = R_bc · R_c` for every pair, as VINS-Mono's
//! `InitialEXRotation` does. A `T_bc` whose rotation is a few degrees off biases every IMU
//! factor; the run warns when the two disagree by more than [`T_BC_WARNING`].

use nalgebra::{Matrix4, UnitQuaternion};
use slam_optim::lie::{LieGroup, So3};
use slam_preint::{ImuBias, ImuSample, Preintegrated, PreintegrationParams};

/// The disagreement between the given and the solved rotation above which a run warns, rad
/// (issue 22: 2°).
pub const T_BC_WARNING: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// Rotation (rad, root of the summed squares) the pairs must show about the second-best
/// observed axis: rotations about one axis only leave `R_bc` free to turn about it.
const MIN_EXCITATION: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// Longest time between the two keyframes of a pair, s: a gyro bias left over after the
/// initialisation turns the integrated rotation by `|δb| Δt`.
const MAX_PAIR_SPAN: f64 = 1.0;

/// One keyframe pair: the rotation from keyframe i to j seen by the body (gyro) and by the
/// camera (vision).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationPair {
    /// `R_{b_i b_j}`, the gyro's rotation.
    pub r_b: So3,
    /// `R_{c_i c_j} = R_wc_iᵀ R_wc_j`, the camera's.
    pub r_c: So3,
}

/// The solved hand-eye rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEye {
    /// `R_bc`, the camera in the body.
    pub r_bc: So3,
    /// Pairs used.
    pub pairs: usize,
    /// Root-mean-square angle of `R_bc⁻¹ R_b R_bc R_cᵀ` over the pairs, rad: how well one
    /// rotation explains them all.
    pub residual_rms: f64,
}

impl HandEye {
    /// The angle between the solved rotation and a given `R_bc`, rad.
    pub fn error_to(&self, r_bc: &So3) -> f64 {
        self.r_bc.between(r_bc).angle()
    }
}

/// The relative rotations of consecutive keyframes (time s, `R_wc`) from vision and from the
/// gyro samples between them, integrated at `bias`. Pairs further apart than `MAX_PAIR_SPAN` (1 s)
/// or not covered by samples on both sides are left out.
pub fn rotation_pairs(
    keyframes: &[(f64, So3)],
    samples: &[ImuSample],
    params: PreintegrationParams,
    bias: ImuBias,
) -> Vec<RotationPair> {
    keyframes
        .windows(2)
        .filter_map(|pair| {
            let ((t_i, r_wc_i), (t_j, r_wc_j)) = (pair[0], pair[1]);
            if !(t_j > t_i && t_j - t_i <= MAX_PAIR_SPAN) {
                return None;
            }
            let mut pim = Preintegrated::new(params, bias);
            pim.integrate_between(samples_over(samples, t_i, t_j)?, t_i, t_j)
                .ok()?;
            Some(RotationPair {
                r_b: So3::from_matrix(&pim.deltas().rotation),
                r_c: r_wc_i.inverse().compose(&r_wc_j),
            })
        })
        .collect()
}

/// The samples an integration from `from` to `to` reads (the one at or before `from` to the
/// one after `to`); `None` when `samples` do not reach from `from` to `to`.
pub(super) fn samples_over(samples: &[ImuSample], from: f64, to: f64) -> Option<&[ImuSample]> {
    let covered =
        samples.first().is_some_and(|s| s.t <= from) && samples.last().is_some_and(|s| s.t >= to);
    let first = samples.partition_point(|s| s.t <= from).saturating_sub(1);
    let last = (samples.partition_point(|s| s.t < to) + 1).min(samples.len());
    covered.then(|| &samples[first..last])
}

/// Solves `R_b · R_bc = R_bc · R_c` in least squares over `pairs`: with unit quaternions,
/// `(L(q_b) − R(q_c)) q_bc = 0` stacked, `q_bc` the eigenvector of the smallest eigenvalue of
/// the 4×4 normal matrix; then once more with each pair weighted down by its residual (a
/// Huber weight at 1°, against a pair whose visual rotation is wrong). `None` when the pairs
/// do not turn about two axes by `MIN_EXCITATION` (5°) or the solution is not finite.
pub fn hand_eye_rotation(pairs: &[RotationPair]) -> Option<HandEye> {
    let mut scatter = nalgebra::Matrix3::zeros();
    for pair in pairs {
        let w = pair.r_c.log();
        scatter += w * w.transpose();
    }
    let mut spread = scatter.symmetric_eigen().eigenvalues;
    spread
        .as_mut_slice()
        .sort_unstable_by(|a, b| b.total_cmp(a));
    // `max` takes a NaN to 0, which is refused.
    if spread[1].max(0.0).sqrt() < MIN_EXCITATION {
        return None;
    }
    let mut weights = vec![1.0; pairs.len()];
    let mut r_bc = solve(pairs, &weights)?;
    let huber = 1.0_f64.to_radians();
    for (w, pair) in weights.iter_mut().zip(pairs) {
        let e = residual(pair, &r_bc);
        *w = if e <= huber { 1.0 } else { huber / e };
    }
    r_bc = solve(pairs, &weights)?;
    let sum: f64 = pairs.iter().map(|p| residual(p, &r_bc).powi(2)).sum();
    Some(HandEye {
        r_bc,
        pairs: pairs.len(),
        residual_rms: (sum / pairs.len() as f64).sqrt(),
    })
}

/// The angle by which `r_bc` fails one pair.
fn residual(pair: &RotationPair, r_bc: &So3) -> f64 {
    let lhs = pair.r_b.compose(r_bc);
    let rhs = r_bc.compose(&pair.r_c);
    lhs.between(&rhs).angle()
}

fn solve(pairs: &[RotationPair], weights: &[f64]) -> Option<So3> {
    let mut normal = Matrix4::zeros();
    for (pair, &w) in pairs.iter().zip(weights) {
        let a =
            left(&hemisphere(pair.r_b.quaternion())) - right(&hemisphere(pair.r_c.quaternion()));
        normal += a.transpose() * a * (w * w);
    }
    let eigen = normal.symmetric_eigen();
    let k = eigen.eigenvalues.imin();
    let v = eigen.eigenvectors.column(k);
    let q = nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]);
    let r = So3::from_quaternion(UnitQuaternion::try_new(q, 1e-12)?);
    r.log().iter().all(|x| x.is_finite()).then_some(r)
}

/// The quaternion `(w, x, y, z)` with `w ≥ 0`: a pair's two rotations have the same angle, so
/// with both in this hemisphere their scalar parts agree and the linear system holds.
fn hemisphere(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.w, s * q.i, s * q.j, s * q.k]
}

/// `L(p)` with `p ⊗ q = L(p) q`, quaternions as `(w, x, y, z)`.
fn left(p: &[f64; 4]) -> Matrix4<f64> {
    let [w, x, y, z] = *p;
    Matrix4::new(w, -x, -y, -z, x, w, -z, y, y, z, w, -x, z, -y, x, w)
}

/// `R(q)` with `p ⊗ q = R(q) p`.
fn right(q: &[f64; 4]) -> Matrix4<f64> {
    let [w, x, y, z] = *q;
    Matrix4::new(w, -x, -y, -z, x, w, z, -y, y, -z, w, x, z, y, -x, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// Keyframe rotations turning about all three axes, and the gyro's view of them through a
    /// known `R_bc`.
    fn pairs(r_bc: &So3, noise: f64) -> Vec<RotationPair> {
        (0..40)
            .map(|k| {
                let t = k as f64;
                let r_c = So3::exp(&Vector3::new(
                    0.2 * (0.7 * t).sin(),
                    0.15 * (0.4 * t + 1.0).cos(),
                    0.1 + 0.05 * (1.3 * t).sin(),
                ));
                let wobble =
                    So3::exp(&(Vector3::new(t.sin(), (2.0 * t).cos(), (3.0 * t).sin()) * noise));
                let r_b = r_bc.compose(&r_c).compose(&r_bc.inverse()).compose(&wobble);
                RotationPair { r_b, r_c }
            })
            .collect()
    }

    #[test]
    fn the_quaternion_products_match_their_matrices() {
        let (p, q) = (
            UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.9)),
            UnitQuaternion::from_scaled_axis(Vector3::new(-1.1, 0.4, 0.2)),
        );
        let prod = p * q;
        let want = nalgebra::Vector4::new(prod.w, prod.i, prod.j, prod.k);
        let as_vec = |u: &UnitQuaternion<f64>| nalgebra::Vector4::new(u.w, u.i, u.j, u.k);
        let pw = [p.w, p.i, p.j, p.k];
        let qw = [q.w, q.i, q.j, q.k];
        assert!((left(&pw) * as_vec(&q) - want).norm() < 1e-12);
        assert!((right(&qw) * as_vec(&p) - want).norm() < 1e-12);
    }

    #[test]
    fn a_known_rotation_is_found_and_an_offset_one_is_warned_of() {
        let r_bc = So3::exp(&Vector3::new(1.2, -0.4, 1.5));
        let solved = hand_eye_rotation(&pairs(&r_bc, 2e-3)).expect("excited");
        assert!(
            solved.error_to(&r_bc) < 0.1_f64.to_radians(),
            "{}",
            solved.error_to(&r_bc).to_degrees()
        );
        assert!(solved.residual_rms < 0.5_f64.to_radians());
        // A calibration 2.5° off about one axis is told apart and crosses the warning.
        let given = r_bc.compose(&So3::exp(&Vector3::new(0.0, 2.5_f64.to_radians(), 0.0)));
        let error = solved.error_to(&given);
        assert!(error > T_BC_WARNING, "{}", error.to_degrees());
        assert!(
            (error.to_degrees() - 2.5).abs() < 0.1,
            "{}",
            error.to_degrees()
        );
    }

    #[test]
    fn rotation_about_one_axis_only_is_not_enough() {
        let r_bc = So3::exp(&Vector3::new(0.3, 0.2, -0.1));
        let one_axis: Vec<RotationPair> = (0..40)
            .map(|k| {
                let r_c = So3::exp(&(Vector3::z() * (0.1 + 0.01 * k as f64)));
                RotationPair {
                    r_b: r_bc.compose(&r_c).compose(&r_bc.inverse()),
                    r_c,
                }
            })
            .collect();
        assert!(hand_eye_rotation(&one_axis).is_none());
        assert!(hand_eye_rotation(&[]).is_none());
    }

    #[test]
    fn gyro_samples_give_the_body_rotation_of_each_pair() {
        // The body turns at a constant rate; the camera sits at r_bc.
        let r_bc = So3::exp(&Vector3::new(0.0, 1.57, 0.0));
        let omega = Vector3::new(0.3, -0.2, 0.5);
        let samples: Vec<ImuSample> = (0..=400)
            .map(|k| ImuSample::new(k as f64 * 0.005, omega, Vector3::new(0.0, 0.0, 9.81)))
            .collect();
        let keyframes: Vec<(f64, So3)> = (0..8)
            .map(|k| {
                let t = 0.25 * k as f64;
                (t, So3::exp(&(omega * t)).compose(&r_bc))
            })
            .collect();
        let params = PreintegrationParams::new(slam_preint::ImuNoise::euroc());
        let found = rotation_pairs(&keyframes, &samples, params, ImuBias::zero());
        assert_eq!(found.len(), 7);
        for pair in &found {
            assert!((pair.r_b.log() - omega * 0.25).norm() < 1e-9);
            assert!(residual(pair, &r_bc) < 1e-9);
        }
        // Past the record's end there is nothing to integrate.
        let late = [(1.9, So3::identity()), (2.1, So3::identity())];
        assert!(rotation_pairs(&late, &samples, params, ImuBias::zero()).is_empty());
    }
}
