//! SO(3) pieces of the per-sample hot path: `ΔR·Exp(w)` and `ΔR·Jl(w)` of one increment from
//! one shared set of coefficients, `Jr Jrᵀ` in closed form, and products with `[u]×`
//! written as cross products.

use nalgebra::{Matrix3, Vector3};

/// Below this angle the coefficients use their Taylor series (truncation below 1e-15 relative),
/// which needs no trigonometry; an IMU sample rotates by ω·dt, a few milliradians at 200 Hz.
const SERIES_ANGLE: f64 = 0.1;

/// Taylor coefficients in θ² of sin θ/θ, (1 − cos θ)/θ² and (θ − sin θ)/θ³: ±1/(2k+1)!,
/// ±1/(2k+2)! and ±1/(2k+3)!.
const SINC_SERIES: [f64; 5] = [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0];
const A_SERIES: [f64; 5] = [
    0.5,
    -1.0 / 24.0,
    1.0 / 720.0,
    -1.0 / 40320.0,
    1.0 / 3628800.0,
];
const B_SERIES: [f64; 5] = [
    1.0 / 6.0,
    -1.0 / 120.0,
    1.0 / 5040.0,
    -1.0 / 362880.0,
    1.0 / 39916800.0,
];

/// The coefficients of `Exp(w)`, `Jl(w)` and `Jr(w) Jr(w)ᵀ` for one rotation increment `w`,
/// all polynomials in `[w]×` (Rodrigues).
pub(crate) struct Increment {
    w: Vector3<f64>,
    /// sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³, θ².
    sinc: f64,
    a: f64,
    b: f64,
    theta2: f64,
}

impl Increment {
    #[inline(always)]
    pub fn new(w: &Vector3<f64>) -> Self {
        let t2 = w.norm_squared();
        let (sinc, a, b) = if t2 < SERIES_ANGLE * SERIES_ANGLE {
            // Horner form with the reciprocal factorials as constants: no division.
            let series = |c: [f64; 5]| c[0] + t2 * (c[1] + t2 * (c[2] + t2 * (c[3] + t2 * c[4])));
            (series(SINC_SERIES), series(A_SERIES), series(B_SERIES))
        } else {
            let t = t2.sqrt();
            let (s, c) = t.sin_cos();
            (s / t, (1.0 - c) / t2, (t - s) / (t2 * t))
        };
        Self {
            w: *w,
            sinc,
            a,
            b,
            theta2: t2,
        }
    }

    /// `(R·Exp(w), R·Jl(w))` from the shared products `R[w]×` and `R[w]×² = (Rw)wᵀ − θ²R`,
    /// cheaper than forming both matrices and multiplying twice.
    #[inline(always)]
    pub fn apply(&self, r: &Matrix3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
        let rh = mul_skew(r, &self.w);
        let rh2 = (r * self.w) * self.w.transpose() - r * self.theta2;
        (
            r + rh * self.sinc + rh2 * self.a,
            r + rh * self.a + rh2 * self.b,
        )
    }

    /// `R Jr(w) Jr(w)ᵀ Rᵀ = I + c·[Rw]×²` with `c = 2b − a² − b²θ²` (as `[w]×³ = −θ²[w]×`).
    #[inline(always)]
    pub fn rotated_jr_jrt(&self, rw: &Vector3<f64>) -> Matrix3<f64> {
        let i = Matrix3::identity();
        let c = 2.0 * self.b - self.a * self.a - self.b * self.b * self.theta2;
        i + (rw * rw.transpose() - i * self.theta2) * c
    }
}

/// `Exp(w)` and `Jr(w)` as matrices.
pub(crate) fn exp_and_right_jacobian(w: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let (exp, jl) = Increment::new(w).apply(&Matrix3::identity());
    (exp, jl.transpose())
}

/// `[u]× m`, column by column `u × m_k` (written out: the compiler keeps it in registers).
#[inline(always)]
pub(crate) fn skew_mul(u: &Vector3<f64>, m: &Matrix3<f64>) -> Matrix3<f64> {
    let (x, y, z) = (u.x, u.y, u.z);
    Matrix3::new(
        y * m.m31 - z * m.m21,
        y * m.m32 - z * m.m22,
        y * m.m33 - z * m.m23,
        z * m.m11 - x * m.m31,
        z * m.m12 - x * m.m32,
        z * m.m13 - x * m.m33,
        x * m.m21 - y * m.m11,
        x * m.m22 - y * m.m12,
        x * m.m23 - y * m.m13,
    )
}

/// `m [u]×`.
#[inline(always)]
pub(crate) fn mul_skew(m: &Matrix3<f64>, u: &Vector3<f64>) -> Matrix3<f64> {
    let (x, y, z) = (u.x, u.y, u.z);
    Matrix3::new(
        m.m12 * z - m.m13 * y,
        m.m13 * x - m.m11 * z,
        m.m11 * y - m.m12 * x,
        m.m22 * z - m.m23 * y,
        m.m23 * x - m.m21 * z,
        m.m21 * y - m.m22 * x,
        m.m32 * z - m.m33 * y,
        m.m33 * x - m.m31 * z,
        m.m31 * y - m.m32 * x,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use slam_optim::lie::{LieGroup, So3, hat};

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
            let rot = So3::exp(&r).matrix();
            let (e, jl) = inc.apply(&rot);
            prop_assert!((e - rot * So3::exp(&w).matrix()).amax() < 1e-15);
            prop_assert!((jl - rot * So3::jl(&w)).amax() < 1e-15);
            let (e, jr_m) = exp_and_right_jacobian(&w);
            prop_assert!((e - So3::exp(&w).matrix()).amax() < 1e-15);
            prop_assert!((jr_m - jr).amax() < 1e-15);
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
