//! The coefficients of one rotation increment, shared by the per-sample step (`ΔR·Exp(w)`,
//! `ΔR·Jl(w)` and `Jr Jrᵀ`) and the IMU factor (`Exp` and `Jr`).

use nalgebra::{Matrix3, Vector3};
use slam_optim::lie::hat;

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
    /// sin θ/θ, (1 − cos θ)/θ², (θ − sin θ)/θ³, θ².
    pub sinc: f64,
    pub a: f64,
    pub b: f64,
    pub theta2: f64,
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
            sinc,
            a,
            b,
            theta2: t2,
        }
    }
}

/// `Exp(w) = I + sinc·[w]× + a·[w]×²` and `Jr(w) = I − a·[w]× + b·[w]×²`.
pub(crate) fn exp_and_right_jacobian(w: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let inc = Increment::new(w);
    let h = hat(w);
    let h2 = h * h;
    let i = Matrix3::identity();
    (i + h * inc.sinc + h2 * inc.a, i - h * inc.a + h2 * inc.b)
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
            w in vec3(),
            s in prop::sample::select(vec![1e-9, 1e-4, 0.05, 0.0999, 0.1001, 1.0, 2.5]),
        ) {
            let w = w * s;
            let (e, jr) = exp_and_right_jacobian(&w);
            prop_assert!((e - So3::exp(&w).matrix()).amax() < 1e-15);
            prop_assert!((jr - So3::jr(&w)).amax() < 1e-15);
        }
    }
}
