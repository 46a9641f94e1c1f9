//! Preintegrated IMU measurements (Forster et al., "On-Manifold Preintegration", TRO 2017).
//!
//! # Integration semantics
//!
//! [`Preintegrated::integrate`] takes one bias-uncorrected sample (gyro ω̃, accel ã) held
//! constant over `dt`, and, with `ω = ω̃ − b̂g`, `a = ã − b̂a` and the rotation *before* the step,
//!
//! ```text
//! Δp ← Δp + Δv·dt + ½·ΔR·a·dt²     Δv ← Δv + ΔR·a·dt     ΔR ← ΔR·Exp(ω·dt)
//! ```
//!
//! exactly as GTSAM's `ManifoldPreintegration` (`PreintegratedImuMeasurementsManifold`, the
//! Forster scheme; GTSAM's pip wheel defaults to its tangent-space variant instead). Which sample
//! value goes with which `dt` is the caller's choice; [`Preintegrated::integrate_between`] makes
//! it the ORB-SLAM3 way (mean of the linearly interpolated readings at both ends of each piece).
//!
//! # Coordinates of the covariance and the Jacobians
//!
//! The error state is ordered `[δθ, δp, δv]` (rotation first, then position and velocity as in
//! GTSAM's `NavState`): `ΔR = ΔR̂·Exp(δθ)`, `Δp = Δp̂ + δp`, `Δv = Δv̂ + δv`, all in the body
//! frame at the start of the interval (Forster's coordinates). GTSAM states its covariance in
//! `NavState` coordinates, `Δp = Δp̂ + ΔR̂·δp`; the two are related by
//! `blockdiag(I, ΔR̂ᵀ, ΔR̂ᵀ)`. Noise is discretised as `density² / dt` (Forster, eq. 50).
//!
//! The 15×15 variant (GTSAM's `PreintegratedCombinedMeasurements`) appends the bias drift over
//! the interval, `[δbg, δba] = b_j − b_i`, and carries the correlation of the preintegrated
//! deltas with it (GTSAM's bias block is `b_i − b_j`, so its cross terms have the opposite sign).

use crate::error::{Error, Result, non_finite};
use crate::noise::ImuNoise;
use crate::step::{Backend, BiasState, Reading, State};
use crate::types::{ImuBias, ImuSample, NavState};
use nalgebra::{Matrix3, SMatrix, Vector3};
use slam_optim::lie::{LieGroup, So3};

/// The 9×9 covariance of `[δθ, δp, δv]`.
pub type Covariance9 = SMatrix<f64, 9, 9>;
/// The 15×15 covariance of `[δθ, δp, δv, δbg, δba]`.
pub type Covariance15 = SMatrix<f64, 15, 15>;

/// Noise and gravity of a preintegration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PreintegrationParams {
    /// The IMU's noise.
    pub noise: ImuNoise,
    /// Gravity in the world frame, m/s².
    pub gravity: Vector3<f64>,
}

impl PreintegrationParams {
    /// The workspace's default gravity `(0, 0, −9.81)`.
    pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

    /// `noise` with the default gravity.
    pub fn new(noise: ImuNoise) -> Self {
        Self {
            noise,
            gravity: Self::GRAVITY,
        }
    }

    /// The same with another gravity vector.
    pub fn with_gravity(self, gravity: Vector3<f64>) -> Self {
        Self { gravity, ..self }
    }
}

/// First-order Jacobians of the preintegrated deltas with respect to the bias, at the
/// linearisation bias (Forster, eq. 44 ff.).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BiasJacobians {
    /// `∂δθ/∂bg` (`ΔR(b) ≈ ΔR(b̂)·Exp(J·δbg)`).
    pub rotation_gyro: Matrix3<f64>,
    /// `∂Δp/∂bg`.
    pub position_gyro: Matrix3<f64>,
    /// `∂Δp/∂ba`.
    pub position_accel: Matrix3<f64>,
    /// `∂Δv/∂bg`.
    pub velocity_gyro: Matrix3<f64>,
    /// `∂Δv/∂ba`.
    pub velocity_accel: Matrix3<f64>,
}

