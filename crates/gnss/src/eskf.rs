//! The fallback estimator: an error-state Kalman filter (ESKF) that propagates the last good
//! visual-inertial state with the IMU and corrects it with validated GPS positions, giving body
//! poses `T_wb` in the SLAM world with their covariance.
//!
//! **Why a filter and not a fixed-lag smoother.** The fallback runs only while vision is lost,
//! for seconds to minutes, and must give a pose (with covariance) at every IMU or camera instant.
//! A 15-state ESKF costs a 15×15 covariance product per IMU sample (about a microsecond) and a
//! 3×3 inversion per fix, with no solver, no marginalisation and a bounded cost whatever the
//! length of the outage. What a smoother on slam-optim would add — relinearising past states
//! with preintegrated factors — pays off when the linearisation point is poor; here the filter
//! starts from a tracked state whose attitude error is a fraction of a degree, GPS observes the
//! position directly (a linear measurement), and the error state stays small, which is exactly
//! the regime where the ESKF is as accurate as the smoother. For the same reason the mean is
//! propagated with the raw IMU model sample by sample (the covariance needs the per-sample
//! transition anyway) rather than with slam-preint's preintegrated deltas, whose advantage is
//! re-using one integration over many relinearisations. slam-preint's types (samples, noise in
//! Kalibr units, biases, navigation states) are the interface, so a state from the VI back end
//! goes in unchanged.
//!
//! **Error state** `δx = [δθ, δp, δv, δb_g, δb_a]` (rotation first, as in the workspace), with
//! the right perturbation `R = R̂ · Exp(δθ)`, `p = p̂ + δp`, `v = v̂ + δv`, `b = b̂ + δb`.
//! Propagation over `Δt` with `ω = ω_m − b_g`, `a = a_m − b_a` (each reading held until the next
//! sample, as GTSAM does):
//! `R ← R Exp(ω Δt)`, `v ← v + (R a + g) Δt`, `p ← p + v Δt + ½ (R a + g) Δt²`, and
//! `δθ ← Exp(−ωΔt) δθ − Jr(ωΔt) Δt δb_g`, `δv ← δv − R [a]× Δt δθ − R Δt δb_a`,
//! `δp ← δp + Δt δv − ½ R [a]× Δt² δθ − ½ R Δt² δb_a`; the noise densities enter as
//! `σ² Δt` (white noise) and `σ_b² Δt` (bias random walk).
//!
//! **GPS update**: the antenna at lever arm `l` in the body, `z = T_wo · p_o = p + R l`, with
//! `H = [−R [l]×, I, 0, 0, 0]` and the fix covariance rotated into W (plus an isotropic term
//! for the uncertainty of `T_wo`); Joseph-form covariance update.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use slam_optim::lie::{LieGroup, Se3, So3, hat};
use slam_preint::{ImuBias, ImuNoise, ImuSample, NavState};

use crate::error::{Error, Result, check_finite};
use crate::validate::EnuPosition;

/// 15 × 15 error-state covariance, ordered `[δθ, δp, δv, δb_g, δb_a]`.
pub type Covariance15 = SMatrix<f64, 15, 15>;
/// 6 × 6 pose covariance, ordered `[δθ, δp]` (right perturbation of `R`, additive position).
pub type Covariance6 = SMatrix<f64, 6, 6>;

/// Filter settings.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterConfig {
    /// IMU noise densities (Kalibr units).
    pub noise: ImuNoise,
    /// Gravity in W, m/s².
    pub gravity: Vector3<f64>,
    /// GPS antenna in the body frame, m.
    pub lever_arm: Vector3<f64>,
    /// `T_wo`: the ENU frame in the SLAM world.
    pub t_wo: Se3,
    /// Standard deviation added to every GPS position for the uncertainty of `T_wo`, m.
    pub alignment_sigma: f64,
}

impl FilterConfig {
    /// EuRoC's IMU noise, gravity (0, 0, −9.81), antenna at the body origin, 0.1 m alignment σ.
    pub fn new(t_wo: Se3) -> Self {
        Self {
            noise: ImuNoise::euroc(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            lever_arm: Vector3::zeros(),
            t_wo,
            alignment_sigma: 0.1,
        }
    }
}

/// Standard deviations of the starting state, to build its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialSigmas {
    /// Attitude, rad.
    pub attitude: f64,
    /// Position, m.
    pub position: f64,
    /// Velocity, m/s.
    pub velocity: f64,
    /// Gyroscope bias, rad/s.
    pub gyro_bias: f64,
    /// Accelerometer bias, m/s².
    pub accel_bias: f64,
}

