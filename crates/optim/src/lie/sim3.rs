//! Sim(3): similarity transforms `p ↦ s R p + t`, tangent (ω, v, σ) with σ = log s.

use super::{LieGroup, So3, hat, invert_jacobian, right_jacobian_series};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// 7-vector tangent of Sim(3).
pub type Vector7 = SVector<f64, 7>;
/// 7x7 matrix on the Sim(3) tangent.
pub type Matrix7 = SMatrix<f64, 7, 7>;

/// A similarity transform `p ↦ s R p + t` (the form ORB-SLAM's loop closing uses).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sim3 {
    /// Rotation part.
    pub rotation: So3,
    /// Translation part.
    pub translation: Vector3<f64>,
    /// Scale, positive.
    pub scale: f64,
}

impl Sim3 {
    /// From rotation, translation and a positive scale.
    pub fn new(rotation: So3, translation: Vector3<f64>, scale: f64) -> Self {
        Self {
            rotation,
            translation,
            scale,
        }
    }

    /// Transforms a point: `s R p + t`.
    pub fn act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.act(p) * self.scale + self.translation
    }

    /// The matrix `W` with `t = W v` in the exponential: `∫₀¹ e^{σs} Exp(sω) ds`, which is the
    /// series `Σ Mᵏ/(k+1)!` of `M = σI + [ω]×`. The series is used for `σ² + θ² < 1`, where the
    /// closed form `a I + b [ω]× + c [ω]×²` would cancel catastrophically; above, the closed
    /// form is accurate.
    fn w_matrix(w: &Vector3<f64>, sigma: f64) -> Matrix3<f64> {
        let theta2 = w.norm_squared();
        let h = hat(w);
        if sigma * sigma + theta2 < 1.0 {
            let m = h + Matrix3::identity() * sigma;
            let mut term = Matrix3::identity();
            let mut sum = term;
            for k in 1..30 {
                term = term * m / (k as f64 + 1.0);
                sum += term;
                if term.amax() < 1e-18 {
                    break;
                }
            }
            return sum;
        }
        let scale = sigma.exp();
        // a = ∫ e^{σs} ds; here |σ| is not small unless θ ≥ ~1
        let a = if sigma == 0.0 {
            1.0
        } else {
            sigma.exp_m1() / sigma
        };
        let theta = theta2.sqrt();
        let (b, c) = if theta < 1e-8 {
            // θ → 0 (so |σ| ≥ 1): b = ∫ s e^{σs} ds, c = ∫ s²/2 e^{σs} ds
            let s2 = sigma * sigma;
            (
                (scale * (sigma - 1.0) + 1.0) / s2,
                (scale * (s2 - 2.0 * sigma + 2.0) - 2.0) / (2.0 * s2 * sigma),
            )
        } else {
            let (s, co) = theta.sin_cos();
            let d = sigma * sigma + theta2;
            // ∫ e^{σs} sin(θs) ds / θ and ∫ e^{σs} cos(θs) ds over [0, 1]
            let int_sin_over_theta = (scale * (sigma * s / theta - co) + 1.0) / d;
            let int_cos = (scale * (sigma * co + theta * s) - sigma) / d;
            (int_sin_over_theta, (a - int_cos) / theta2)
        };
        Matrix3::identity() * a + h * b + h * h * c
    }

    fn split(xi: &Vector7) -> (Vector3<f64>, Vector3<f64>, f64) {
        (
            xi.fixed_rows::<3>(0).into(),
            xi.fixed_rows::<3>(3).into(),
            xi[6],
        )
    }

    /// The matrix of `ad_ξ`, the Lie bracket with ξ.
    fn ad(xi: &Vector7) -> Matrix7 {
        let (w, v, sigma) = Self::split(xi);
        let mut m = Matrix7::zeros();
        let hw = hat(&w);
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&hw);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&hat(&v));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(hw + Matrix3::identity() * sigma));
        m.fixed_view_mut::<3, 1>(3, 6).copy_from(&-v);
        m
    }
}

impl LieGroup<7> for Sim3 {
    fn identity() -> Self {
        Self::new(So3::identity(), Vector3::zeros(), 1.0)
    }

    fn exp(xi: &Vector7) -> Self {
        let (w, v, sigma) = Self::split(xi);
        Self::new(So3::exp(&w), Self::w_matrix(&w, sigma) * v, sigma.exp())
    }

    fn log(&self) -> Vector7 {
        let w = self.rotation.log();
        let sigma = self.scale.ln();
        let v = Self::w_matrix(&w, sigma)
            .lu()
            .solve(&self.translation)
            .unwrap_or_else(|| Vector3::from_element(f64::NAN));
        Vector7::from_iterator(w.iter().chain(v.iter()).copied().chain([sigma]))
    }

    fn compose(&self, other: &Self) -> Self {
        Self::new(
            self.rotation.compose(&other.rotation),
            self.rotation.act(&other.translation) * self.scale + self.translation,
            self.scale * other.scale,
        )
    }

    fn inverse(&self) -> Self {
        let r = self.rotation.inverse();
        let inv_scale = 1.0 / self.scale;
        Self::new(r, -r.act(&self.translation) * inv_scale, inv_scale)
    }

    fn adjoint(&self) -> Matrix7 {
        let r = self.rotation.matrix();
        let mut m = Matrix7::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(hat(&self.translation) * r));
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(r * self.scale));
        m.fixed_view_mut::<3, 1>(3, 6).copy_from(&-self.translation);
        m[(6, 6)] = 1.0;
        m
    }

    fn right_jacobian(xi: &Vector7) -> Matrix7 {
        right_jacobian_series(&Self::ad(xi))
    }

    fn right_jacobian_inverse(xi: &Vector7) -> Matrix7 {
        invert_jacobian(Self::right_jacobian(xi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::laws;
    use approx::assert_relative_eq;

    laws::lie_group_laws!(Sim3, 7, laws::arb_sim3());

    #[test]
    fn action_composes() {
        let x = Sim3::exp(&Vector7::from_column_slice(&[
            0.1, 0.2, -0.3, 1.0, 0.5, -2.0, 0.4,
        ]));
        let y = Sim3::exp(&Vector7::from_column_slice(&[
            -0.5, 0.0, 0.9, 0.0, 3.0, 1.0, -0.2,
        ]));
        let p = Vector3::new(0.7, -0.1, 2.0);
        assert_relative_eq!(x.compose(&y).act(&p), x.act(&y.act(&p)), epsilon = 1e-13);
        assert_relative_eq!(x.inverse().act(&x.act(&p)), p, epsilon = 1e-13);
    }

    #[test]
    fn w_matrix_is_continuous_at_the_branch_limits() {
        // Both sides of the series/closed-form switch at σ² + θ² = 1, and of the θ → 0 limit.
        let w = Vector3::new(0.6, -0.5, 0.3).normalize();
        for sigma in [0.0, 0.5, -0.5] {
            let theta = (1.0f64 - sigma * sigma).sqrt();
            let a = Sim3::w_matrix(&(w * (theta - 1e-12)), sigma);
            let b = Sim3::w_matrix(&(w * (theta + 1e-12)), sigma);
            assert_relative_eq!(a, b, epsilon = 1e-11);
        }
        let a = Sim3::w_matrix(&(w * 1e-9), 1.5);
        let b = Sim3::w_matrix(&(w * 2e-8), 1.5);
        assert_relative_eq!(a, b, epsilon = 5e-8);
    }
}