/// The preintegrated motion between two times, corrected to some bias.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delta {
    /// `ΔR_ij`.
    pub rotation: So3,
    /// `Δp_ij` in the body frame at i.
    pub position: Vector3<f64>,
    /// `Δv_ij` in the body frame at i.
    pub velocity: Vector3<f64>,
}

/// What an IMU factor needs of a preintegration: the deltas at the linearisation bias, their bias
/// Jacobians, `Δt` and gravity (no covariance, no stored samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreintegratedDeltas {
    /// Bias the samples were corrected with, `b̂`.
    pub bias: ImuBias,
    /// Total integrated time Δt, s.
    pub dt: f64,
    /// `ΔR` as a matrix (the hot path multiplies matrices).
    pub rotation: Matrix3<f64>,
    /// `Δp`.
    pub position: Vector3<f64>,
    /// `Δv`.
    pub velocity: Vector3<f64>,
    /// Bias Jacobians.
    pub jacobians: BiasJacobians,
    /// Gravity in W.
    pub gravity: Vector3<f64>,
}

impl PreintegratedDeltas {
    /// The deltas corrected to `bias` to first order (Forster, eq. 44):
    /// `ΔR·Exp(J_Rg δbg)`, `Δv + J_vg δbg + J_va δba`, `Δp + J_pg δbg + J_pa δba`.
    pub fn corrected(&self, bias: &ImuBias) -> Delta {
        let dbg = bias.gyro - self.bias.gyro;
        let dba = bias.accel - self.bias.accel;
        let j = &self.jacobians;
        Delta {
            rotation: So3::from_matrix(&self.rotation).plus(&(j.rotation_gyro * dbg)),
            position: self.position + j.position_gyro * dbg + j.position_accel * dba,
            velocity: self.velocity + j.velocity_gyro * dbg + j.velocity_accel * dba,
        }
    }

    /// The state at the end of the interval from the state at its start and a bias:
    /// `R_j = R_i ΔR`, `v_j = v_i + g Δt + R_i Δv`, `p_j = p_i + v_i Δt + ½ g Δt² + R_i Δp`.
    pub fn predict(&self, state_i: &NavState, bias: &ImuBias) -> NavState {
        let d = self.corrected(bias);
        let r = &state_i.rotation;
        let dt = self.dt;
        NavState {
            rotation: r.compose(&d.rotation),
            position: state_i.position
                + state_i.velocity * dt
                + self.gravity * (0.5 * dt * dt)
                + r.act(&d.position),
            velocity: state_i.velocity + self.gravity * dt + r.act(&d.velocity),
        }
    }
}

/// One integrated reading, kept for re-integration.
#[derive(Debug, Clone, Copy)]
struct RawStep {
    gyro: [f64; 3],
    accel: [f64; 3],
    dt: f64,
}

impl RawStep {
    /// Kept for `reintegrate` only: the step reads the caller's readings, not this copy (see
    /// `step::Reading`).
    #[inline(always)]
    fn new(gyro: &Vector3<f64>, accel: &Vector3<f64>, dt: f64) -> Self {
        Self {
            gyro: [gyro.x, gyro.y, gyro.z],
            accel: [accel.x, accel.y, accel.z],
            dt,
        }
    }
}

/// Preintegrated IMU measurements with covariance and bias Jacobians; see the module docs for
/// the integration rule and the coordinates.
#[derive(Debug, Clone)]
pub struct Preintegrated {
    params: PreintegrationParams,
    /// The linearisation bias `b̂`.
    bias: ImuBias,
    dt: f64,
    /// Deltas, Jacobians and covariance in the step's layout and coordinates (see the `step` module).
    state: State,
    bias_cov: Option<BiasState>,
    /// The raw (uncorrected) samples and their steps, kept for re-integration.
    samples: Vec<RawStep>,
    backend: Backend,
}