impl InitialSigmas {
    /// The diagonal covariance.
    pub fn covariance(&self) -> Covariance15 {
        let mut d = SVector::<f64, 15>::zeros();
        for (block, s) in [
            self.attitude,
            self.position,
            self.velocity,
            self.gyro_bias,
            self.accel_bias,
        ]
        .into_iter()
        .enumerate()
        {
            for k in 0..3 {
                d[3 * block + k] = s * s;
            }
        }
        Covariance15::from_diagonal(&d)
    }
}

impl Default for InitialSigmas {
    /// What a tracked visual-inertial state typically knows: 0.5°, 0.1 m, 0.05 m/s,
    /// 5e-4 rad/s, 0.05 m/s².
    fn default() -> Self {
        Self {
            attitude: 0.5f64.to_radians(),
            position: 0.1,
            velocity: 0.05,
            gyro_bias: 5e-4,
            accel_bias: 0.05,
        }
    }
}

/// A pose with its covariance at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// Time, s.
    pub t: f64,
    /// `T_wb`: the body in the SLAM world.
    pub t_wb: Se3,
    /// `[δθ, δp]` covariance.
    pub covariance: Covariance6,
}

impl PoseEstimate {
    /// The position's standard deviation, m: the root of the trace of its covariance.
    pub fn position_sigma(&self) -> f64 {
        self.covariance.fixed_view::<3, 3>(3, 3).trace().sqrt()
    }
}

/// The error-state Kalman filter (see the module docs).
#[derive(Debug, Clone)]
pub struct FallbackFilter {
    config: FilterConfig,
    t: f64,
    state: NavState,
    bias: ImuBias,
    covariance: Covariance15,
    /// The reading held until the next sample.
    last: Option<ImuSample>,
}

