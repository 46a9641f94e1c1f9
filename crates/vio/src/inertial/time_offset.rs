//! The camera–IMU time offset before the IMU initialisation, from rotations alone: the offset
//! `t_d` (`t_imu = t_camera + t_d`) and the gyro bias `b_g` that make the gyro's rotation
//! between consecutive keyframes, integrated over their stamps shifted by `t_d`, agree with
//! vision's, `R_bc · R_{c_i c_j} · R_bcᵀ` (the rotation-only temporal calibration of Kelly and
//! Sukhatme, and Kalibr's initial guess, in least squares instead of by correlation). Rotation
//! alone needs neither gravity nor velocities, so it runs before the inertial-only estimate,
//! which then integrates at the found offset; tracking refines the offset online afterwards
//! (`tracking/inertial.rs`).
//!
//! The offset is observable when the angular velocity changes between a pair's ends: a shift
//! `δ` turns the integrated rotation by about `(ω_j − ω_i) δ`. The estimate is refused when its
//! standard deviation (from the residuals' scatter) is above [`MAX_SIGMA`].

use nalgebra::{SMatrix, SVector, Vector3};
use slam_optim::lie::{LieGroup, So3};
use slam_preint::{ImuBias, ImuSample, Preintegrated, PreintegrationParams};

use super::hand_eye::samples_over;

/// Largest standard deviation of an accepted estimate, s.
const MAX_SIGMA: f64 = 2e-3;

/// Largest offset magnitude an estimate may take, s: the IMU record is fed this far ahead of
/// each frame (beyond it the frames' IMU intervals would need samples not yet there).
pub const MAX_TIME_OFFSET: f64 = 0.05;

/// Longest time between the two keyframes of a pair, s (a bias left over turns the integrated
/// rotation by `|δb| Δt`).
const MAX_PAIR_SPAN: f64 = 1.0;

/// Gauss–Newton iterations at most, and the step (s) below which they stop.
const ITERATIONS: usize = 10;
const CONVERGED: f64 = 1e-6;

/// Central-difference steps: the offset (s) and the gyro bias (rad/s).
const OFFSET_STEP: f64 = 1e-4;
const BIAS_STEP: f64 = 1e-5;

/// Huber threshold of a pair's residual angle, rad (against a pair whose visual rotation is
/// wrong).
const HUBER: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Least residual scatter assumed per rotation component, rad: vision's relative rotations
/// are good to about 0.02° (the EuRoC head), so a fit better than that is luck, not
/// information (and noise-free data would give any estimate a zero σ).
const MIN_RESIDUAL_SIGMA: f64 = 2e-4;

/// An accepted time offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeOffsetEstimate {
    /// `t_d`, s: `t_imu = t_camera + t_d`.
    pub seconds: f64,
    /// Its standard deviation, s.
    pub sigma: f64,
    /// The gyro bias estimated with it, rad/s.
    pub gyro_bias: Vector3<f64>,
    /// Keyframe pairs used.
    pub pairs: usize,
}

