//! SE(2): planar rigid motions, tangent (vx, vy, θ) in GTSAM's Pose2 order.

use super::{LieGroup, invert_jacobian, right_jacobian_series};
use nalgebra::{Matrix2, Matrix3, UnitComplex, Vector2, Vector3};

/// A planar rigid transform `p ↦ R(θ) p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Se2 {
    /// Rotation part.
    pub rotation: UnitComplex<f64>,
    /// Translation part.
    pub translation: Vector2<f64>,
}

impl Se2 {
    /// From `x, y, θ`.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self {
            rotation: UnitComplex::new(theta),
            translation: Vector2::new(x, y),
        }
    }

    /// The rotation angle in (-π, π].
    pub fn angle(&self) -> f64 {
        self.rotation.angle()
    }

    /// Transforms a point.
    pub fn act(&self, p: &Vector2<f64>) -> Vector2<f64> {
        self.rotation * p + self.translation
    }

    /// `sin(θ/2) / (θ/2)`: the exponential's `V` matrix is this times `R(θ/2)`.
    fn half_angle_sinc(theta: f64) -> f64 {
        let h = 0.5 * theta;
        if h.abs() < 1e-4 {
            1.0 - h * h / 6.0 + h.powi(4) / 120.0
        } else {
            h.sin() / h
        }
    }

    fn ad(xi: &Vector3<f64>) -> Matrix3<f64> {
        Matrix3::new(0.0, -xi.z, xi.y, xi.z, 0.0, -xi.x, 0.0, 0.0, 0.0)
    }
}

impl LieGroup<3> for Se2 {
    fn identity() -> Self {
        Self::new(0.0, 0.0, 0.0)
    }

    fn exp(xi: &Vector3<f64>) -> Self {
        let theta = xi.z;
        let v = Vector2::new(xi.x, xi.y);
        let t = UnitComplex::new(0.5 * theta) * v * Self::half_angle_sinc(theta);
        Self {
            rotation: UnitComplex::new(theta),
            translation: t,
        }
    }

    fn log(&self) -> Vector3<f64> {
        let theta = self.angle();
        let v = UnitComplex::new(-0.5 * theta) * self.translation / Self::half_angle_sinc(theta);
        Vector3::new(v.x, v.y, theta)
    }

    fn compose(&self, other: &Self) -> Self {
        let rotation = self.rotation * other.rotation;
        Self {
            rotation: UnitComplex::new_normalize(*rotation.complex()),
            translation: self.act(&other.translation),
        }
    }

    fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        Self {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    fn adjoint(&self) -> Matrix3<f64> {
        let r: Matrix2<f64> = self.rotation.to_rotation_matrix().into_inner();
        let t = self.translation;
        Matrix3::new(
            r[(0, 0)],
            r[(0, 1)],
            t.y,
            r[(1, 0)],
            r[(1, 1)],
            -t.x,
            0.0,
            0.0,
            1.0,
        )
    }

    fn right_jacobian(xi: &Vector3<f64>) -> Matrix3<f64> {
        right_jacobian_series(&Self::ad(xi))
    }

    fn right_jacobian_inverse(xi: &Vector3<f64>) -> Matrix3<f64> {
        invert_jacobian(Self::right_jacobian(xi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::laws;
    use approx::assert_relative_eq;

    laws::lie_group_laws!(Se2, 3, laws::arb_se2());

    #[test]
    fn compose_matches_planar_formula() {
        let a = Se2::new(1.0, 2.0, 0.5);
        let b = Se2::new(-0.5, 0.3, -1.2);
        let c = a.compose(&b);
        let p = Vector2::new(0.2, -0.7);
        assert_relative_eq!(c.act(&p), a.act(&b.act(&p)), epsilon = 1e-14);
        assert_relative_eq!(c.angle(), 0.5 - 1.2, epsilon = 1e-14);
    }

    #[test]
    fn log_at_pi() {
        let x = Se2::new(1.0, -1.0, std::f64::consts::PI);
        assert_relative_eq!(
            Se2::exp(&x.log()).translation,
            x.translation,
            epsilon = 1e-12
        );
    }
}
