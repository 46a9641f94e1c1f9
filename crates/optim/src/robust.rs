//! Robust kernels. The objective term of a factor is `½ ρ(s)` with `s = ‖r‖²` of its whitened
//! residual; the solver rescales residual and Jacobian by `√ρ'(s)`, which is exactly Ceres's
//! corrector for kernels with `ρ'' ≤ 0` (all of these) and g2o's weighting.

/// A robust loss `ρ(s)` with scale `a` (in whitened residual units).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum RobustKernel {
    /// `ρ = s` inside `a`, `2a√s − a²` outside: quadratic near zero, linear for outliers.
    Huber(f64),
    /// `ρ = a² log(1 + s/a²)`.
    Cauchy(f64),
    /// `ρ = a²/3 (1 − (1 − s/a²)³)` inside `a`, constant outside: outliers are ignored.
    Tukey(f64),
    /// `ρ = a² s / (a² + s)`: smooth and redescending, an outlier's pull falls like `1/r³`
    /// (the kernel of graduated non-convexity, Yang et al. 2020).
    GemanMcClure(f64),
}

impl RobustKernel {
    /// `[ρ(s), ρ'(s)]`.
    pub fn evaluate(&self, s: f64) -> [f64; 2] {
        match *self {
            Self::Huber(a) => {
                let b = a * a;
                if s <= b {
                    [s, 1.0]
                } else {
                    let r = s.sqrt();
                    [2.0 * a * r - b, (a / r).max(f64::MIN_POSITIVE)]
                }
            }
            Self::Cauchy(a) => {
                let b = a * a;
                let sum = 1.0 + s / b;
                [b * sum.ln(), (1.0 / sum).max(f64::MIN_POSITIVE)]
            }
            Self::Tukey(a) => {
                let b = a * a;
                if s <= b {
                    let v = 1.0 - s / b;
                    [b / 3.0 * (1.0 - v * v * v), v * v]
                } else {
                    [b / 3.0, 0.0]
                }
            }
            Self::GemanMcClure(a) => {
                let b = a * a;
                let sum = b + s;
                [b * s / sum, (b * b / (sum * sum)).max(f64::MIN_POSITIVE)]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn derivative_matches_central_differences(s in 0.01..50.0f64, a in 0.5..3.0f64) {
            for k in [RobustKernel::Huber(a), RobustKernel::Cauchy(a), RobustKernel::Tukey(a), RobustKernel::GemanMcClure(a)] {
                let h = 1e-6;
                // skip the kink of Huber and Tukey at s = a²
                prop_assume!((s - a * a).abs() > 1e-3);
                let d = (k.evaluate(s + h)[0] - k.evaluate(s - h)[0]) / (2.0 * h);
                prop_assert!((d - k.evaluate(s)[1]).abs() < 1e-6, "{k:?} at {s}");
            }
        }

        #[test]
        fn kernels_are_quadratic_near_zero_and_never_exceed_it(s in 0.0..50.0f64, a in 0.5..3.0f64) {
            for k in [RobustKernel::Huber(a), RobustKernel::Cauchy(a), RobustKernel::Tukey(a), RobustKernel::GemanMcClure(a)] {
                let [rho, d] = k.evaluate(s);
                prop_assert!(rho <= s + 1e-12);
                prop_assert!((0.0..=1.0).contains(&d));
                prop_assert!((k.evaluate(1e-12)[1] - 1.0).abs() < 1e-6);
            }
        }
    }
}