impl Preintegrated {
    /// An empty preintegration with the 9×9 covariance (for [`ImuFactor`](crate::ImuFactor)),
    /// correcting samples with `bias`.
    pub fn new(params: PreintegrationParams, bias: ImuBias) -> Self {
        Self {
            params,
            bias,
            dt: 0.0,
            state: State::START,
            bias_cov: None,
            samples: Vec::new(),
            backend: Backend::best(),
        }
    }

    /// An empty preintegration that also propagates the bias random walk: the 15×15 covariance
    /// (for [`CombinedImuFactor`](crate::CombinedImuFactor)).
    pub fn new_combined(params: PreintegrationParams, bias: ImuBias) -> Self {
        Self {
            bias_cov: Some(BiasState::START),
            ..Self::new(params, bias)
        }
    }

    /// Integrates one raw sample held over `dt` seconds (the sample's own `t` is not used).
    /// Errors for a non-positive or non-finite `dt` and for non-finite readings; the state is
    /// then unchanged.
    pub fn integrate(&mut self, sample: &ImuSample, dt: f64) -> Result<()> {
        self.integrate_raw(&sample.gyro, &sample.accel, dt)
    }

    /// [`integrate`](Self::integrate) from the two readings.
    pub fn integrate_raw(
        &mut self,
        gyro: &Vector3<f64>,
        accel: &Vector3<f64>,
        dt: f64,
    ) -> Result<()> {
        if !dt.is_finite() {
            return Err(non_finite("integration step dt", dt));
        }
        if dt <= 0.0 {
            return Err(Error::EmptyInterval {
                start: self.dt,
                end: self.dt + dt,
            });
        }
        let finite = |v: &Vector3<f64>| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
        if !(finite(gyro) && finite(accel)) {
            return Err(non_finite("IMU reading", (gyro, accel)));
        }
        self.samples.push(RawStep::new(gyro, accel, dt));
        self.step(gyro.as_ref(), accel.as_ref(), dt);
        Ok(())
    }

    /// One step of mean, Jacobian and covariance propagation on a checked reading.
    fn step(&mut self, gyro: &[f64; 3], accel: &[f64; 3], dt: f64) {
        let reading = Reading {
            gyro,
            accel,
            dt,
            bias: &self.bias,
        };
        self.backend.propagate(
            &mut self.state,
            self.bias_cov.as_mut(),
            &self.params.noise,
            &reading,
        );
        self.dt += dt;
    }

    /// Integrates a time-ordered sample stream over `[t_start, t_end]` the way ORB-SLAM3 does:
    /// the readings are linear between samples (held constant before the first and after the
    /// last); each piece between consecutive breakpoints (the two ends and every sample time
    /// strictly inside) is integrated with the mean of the readings at its two ends.
    ///
    /// Errors: `t_end ≤ t_start`, no samples, non-finite values, non-increasing timestamps.
    pub fn integrate_between(
        &mut self,
        samples: &[ImuSample],
        t_start: f64,
        t_end: f64,
    ) -> Result<()> {
        for (what, t) in [("interval start", t_start), ("interval end", t_end)] {
            if !t.is_finite() {
                return Err(non_finite(what, t));
            }
        }
        if t_end <= t_start {
            return Err(Error::EmptyInterval {
                start: t_start,
                end: t_end,
            });
        }
        if samples.is_empty() {
            return Err(Error::NoSamples {
                start: t_start,
                end: t_end,
            });
        }
        check_stream(samples)?;
        // Index of the last sample at or before t_start (0 if none).
        let first = samples
            .partition_point(|s| s.t <= t_start)
            .saturating_sub(1);
        let mut t0 = t_start;
        let mut v0 = interpolate(samples, first, t_start);
        let mut k = first;
        loop {
            // Next breakpoint: the next sample strictly after t0 and before t_end, or t_end.
            while k < samples.len() && samples[k].t <= t0 {
                k += 1;
            }
            let (t1, v1) = if k < samples.len() && samples[k].t < t_end {
                (samples[k].t, (samples[k].gyro, samples[k].accel))
            } else {
                (t_end, interpolate(samples, k.saturating_sub(1), t_end))
            };
            let gyro = (v0.0 + v1.0) * 0.5;
            let accel = (v0.1 + v1.1) * 0.5;
            self.integrate_raw(&gyro, &accel, t1 - t0)?;
            if t1 >= t_end {
                return Ok(());
            }
            (t0, v0) = (t1, v1);
        }
    }

