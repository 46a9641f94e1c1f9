//! SO(3) pieces of the per-sample hot path: the exponential and left Jacobian of one increment
//! from one shared set of coefficients, `Jr Jrᵀ` in closed form, and products with `[u]×`
//! written as cross products.

use nalgebra::{Matrix3, Vector3};
use slam_optim::lie::hat;

/// Below this angle the coefficients use their Taylor series (truncation below 1e-15 relative),
/// which needs no trigonometry; an IMU sample rotates by ω·dt, a few milliradians at 200 Hz.
const SERIES_ANGLE: f64 = 0.1;

/// `Exp(w)`, `Jl(w)` and the coefficient of `Jr(w) Jr(w)ᵀ` for one rotation increment `w`.
pub(crate) struct Increment {
    /// `Exp(w)`.
    pub exp: Matrix3<f64>,
    /// `Jl(w) = Exp(w)·Jr(w) = Jr(w)ᵀ`.
    pub jl: Matrix3<f64>,
    /// `Jr Jrᵀ = I + c·[w]×²` (as `[w]×³ = −θ²[w]×`).
    jr_jrt: f64,
    theta2: f64,
}

impl Increment {
    pub fn new(w: &Vector3<f64>) -> Self {
        let t2 = w.norm_squared();
        // sin θ/θ, (1 - cos θ)/θ², (θ - sin θ)/θ³
        let (sinc, a, b) = if t2 < SERIES_ANGLE * SERIES_ANGLE {
            let t4 = t2 * t2;
            let t6 = t4 * t2;
            (
                1.0 - t2 / 6.0 + t4 / 120.0 - t6 / 5040.0 + t4 * t4 / 362880.0,
                0.5 - t2 / 24.0 + t4 / 720.0 - t6 / 40320.0 + t4 * t4 / 3628800.0,
                1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t6 / 362880.0 + t4 * t4 / 39916800.0,
            )
        } else {
            let t = t2.sqrt();
            let (s, c) = t.sin_cos();
            (s / t, (1.0 - c) / t2, (t - s) / (t2 * t))
        };
        let h = hat(w);
        // [w]×² = w wᵀ − θ² I
        let h2 = w * w.transpose() - Matrix3::identity() * t2;
        let i = Matrix3::identity();
        Self {
            exp: i + h * sinc + h2 * a,
            jl: i + h * a + h2 * b,
            jr_jrt: 2.0 * b - a * a - b * b * t2,
            theta2: t2,
        }
    }

    /// `R Jr(w) Jr(w)ᵀ Rᵀ` given `v = R w` (the adjoint turns it into the same form in `v`).
    pub fn rotated_jr_jrt(&self, v: &Vector3<f64>) -> Matrix3<f64> {
        let i = Matrix3::identity();
        i + (v * v.transpose() - i * self.theta2) * self.jr_jrt
    }
}

/// `Exp(w)` and `Jr(w)`.
pub(crate) fn exp_and_right_jacobian(w: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let inc = Increment::new(w);
    (inc.exp, inc.jl.transpose())
}

/// `[u]× m`, column by column `u × m_k`.
pub(crate) fn skew_mul(u: &Vector3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
    let (r0, r1, r2) = (m.row(0), m.row(1), m.row(2));
    Matrix3::from_rows(&[
        r2 * u.y - r1 * u.z,
        r0 * u.z - r2 * u.x,
        r1 * u.x - r0 * u.y,
    ])
}

/// `m [u]×`.
pub(crate) fn mul_skew(m: &Matrix3<f64>, u: &Vector3<f64>) -> Matrix3<f64> {
    let (c0, c1, c2) = (m.column(0), m.column(1), m.column(2));
    Matrix3::from_columns(&[
        c1 * u.z - c2 * u.y,
        c2 * u.x - c0 * u.z,
        c0 * u.y - c1 * u.x,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use slam_optim::lie::{LieGroup, So3};

    fn vec3() -> impl Strategy<Value = Vector3<f64>> {
        (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| Vector3::new(x, y, z))
    }

    proptest! {
        #[test]
        fn matches_slam_optim(
            w in vec3(), r in vec3(),
            s in prop::sample::select(vec![1e-9, 1e-4, 0.05, 0.0999, 0.1001, 1.0, 2.5]),
        ) {
            let w = w * s;
            let inc = Increment::new(&w);
            let jr = So3::jr(&w);
            prop_assert!((inc.exp - So3::exp(&w).matrix()).amax() < 1e-15);
            prop_assert!((inc.jl - So3::jl(&w)).amax() < 1e-15);
            let rot = So3::exp(&r).matrix();
            let want = rot * jr * jr.transpose() * rot.transpose();
            prop_assert!((inc.rotated_jr_jrt(&(rot * w)) - want).amax() < 1e-14);
        }

        #[test]
        fn skew_products(u in vec3(), a in vec3(), b in vec3(), c in vec3()) {
            let m = Matrix3::from_columns(&[a, b, c]);
            prop_assert!((skew_mul(&u, &m) - hat(&u) * m).amax() < 1e-15);
            prop_assert!((mul_skew(&m, &u) - m * hat(&u)).amax() < 1e-15);
        }
    }
}