impl FallbackFilter {
    /// Starts from the last good state at time `t`: pose, velocity and biases from the VI back
    /// end, with their covariance (e.g. [`InitialSigmas::covariance`]).
    pub fn new(
        config: FilterConfig,
        t: f64,
        state: NavState,
        bias: ImuBias,
        covariance: Covariance15,
    ) -> Result<Self> {
        check_finite(|| "start time".into(), t)?;
        let finite = state
            .position
            .iter()
            .chain(state.velocity.iter())
            .chain(bias.gyro.iter())
            .chain(bias.accel.iter())
            .chain(covariance.iter())
            .chain(config.t_wo.translation.iter())
            .chain(config.lever_arm.iter())
            .all(|x| x.is_finite());
        if !finite
            || !state
                .rotation
                .quaternion()
                .coords
                .iter()
                .all(|x| x.is_finite())
        {
            return Err(Error::NonFinite {
                what: "fallback start state".into(),
                value: format!("{state:?} {bias:?}"),
            });
        }
        config.noise.validate()?;
        Ok(Self {
            config,
            t,
            state,
            bias,
            covariance: (covariance + covariance.transpose()) * 0.5,
            last: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// Time of the estimate, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The navigation state (`R_wb`, position and velocity in W).
    pub fn state(&self) -> &NavState {
        &self.state
    }

    /// The bias estimate.
    pub fn bias(&self) -> &ImuBias {
        &self.bias
    }

    /// The 15 × 15 error-state covariance.
    pub fn covariance(&self) -> &Covariance15 {
        &self.covariance
    }

    /// The body pose `T_wb` with its `[δθ, δp]` covariance.
    pub fn estimate(&self) -> PoseEstimate {
        PoseEstimate {
            t: self.t,
            t_wb: self.state.pose(),
            covariance: self.covariance.fixed_view::<6, 6>(0, 0).into_owned(),
        }
    }

    /// The camera pose `T_wc = T_wb · T_bc` (with `T_wb = T_wo · T_ob`, i.e. the thesis's
    /// `T_wo · T_oi · T_ic`).
    pub fn t_wc(&self, t_bc: &Se3) -> Se3 {
        self.state.pose().compose(t_bc)
    }

    /// The predicted antenna position in O with its covariance, for the validator's
    /// innovation gate.
    pub fn predicted_enu(&self) -> EnuPosition {
        let (h, z) = self.measurement_model();
        let r_ow = self.config.t_wo.rotation.inverse().matrix();
        let cov_w = h * self.covariance * h.transpose();
        EnuPosition {
            enu: self.config.t_wo.inverse_act(&z),
            covariance: r_ow * cov_w * r_ow.transpose(),
        }
    }

    /// Feeds one IMU sample: integrates the previous reading up to its time, then holds it.
    pub fn propagate(&mut self, sample: &ImuSample) -> Result<()> {
        sample.check_finite(0)?;
        if sample.t < self.t {
            return Err(Error::NonIncreasingTime {
                what: "IMU sample",
                time: sample.t,
                previous: self.t,
            });
        }
        self.advance(sample.t);
        self.last = Some(*sample);
        Ok(())
    }

    /// Integrates the held reading up to time `t` (e.g. a camera or GPS instant) without a new
    /// sample. Before the first sample nothing moves (the state is held); covariance still grows
    /// by the bias random walk only.
    pub fn propagate_to(&mut self, t: f64) -> Result<()> {
        check_finite(|| "propagation time".into(), t)?;
        if t < self.t {
            return Err(Error::NonIncreasingTime {
                what: "propagation",
                time: t,
                previous: self.t,
            });
        }
        self.advance(t);
        Ok(())
    }

    fn advance(&mut self, t: f64) {
        let dt = t - self.t;
        if dt <= 0.0 {
            return;
        }
        if let Some(s) = self.last {
            self.step(&(s.gyro - self.bias.gyro), &(s.accel - self.bias.accel), dt);
        }
        self.t = t;
    }

    /// One propagation step with bias-corrected rate `w` and specific force `a` over `dt`.
    fn step(&mut self, w: &Vector3<f64>, a: &Vector3<f64>, dt: f64) {
        let r = self.state.rotation.matrix();
        let acc = r * a + self.config.gravity;
        let wdt = w * dt;
        let p = self.state.position + self.state.velocity * dt + acc * (0.5 * dt * dt);
        let v = self.state.velocity + acc * dt;
        let rot = self.state.rotation.compose(&So3::exp(&wdt));
        self.state = NavState::new(rot, p, v);

        let mut f = Covariance15::identity();
        let ra = r * hat(a);
        f.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&So3::exp(&-wdt).matrix());
        f.fixed_view_mut::<3, 3>(0, 9)
            .copy_from(&(-So3::jr(&wdt) * dt));
        f.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-ra * (0.5 * dt * dt)));
        f.fixed_view_mut::<3, 3>(3, 6)
            .copy_from(&(Matrix3::identity() * dt));
        f.fixed_view_mut::<3, 3>(3, 12)
            .copy_from(&(-r * (0.5 * dt * dt)));
        f.fixed_view_mut::<3, 3>(6, 0).copy_from(&(-ra * dt));
        f.fixed_view_mut::<3, 3>(6, 12).copy_from(&(-r * dt));

        let n = &self.config.noise;
        let mut q = SVector::<f64, 15>::zeros();
        for k in 0..3 {
            q[k] = n.gyro_noise_density.powi(2) * dt;
            q[3 + k] = n.accel_noise_density.powi(2) * dt.powi(3) / 4.0;
            q[6 + k] = n.accel_noise_density.powi(2) * dt;
            q[9 + k] = n.gyro_random_walk.powi(2) * dt;
            q[12 + k] = n.accel_random_walk.powi(2) * dt;
        }
        let p = f * self.covariance * f.transpose() + Covariance15::from_diagonal(&q);
        self.covariance = (p + p.transpose()) * 0.5;
    }