    /// The noise and gravity.
    pub fn params(&self) -> &PreintegrationParams {
        &self.params
    }

    /// The bias the samples are corrected with (the linearisation point `b̂`).
    pub fn bias(&self) -> &ImuBias {
        &self.bias
    }

    /// Integrated time Δt in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Number of integrated steps.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether nothing was integrated yet.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// `ΔR` at the linearisation bias.
    pub fn delta_rotation(&self) -> So3 {
        So3::from_matrix(&self.delta_rotation_matrix())
    }

    /// `ΔR` as a matrix.
    pub fn delta_rotation_matrix(&self) -> Matrix3<f64> {
        self.state.rotation.matrix()
    }

    /// `Δp` at the linearisation bias.
    pub fn delta_position(&self) -> Vector3<f64> {
        self.state.position.vector()
    }

    /// `Δv` at the linearisation bias.
    pub fn delta_velocity(&self) -> Vector3<f64> {
        self.state.velocity.vector()
    }

    /// The bias Jacobians.
    pub fn bias_jacobians(&self) -> BiasJacobians {
        let st = &self.state;
        BiasJacobians {
            // Stored as a left perturbation (see the `step` module).
            rotation_gyro: self.delta_rotation_matrix().transpose() * st.rotation_gyro.matrix(),
            position_gyro: st.position_gyro.matrix(),
            position_accel: st.position_accel.matrix(),
            velocity_gyro: st.velocity_gyro.matrix(),
            velocity_accel: st.velocity_accel.matrix(),
        }
    }

    /// The deltas, their Jacobians, Δt and gravity, without covariance and samples.
    pub fn deltas(&self) -> PreintegratedDeltas {
        PreintegratedDeltas {
            bias: self.bias,
            dt: self.dt,
            rotation: self.delta_rotation_matrix(),
            position: self.delta_position(),
            velocity: self.delta_velocity(),
            jacobians: self.bias_jacobians(),
            gravity: self.params.gravity,
        }
    }

    /// The covariance of `[δθ, δp, δv]` (with the bias drift folded in when combined).
    pub fn covariance(&self) -> Covariance9 {
        let c = self.state.cov.map(|row| row.map(|b| b.matrix()));
        // From the stored left perturbation δφ to δθ = ΔRᵀ δφ.
        let r = self.delta_rotation_matrix();
        let rt = r.transpose();
        let mut out = Covariance9::zeros();
        let blocks = [
            (0, 0, rt * c[0][0] * r),
            (0, 3, rt * c[0][1]),
            (0, 6, rt * c[0][2]),
            (3, 3, c[1][1]),
            (3, 6, c[1][2]),
            (6, 6, c[2][2]),
        ];
        for (r, col, b) in blocks {
            out.fixed_view_mut::<3, 3>(r, col).copy_from(&b);
            out.fixed_view_mut::<3, 3>(col, r).copy_from(&b.transpose());
        }
        // The diagonal blocks were written twice, once transposed: restore their symmetry.
        for k in [0, 3, 6] {
            let b = out.fixed_view::<3, 3>(k, k).into_owned();
            out.fixed_view_mut::<3, 3>(k, k)
                .copy_from(&((b + b.transpose()) * 0.5));
        }
        out
    }

