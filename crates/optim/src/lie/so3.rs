//! SO(3), stored as a unit quaternion.

use super::LieGroup;
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// Below this angle the exponential and logarithm use their Taylor series (relative error below
/// 1e-16 there), where the closed forms would divide 0 by 0.
const SMALL_ANGLE: f64 = 1e-5;

/// A 3D rotation. With the `serde` feature it is written as its unit quaternion
/// `{ "w": …, "x": …, "y": …, "z": … }`; reading normalises it and refuses a zero or non-finite
/// one.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "QuaternionWxyz", into = "QuaternionWxyz")
)]
pub struct So3 {
    q: UnitQuaternion<f64>,
}

/// The serde form of [`So3`], with named components so that no order is implied.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct QuaternionWxyz {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

#[cfg(feature = "serde")]
impl From<So3> for QuaternionWxyz {
    fn from(r: So3) -> Self {
        let q = r.q.quaternion();
        Self {
            w: q.w,
            x: q.i,
            y: q.j,
            z: q.k,
        }
    }
}

#[cfg(feature = "serde")]
impl TryFrom<QuaternionWxyz> for So3 {
    type Error = String;

    fn try_from(q: QuaternionWxyz) -> Result<Self, String> {
        let raw = nalgebra::Quaternion::new(q.w, q.x, q.y, q.z);
        let norm = raw.norm();
        if (norm - 1.0).abs() <= 4.0 * f64::EPSILON {
            // Already unit (as written): kept to the bit, so files round-trip exactly.
            Ok(Self::from_quaternion(UnitQuaternion::new_unchecked(raw)))
        } else if norm.is_finite() && norm > 1e-12 {
            Ok(Self::from_quaternion(UnitQuaternion::from_quaternion(raw)))
        } else {
            Err(format!(
                "rotation quaternion (w {}, x {}, y {}, z {}) is zero or not finite",
                q.w, q.x, q.y, q.z
            ))
        }
    }
}

/// The skew-symmetric matrix `[w]×` with `[w]× v = w × v`.
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// Inverse of [`hat`]: the vector of a skew-symmetric matrix (its antisymmetric part).
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

impl So3 {
    /// From a unit quaternion.
    pub fn from_quaternion(q: UnitQuaternion<f64>) -> Self {
        Self { q }
    }

    /// From quaternion components `w, x, y, z`, normalised; `None` for a zero or non-finite one.
    pub fn from_wxyz(w: f64, x: f64, y: f64, z: f64) -> Option<Self> {
        let q = Quaternion::new(w, x, y, z);
        let n = q.norm();
        (n.is_finite() && n > 0.0)
            .then(|| Self::from_quaternion(UnitQuaternion::new_unchecked(q / n)))
    }

    /// From a rotation matrix (re-orthonormalised through the quaternion).
    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        let r = Rotation3::from_matrix_unchecked(*m);
        Self::from_quaternion(UnitQuaternion::from_rotation_matrix(&r))
    }

    /// Rotation about the z axis by `yaw` radians.
    pub fn from_yaw(yaw: f64) -> Self {
        Self::exp(&Vector3::new(0.0, 0.0, yaw))
    }

    /// The unit quaternion.
    pub fn quaternion(&self) -> &UnitQuaternion<f64> {
        &self.q
    }

    /// The rotation matrix.
    pub fn matrix(&self) -> Matrix3<f64> {
        self.q.to_rotation_matrix().into_inner()
    }

    /// Rotates a point.
    pub fn act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.q.transform_vector(p)
    }

    /// Rotates a point by the inverse rotation.
    pub fn inverse_act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.q.inverse_transform_vector(p)
    }

    /// The rotation angle in [0, π].
    pub fn angle(&self) -> f64 {
        self.log().norm()
    }

    /// `Jr(ω)` of SO(3): `I - (1-cos θ)/θ² [ω]× + (θ - sin θ)/θ³ [ω]×²`.
    pub fn jr(w: &Vector3<f64>) -> Matrix3<f64> {
        let (a, b) = jacobian_coefficients(w.norm_squared());
        let h = hat(w);
        Matrix3::identity() - h * a + h * h * b
    }

    /// `Jr⁻¹(ω)` of SO(3): `I + ½[ω]× + (1/θ² - (1+cos θ)/(2θ sin θ)) [ω]×²`.
    pub fn jr_inv(w: &Vector3<f64>) -> Matrix3<f64> {
        let h = hat(w);
        Matrix3::identity() + h * 0.5 + h * h * inverse_jacobian_coefficient(w.norm())
    }

    /// `Jl(ω) = Jr(-ω)`, also the `V` matrix of the SE(3) exponential.
    pub fn jl(w: &Vector3<f64>) -> Matrix3<f64> {
        Self::jr(&-w)
    }

    /// `Jl⁻¹(ω) = Jr⁻¹(-ω)`.
    pub fn jl_inv(w: &Vector3<f64>) -> Matrix3<f64> {
        Self::jr_inv(&-w)
    }
}

/// Below this angle the Jacobian coefficients use their Taylor series to θ⁶ (truncation error
/// below 1e-16 relative), where the closed forms would lose digits to cancellation.
pub(crate) const SERIES_ANGLE: f64 = 0.1;