    /// `H` and the predicted antenna position in W.
    fn measurement_model(&self) -> (SMatrix<f64, 3, 15>, Vector3<f64>) {
        let r = self.state.rotation.matrix();
        let l = &self.config.lever_arm;
        let mut h = SMatrix::<f64, 3, 15>::zeros();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-r * hat(l)));
        h.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        (h, self.state.position + r * l)
    }

    /// Corrects with a validated GPS position in O (`enu`, covariance `cov_enu`, m²) at time
    /// `t` (propagated to first). Returns the squared Mahalanobis distance of the innovation.
    pub fn update_gps(
        &mut self,
        t: f64,
        enu: &Vector3<f64>,
        cov_enu: &Matrix3<f64>,
    ) -> Result<f64> {
        if !(enu.iter().chain(cov_enu.iter()).all(|x| x.is_finite())) {
            return Err(Error::NonFinite {
                what: "GPS position or covariance".into(),
                value: format!("{enu:?}"),
            });
        }
        self.propagate_to(t)?;
        let t_wo = &self.config.t_wo;
        let r_wo = t_wo.rotation.matrix();
        let z = t_wo.act(enu);
        let noise = r_wo * cov_enu * r_wo.transpose()
            + Matrix3::identity() * self.config.alignment_sigma.powi(2);
        let (h, predicted) = self.measurement_model();
        let y = z - predicted;
        let s = h * self.covariance * h.transpose() + noise;
        let s_inv = s
            .try_inverse()
            .ok_or_else(|| Error::Degenerate("GPS innovation covariance is singular".into()))?;
        let k = self.covariance * h.transpose() * s_inv;
        let dx = k * y;
        let i_kh = Covariance15::identity() - k * h;
        let p = i_kh * self.covariance * i_kh.transpose() + k * noise * k.transpose();
        self.covariance = (p + p.transpose()) * 0.5;
        self.inject(&dx);
        Ok(y.dot(&(s_inv * y)))
    }

    /// Applies an error-state correction to the nominal state.
    fn inject(&mut self, dx: &SVector<f64, 15>) {
        let d = |i: usize| Vector3::new(dx[i], dx[i + 1], dx[i + 2]);
        let rotation = self.state.rotation.compose(&So3::exp(&d(0)));
        self.state = NavState::new(
            rotation,
            self.state.position + d(3),
            self.state.velocity + d(6),
        );
        self.bias = ImuBias::new(self.bias.gyro + d(9), self.bias.accel + d(12));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest() -> FallbackFilter {
        FallbackFilter::new(
            FilterConfig::new(Se3::identity()),
            0.0,
            NavState::identity(),
            ImuBias::zero(),
            InitialSigmas::default().covariance(),
        )
        .unwrap()
    }

    fn still(t: f64) -> ImuSample {
        ImuSample::new(t, Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81))
    }

    #[test]
    fn at_rest_stays_and_uncertainty_grows_without_gps() {
        let mut f = at_rest();
        let mut previous = f.covariance()[(3, 3)];
        for k in 0..=2000 {
            f.propagate(&still(k as f64 * 0.005)).unwrap();
            if k % 200 == 0 && k > 0 {
                let p = f.covariance()[(3, 3)];
                assert!(p > previous, "{k}: {p} <= {previous}");
                previous = p;
            }
        }
        assert!(f.state().position.norm() < 1e-9 && (f.time() - 10.0).abs() < 1e-12);
    }

    #[test]
    fn gps_pulls_the_position_and_shrinks_the_covariance() {
        let mut f = at_rest();
        f.propagate(&still(0.0)).unwrap();
        let before = f.covariance()[(3, 3)];
        let chi2 = f
            .update_gps(0.1, &Vector3::new(0.5, 0.0, 0.0), &Matrix3::identity())
            .unwrap();
        assert!(chi2 > 0.0 && f.state().position.x > 0.0 && f.state().position.x < 0.5);
        assert!(f.covariance()[(3, 3)] < before);
        // The prediction for the gate is the state, in O.
        let p = f.predicted_enu();
        assert!((p.enu - f.state().position).norm() < 1e-12);
        assert!(
            f.update_gps(0.2, &Vector3::new(f64::NAN, 0.0, 0.0), &Matrix3::identity())
                .is_err()
        );
        assert!(f.propagate(&still(0.05)).is_err());
        assert!(f.propagate_to(f64::NAN).is_err());
    }

    #[test]
    fn bad_start_is_an_error() {
        let mut s = NavState::identity();
        s.position.x = f64::NAN;
        let r = FallbackFilter::new(
            FilterConfig::new(Se3::identity()),
            0.0,
            s,
            ImuBias::zero(),
            Covariance15::identity(),
        );
        assert!(r.is_err());
    }
}