    /// The 15×15 covariance of `[δθ, δp, δv, δbg, δba]`, if made with
    /// [`new_combined`](Self::new_combined).
    pub fn combined_covariance(&self) -> Option<Covariance15> {
        let b = self.bias_cov.as_ref()?;
        let mut out = Covariance15::zeros();
        out.fixed_view_mut::<9, 9>(0, 0)
            .copy_from(&self.covariance());
        let rt = self.delta_rotation_matrix().transpose();
        for (row, blocks) in b.cross.iter().enumerate() {
            for (col, block) in blocks.iter().enumerate() {
                let (r, c) = (3 * row, 9 + 3 * col);
                let block = &if row == 0 {
                    rt * block.matrix()
                } else {
                    block.matrix()
                };
                out.fixed_view_mut::<3, 3>(r, c).copy_from(block);
                out.fixed_view_mut::<3, 3>(c, r)
                    .copy_from(&block.transpose());
            }
        }
        for k in 0..3 {
            out[(9 + k, 9 + k)] = b.gyro_var;
            out[(12 + k, 12 + k)] = b.accel_var;
        }
        Some(out)
    }

    /// The deltas corrected to `bias` to first order; see [`PreintegratedDeltas::corrected`].
    pub fn corrected(&self, bias: &ImuBias) -> Delta {
        self.deltas().corrected(bias)
    }

    /// The state at the end of the interval; see [`PreintegratedDeltas::predict`].
    pub fn predict(&self, state_i: &NavState, bias: &ImuBias) -> NavState {
        self.deltas().predict(state_i, bias)
    }

    /// Integrates the stored samples again, corrected with `bias` (exact where
    /// [`corrected`](Self::corrected) is first order). Covariance and Jacobians are recomputed.
    pub fn reintegrate(&mut self, bias: ImuBias) {
        let samples = std::mem::take(&mut self.samples);
        let combined = self.bias_cov.is_some();
        *self = if combined {
            Self::new_combined(self.params, bias)
        } else {
            Self::new(self.params, bias)
        };
        for s in &samples {
            self.step(&s.gyro, &s.accel, s.dt);
        }
        self.samples = samples;
    }

    /// Re-integrates with `bias` if it moved from the linearisation bias by more than
    /// `max_gyro` (rad/s) or `max_accel` (m/s²) in norm, where the first-order correction would
    /// lose accuracy; returns whether it did.
    pub fn update_bias(&mut self, bias: ImuBias, max_gyro: f64, max_accel: f64) -> bool {
        let moved = (bias.gyro - self.bias.gyro).norm() > max_gyro
            || (bias.accel - self.bias.accel).norm() > max_accel;
        if moved {
            self.reintegrate(bias);
        }
        moved
    }
}

/// Errors for non-finite samples and non-increasing timestamps.
fn check_stream(samples: &[ImuSample]) -> Result<()> {
    for (i, s) in samples.iter().enumerate() {
        s.check_finite(i)?;
        if i > 0 && s.t <= samples[i - 1].t {
            return Err(Error::NonIncreasingTimestamp {
                index: i,
                time: s.t,
                previous: samples[i - 1].t,
            });
        }
    }
    Ok(())
}

/// The (gyro, accel) reading at `t`, linear between sample `k` and `k + 1`, constant outside the
/// samples.
fn interpolate(samples: &[ImuSample], k: usize, t: f64) -> (Vector3<f64>, Vector3<f64>) {
    let a = &samples[k];
    match samples.get(k + 1) {
        Some(b) if t > a.t => {
            let s = ((t - a.t) / (b.t - a.t)).min(1.0);
            (a.gyro.lerp(&b.gyro, s), a.accel.lerp(&b.accel, s))
        }
        _ => (a.gyro, a.accel),
    }
}
