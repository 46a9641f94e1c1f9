//! The SO(3) exponential and right Jacobian as matrices from one shared set of coefficients:
//! the per-sample hot path of preintegration needs both at the same small angle.

use nalgebra::{Matrix3, Vector3};
use slam_optim::lie::hat;

/// Below this angle the coefficients use their Taylor series (truncation below 1e-15 relative),
/// which needs no trigonometry; an IMU sample rotates by ω·dt, a few milliradians at 200 Hz.
const SERIES_ANGLE: f64 = 0.1;

/// `Exp(w)` and `Jr(w)` of SO(3) as matrices.
pub(crate) fn exp_and_right_jacobian(w: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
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
    let h2 = h * h;
    let i = Matrix3::identity();
    (i + h * sinc + h2 * a, i - h * a + h2 * b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use slam_optim::lie::{LieGroup, So3};

    proptest! {
        #[test]
        fn matches_slam_optim(x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.0f64, s in prop::sample::select(vec![1e-9, 1e-4, 0.05, 0.0999, 0.1001, 1.0, 2.5])) {
            let w = Vector3::new(x, y, z) * s;
            let (e, jr) = exp_and_right_jacobian(&w);
            prop_assert!((e - So3::exp(&w).matrix()).amax() < 1e-15);
            prop_assert!((jr - So3::jr(&w)).amax() < 1e-15);
        }
    }
}