/// The offset within `±max_offset` seconds and the gyro bias that best explain the relative
/// rotations of consecutive `keyframes` (camera time s, `R_wc`) by the gyro `samples`, the
/// camera at rotation `r_bc` in the body; `None` when too few pairs are covered by samples,
/// the solution leaves the bounds or is not finite, or its σ is above `MAX_SIGMA` (2 ms).
pub fn estimate_time_offset(
    keyframes: &[(f64, So3)],
    samples: &[ImuSample],
    params: PreintegrationParams,
    r_bc: &So3,
    max_offset: f64,
) -> Option<TimeOffsetEstimate> {
    let pairs: Vec<Pair> = keyframes
        .windows(2)
        .filter(|p| p[1].0 > p[0].0 && p[1].0 - p[0].0 <= MAX_PAIR_SPAN)
        .map(|p| Pair {
            t_i: p[0].0,
            t_j: p[1].0,
            r_b: r_bc.compose(&p[0].1.inverse().compose(&p[1].1).compose(&r_bc.inverse())),
        })
        .filter(|p| samples_over(samples, p.t_i - max_offset, p.t_j + max_offset).is_some())
        .collect();
    // Four unknowns, three equations a pair: enough pairs to see the scatter.
    if pairs.len() < 8 {
        return None;
    }
    let problem = Problem {
        pairs: &pairs,
        samples,
        params,
    };
    let mut x = SVector::<f64, 4>::zeros();
    let mut weights = vec![1.0; pairs.len()];
    let mut normal = SMatrix::<f64, 4, 4>::zeros();
    for _ in 0..ITERATIONS {
        let residuals = problem.residuals(&x)?;
        for (w, r) in weights.iter_mut().zip(&residuals) {
            let e = r.norm();
            *w = if e <= HUBER { 1.0 } else { HUBER / e };
        }
        let jacobians = problem.jacobians(&x)?;
        normal = SMatrix::zeros();
        let mut gradient = SVector::<f64, 4>::zeros();
        for ((j, r), w) in jacobians.iter().zip(&residuals).zip(&weights) {
            normal += j.transpose() * j * *w;
            gradient += j.transpose() * r * *w;
        }
        let step = normal.cholesky()?.solve(&-gradient);
        x += step;
        if !(x.iter().all(|v| v.is_finite()) && x[0].abs() <= max_offset) {
            return None;
        }
        if step[0].abs() < CONVERGED {
            break;
        }
    }
    let residuals = problem.residuals(&x)?;
    let cost: f64 = residuals
        .iter()
        .zip(&weights)
        .map(|(r, w)| w * r.norm_squared())
        .sum();
    let dof = (3 * pairs.len()).saturating_sub(4).max(1) as f64;
    let scatter = (cost / dof).max(MIN_RESIDUAL_SIGMA * MIN_RESIDUAL_SIGMA);
    let covariance = normal.try_inverse()? * scatter;
    let sigma = covariance[(0, 0)].max(0.0).sqrt();
    (sigma <= MAX_SIGMA).then_some(TimeOffsetEstimate {
        seconds: x[0],
        sigma,
        gyro_bias: Vector3::new(x[1], x[2], x[3]),
        pairs: pairs.len(),
    })
}

/// Two consecutive keyframes' camera stamps and the body rotation vision sees between them.
struct Pair {
    t_i: f64,
    t_j: f64,
    r_b: So3,
}

/// The least-squares problem in `x = (t_d, b_g)`.
struct Problem<'a> {
    pairs: &'a [Pair],
    samples: &'a [ImuSample],
    params: PreintegrationParams,
}

