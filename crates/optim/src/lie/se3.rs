//! SE(3): rigid motions, tangent (ω, v).

use super::so3::{SERIES_ANGLE, jacobian_coefficients};
use super::{LieGroup, So3, hat};
use nalgebra::{Isometry3, Matrix3, Matrix4, Matrix6, Translation3, Vector3, Vector6};

/// A rigid transform `p ↦ R p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Se3 {
    /// Rotation part.
    pub rotation: So3,
    /// Translation part.
    pub translation: Vector3<f64>,
}

impl Se3 {
    /// From rotation and translation.
    pub fn new(rotation: So3, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pure translation.
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self::new(So3::identity(), translation)
    }

    /// From a nalgebra isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Self::new(So3::from_quaternion(iso.rotation), iso.translation.vector)
    }

    /// As a nalgebra isometry.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.translation),
            *self.rotation.quaternion(),
        )
    }

    /// The 4x4 homogeneous matrix.
    pub fn matrix(&self) -> Matrix4<f64> {
        self.to_isometry().to_homogeneous()
    }

    /// Transforms a point: `R p + t`.
    pub fn act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.act(p) + self.translation
    }

    /// Transforms a point by the inverse: `Rᵀ (p - t)`.
    pub fn inverse_act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.inverse_act(&(p - self.translation))
    }

    /// The rotation and translation parts of a tangent vector.
    fn split(xi: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (xi.fixed_rows::<3>(0).into(), xi.fixed_rows::<3>(3).into())
    }

    /// The lower-left block `Q` of the left Jacobian (Barfoot's closed form), which couples
    /// rotation and translation.
    fn left_jacobian_q(w: &Vector3<f64>, v: &Vector3<f64>) -> Matrix3<f64> {
        let theta2 = w.norm_squared();
        let (c1, c2, c3) = if theta2 < SERIES_ANGLE * SERIES_ANGLE {
            let t4 = theta2 * theta2;
            let t6 = t4 * theta2;
            (
                1.0 / 6.0 - theta2 / 120.0 + t4 / 5040.0 - t6 / 362880.0,
                1.0 / 24.0 - theta2 / 720.0 + t4 / 40320.0 - t6 / 3628800.0,
                -1.0 / 120.0 + theta2 / 5040.0 - t4 / 362880.0 + t6 / 39916800.0,
            )
        } else {
            let theta = theta2.sqrt();
            let (s, c) = theta.sin_cos();
            let t4 = theta2 * theta2;
            (
                (theta - s) / (theta2 * theta),
                (theta2 / 2.0 + c - 1.0) / t4,
                (theta - s - theta2 * theta / 6.0) / (t4 * theta),
            )
        };
        let (p, r) = (hat(w), hat(v));
        let pr = p * r;
        let rp = r * p;
        let prp = pr * p;
        r * 0.5
            + (pr + rp + prp) * c1
            + (p * pr + rp * p - prp * 3.0) * c2
            + (prp * p + p * prp) * (0.5 * (c2 + 3.0 * c3))
    }

    /// Assembles `[[A, 0], [C, A]]`.
    fn lower_block_triangular(a: &Matrix3<f64>, c: &Matrix3<f64>) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(a);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(a);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(c);
        m
    }
}

impl LieGroup<6> for Se3 {
    fn identity() -> Self {
        Self::new(So3::identity(), Vector3::zeros())
    }

    fn exp(xi: &Vector6<f64>) -> Self {
        let (w, v) = Self::split(xi);
        Self::new(So3::exp(&w), So3::jl(&w) * v)
    }

    fn log(&self) -> Vector6<f64> {
        let w = self.rotation.log();
        let v = So3::jl_inv(&w) * self.translation;
        Vector6::new(w.x, w.y, w.z, v.x, v.y, v.z)
    }

    fn compose(&self, other: &Self) -> Self {
        Self::new(
            self.rotation.compose(&other.rotation),
            self.rotation.act(&other.translation) + self.translation,
        )
    }

    fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        Self::new(r, -r.act(&self.translation))
    }

    fn adjoint(&self) -> Matrix6<f64> {
        let r = self.rotation.matrix();
        Self::lower_block_triangular(&r, &(hat(&self.translation) * r))
    }

    fn right_jacobian(xi: &Vector6<f64>) -> Matrix6<f64> {
        Self::left_jacobian(&-xi)
    }

    fn right_jacobian_inverse(xi: &Vector6<f64>) -> Matrix6<f64> {
        Self::left_jacobian_inverse(&-xi)
    }

    fn left_jacobian(xi: &Vector6<f64>) -> Matrix6<f64> {
        let (w, v) = Self::split(xi);
        let (a, b) = jacobian_coefficients(w.norm_squared());
        let h = hat(&w);
        let jl = Matrix3::identity() + h * a + h * h * b;
        Self::lower_block_triangular(&jl, &Self::left_jacobian_q(&w, &v))
    }

    fn left_jacobian_inverse(xi: &Vector6<f64>) -> Matrix6<f64> {
        let (w, v) = Self::split(xi);
        let jl_inv = So3::jl_inv(&w);
        let q = Self::left_jacobian_q(&w, &v);
        Self::lower_block_triangular(&jl_inv, &(-jl_inv * q * jl_inv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::laws;
    use approx::assert_relative_eq;

    laws::lie_group_laws!(Se3, 6, laws::arb_se3());

    #[test]
    fn action_matches_homogeneous_matrix() {
        let x = Se3::exp(&Vector6::new(0.2, -0.4, 0.9, 1.0, -2.0, 0.5));
        let p = Vector3::new(0.3, 0.2, -1.0);
        let m = x.matrix() * p.push(1.0);
        assert_relative_eq!(x.act(&p), m.xyz(), epsilon = 1e-14);
        assert_relative_eq!(x.inverse_act(&x.act(&p)), p, epsilon = 1e-14);
        assert_relative_eq!(
            x.compose(&x).matrix(),
            x.matrix() * x.matrix(),
            epsilon = 1e-13
        );
    }

    #[test]
    fn exp_of_pure_translation() {
        let x = Se3::exp(&Vector6::new(0.0, 0.0, 0.0, 1.0, 2.0, 3.0));
        assert_relative_eq!(x.translation, Vector3::new(1.0, 2.0, 3.0));
    }
}