/// `(1-cos θ)/θ²` and `(θ - sin θ)/θ³` as functions of θ².
pub(crate) fn jacobian_coefficients(theta2: f64) -> (f64, f64) {
    if theta2 < SERIES_ANGLE * SERIES_ANGLE {
        let t4 = theta2 * theta2;
        (
            0.5 - theta2 / 24.0 + t4 / 720.0 - t4 * theta2 / 40320.0,
            1.0 / 6.0 - theta2 / 120.0 + t4 / 5040.0 - t4 * theta2 / 362880.0,
        )
    } else {
        let theta = theta2.sqrt();
        let half_sin = (0.5 * theta).sin();
        (
            2.0 * half_sin * half_sin / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    }
}

/// `1/θ² - (1+cos θ)/(2θ sin θ)`, the `[ω]×²` coefficient of `Jr⁻¹`.
fn inverse_jacobian_coefficient(theta: f64) -> f64 {
    if theta < SERIES_ANGLE {
        let t2 = theta * theta;
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0 + t2 * t2 * t2 / 1209600.0
    } else {
        let (s, c) = theta.sin_cos();
        1.0 / (theta * theta) - (1.0 + c) / (2.0 * theta * s)
    }
}

impl LieGroup<3> for So3 {
    fn identity() -> Self {
        Self::from_quaternion(UnitQuaternion::identity())
    }

    fn exp(w: &Vector3<f64>) -> Self {
        let theta2 = w.norm_squared();
        let (real, imag_scale) = if theta2 < SMALL_ANGLE * SMALL_ANGLE {
            // cos(θ/2) and sin(θ/2)/θ to fourth order.
            (
                1.0 - theta2 / 8.0 + theta2 * theta2 / 384.0,
                0.5 - theta2 / 48.0 + theta2 * theta2 / 3840.0,
            )
        } else {
            let theta = theta2.sqrt();
            let (s, c) = (0.5 * theta).sin_cos();
            (c, s / theta)
        };
        let v = w * imag_scale;
        Self::from_quaternion(UnitQuaternion::new_unchecked(Quaternion::new(
            real, v.x, v.y, v.z,
        )))
    }

    fn log(&self) -> Vector3<f64> {
        // q and -q are the same rotation: pick w ≥ 0 so the angle lies in [0, π].
        let q = self.q.quaternion();
        let (w, v) = if q.w < 0.0 {
            (-q.w, -q.imag())
        } else {
            (q.w, q.imag())
        };
        let n2 = v.norm_squared();
        if n2 < SMALL_ANGLE * SMALL_ANGLE {
            // θ = 2 atan(n / w) ≈ 2 n / w (1 - n²/(3w²)); here w ≈ 1.
            v * (2.0 / w * (1.0 - n2 / (3.0 * w * w)))
        } else {
            let n = n2.sqrt();
            v * (2.0 * n.atan2(w) / n)
        }
    }

    fn compose(&self, other: &Self) -> Self {
        Self::from_quaternion(renormalize(self.q * other.q))
    }

    fn inverse(&self) -> Self {
        Self::from_quaternion(self.q.inverse())
    }

    fn adjoint(&self) -> Matrix3<f64> {
        self.matrix()
    }

    fn right_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
        Self::jr(w)
    }

    fn right_jacobian_inverse(w: &Vector3<f64>) -> Matrix3<f64> {
        Self::jr_inv(w)
    }
}

/// Products of unit quaternions drift from unit norm by rounding; renormalise so long chains of
/// compositions stay on the group.
fn renormalize(q: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let q = q.into_inner();
    UnitQuaternion::new_unchecked(q / q.norm())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::laws;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    laws::lie_group_laws!(So3, 3, laws::arb_so3());

    #[test]
    fn log_near_pi_is_accurate() {
        for &angle in &[std::f64::consts::PI, std::f64::consts::PI - 1e-9, 3.1] {
            let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
            let r = So3::exp(&(axis * angle));
            let w = r.log();
            assert_relative_eq!(w.norm(), angle, epsilon = 1e-12);
            assert_relative_eq!(So3::exp(&w).matrix(), r.matrix(), epsilon = 1e-12);
        }
    }

    #[test]
    fn matrix_round_trip_and_action() {
        let r = So3::exp(&Vector3::new(0.3, -0.2, 1.1));
        let p = Vector3::new(1.0, 2.0, 3.0);
        assert_relative_eq!(r.act(&p), r.matrix() * p, epsilon = 1e-14);
        assert_relative_eq!(r.inverse_act(&r.act(&p)), p, epsilon = 1e-14);
        assert_relative_eq!(
            So3::from_matrix(&r.matrix()).matrix(),
            r.matrix(),
            epsilon = 1e-14
        );
    }

    #[test]
    fn hat_vee_round_trip() {
        let w = Vector3::new(0.1, -0.7, 2.0);
        let p = Vector3::new(-1.0, 0.5, 0.25);
        assert_eq!(vee(&hat(&w)), w);
        assert_relative_eq!(hat(&w) * p, w.cross(&p), epsilon = 1e-15);
    }

    #[test]
    fn rejects_degenerate_quaternion() {
        assert!(So3::from_wxyz(0.0, 0.0, 0.0, 0.0).is_none());
        assert!(So3::from_wxyz(f64::NAN, 0.0, 0.0, 1.0).is_none());
        let r = So3::from_wxyz(2.0, 0.0, 0.0, 0.0).unwrap();
        assert_relative_eq!(r.matrix(), Matrix3::identity(), epsilon = 1e-15);
    }

    proptest! {
        #[test]
        fn jr_inverse_is_inverse(w in laws::arb_vec3(3.0)) {
            let prod = So3::jr(&w) * So3::jr_inv(&w);
            prop_assert!((prod - Matrix3::identity()).amax() < 1e-9);
        }
    }
}