impl Problem<'_> {
    /// Per pair, `Log(R_vision⁻¹ · ΔR_gyro)` at `x`.
    fn residuals(&self, x: &SVector<f64, 4>) -> Option<Vec<Vector3<f64>>> {
        let bias = ImuBias::new(Vector3::new(x[1], x[2], x[3]), Vector3::zeros());
        self.pairs
            .iter()
            .map(|p| {
                let (from, to) = (p.t_i + x[0], p.t_j + x[0]);
                let mut pim = Preintegrated::new(self.params, bias);
                pim.integrate_between(samples_over(self.samples, from, to)?, from, to)
                    .ok()?;
                let r_gyro = So3::from_matrix(&pim.deltas().rotation);
                Some(p.r_b.inverse().compose(&r_gyro).log())
            })
            .collect()
    }

    /// Per pair, the residual's Jacobian by central differences.
    fn jacobians(&self, x: &SVector<f64, 4>) -> Option<Vec<SMatrix<f64, 3, 4>>> {
        let mut jacobians = vec![SMatrix::<f64, 3, 4>::zeros(); self.pairs.len()];
        for k in 0..4 {
            let h = if k == 0 { OFFSET_STEP } else { BIAS_STEP };
            let mut up = *x;
            up[k] += h;
            let mut down = *x;
            down[k] -= h;
            let (plus, minus) = (self.residuals(&up)?, self.residuals(&down)?);
            for (j, (p, m)) in jacobians.iter_mut().zip(plus.iter().zip(&minus)) {
                j.set_column(k, &((p - m) / (2.0 * h)));
            }
        }
        Some(jacobians)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_preint::ImuNoise;

    /// A body turning about a varying axis at a varying rate, its angular velocity at `t`.
    fn omega(t: f64) -> Vector3<f64> {
        Vector3::new(
            0.6 * (1.3 * t).sin(),
            0.4 * (0.7 * t + 0.5).cos(),
            0.5 * (2.1 * t).sin(),
        )
    }

    /// Gyro samples at 200 Hz of [`omega`] plus `bias`, and the true body rotations `R_wb` at
    /// `t` by integrating them finely.
    fn record(seconds: f64, bias: Vector3<f64>) -> (Vec<ImuSample>, impl Fn(f64) -> So3) {
        let samples: Vec<ImuSample> = (0..=(seconds * 200.0) as usize)
            .map(|k| {
                let t = k as f64 / 200.0;
                ImuSample::new(t, omega(t) + bias, Vector3::new(0.0, 0.0, 9.81))
            })
            .collect();
        let truth = |t: f64| {
            let steps = (t * 2000.0).round() as usize;
            let dt = t / steps.max(1) as f64;
            (0..steps).fold(So3::identity(), |r, k| {
                r.compose(&So3::exp(&(omega((k as f64 + 0.5) * dt) * dt)))
            })
        };
        (samples, truth)
    }

    fn params() -> PreintegrationParams {
        PreintegrationParams::new(ImuNoise {
            gyro_noise_density: 1.7e-4,
            accel_noise_density: 2.0e-3,
            gyro_random_walk: 1.9e-5,
            accel_random_walk: 3.0e-3,
        })
    }

    /// Keyframes every 0.25 s whose camera stamps are `offset` early on the IMU's clock (the
    /// image stamped `t` taken at IMU time `t + offset`), seen by a camera at `r_bc`.
    fn keyframes(offset: f64, r_bc: &So3, truth: &impl Fn(f64) -> So3) -> Vec<(f64, So3)> {
        (1..36)
            .map(|k| {
                let t = 0.25 * k as f64;
                (t, truth(t + offset).compose(r_bc))
            })
            .collect()
    }

    #[test]
    fn recovers_an_offset_and_the_gyro_bias_from_rotations() {
        let bias = Vector3::new(0.003, -0.002, 0.004);
        let (samples, truth) = record(10.0, bias);
        let r_bc = So3::exp(&Vector3::new(0.1, -1.5, 0.2));
        for offset in [0.015, -0.02, 0.0] {
            let kfs = keyframes(offset, &r_bc, &truth);
            let est = estimate_time_offset(&kfs, &samples, params(), &r_bc, 0.05).unwrap();
            assert!((est.seconds - offset).abs() < 2e-4, "{est:?} vs {offset}");
            assert!((est.gyro_bias - bias).norm() < 2e-4, "{est:?}");
            assert!(est.sigma < MAX_SIGMA);
        }
    }

    /// A body turning at a constant rate about one axis shows no offset: a shift turns every
    /// pair alike, which the bias takes as well. Refused.
    #[test]
    fn a_constant_rotation_rate_is_refused() {
        let rate = Vector3::new(0.0, 0.0, 0.4);
        let samples: Vec<ImuSample> = (0..2000)
            .map(|k| ImuSample::new(k as f64 / 200.0, rate, Vector3::new(0.0, 0.0, 9.81)))
            .collect();
        let kfs: Vec<(f64, So3)> = (1..36)
            .map(|k| {
                let t = 0.25 * k as f64;
                (t, So3::exp(&(rate * (t + 0.01))))
            })
            .collect();
        let est = estimate_time_offset(&kfs, &samples, params(), &So3::identity(), 0.05);
        assert!(est.is_none(), "{est:?}");
    }
}
