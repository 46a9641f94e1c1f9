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
use crate::so3::{Increment, mul_skew, skew_mul};
use crate::types::{ImuBias, ImuSample, NavState};
use multiversion::multiversion;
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

impl BiasJacobians {
    fn zero() -> Self {
        let z = Matrix3::zeros();
        Self {
            rotation_gyro: z,
            position_gyro: z,
            position_accel: z,
            velocity_gyro: z,
            velocity_accel: z,
        }
    }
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

/// The upper 3×3 blocks of the symmetric covariance of `[δφ, δp, δv]`, with the rotation error
/// as the left perturbation `δφ = ΔR̂·δθ` (see `Preintegrated::step`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Blocks9 {
    tt: Matrix3<f64>,
    tp: Matrix3<f64>,
    tv: Matrix3<f64>,
    pp: Matrix3<f64>,
    pv: Matrix3<f64>,
    vv: Matrix3<f64>,
}

/// The bias part of the 15×15 covariance: the cross blocks `cov([δθ, δp, δv], [δbg, δba])` and
/// the (isotropic) bias drift variances.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BiasBlocks {
    /// `[row φ/p/v][column bg/ba]`.
    cross: [[Matrix3<f64>; 2]; 3],
    /// Variance of each gyro and accel bias axis.
    gyro_var: f64,
    accel_var: f64,
}

/// One integrated reading, kept for re-integration.
#[derive(Debug, Clone, Copy)]
struct RawStep {
    gyro: [f64; 3],
    accel: [f64; 3],
    dt: f64,
}

impl RawStep {
    /// Built element by element: copying the two `Vector3`s whole made the compiler assemble
    /// the record on the stack with stores that its 16-byte reloads straddle, a store-forwarding
    /// stall that cost about 8 % of a step.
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
    /// The deltas; `jacobians.rotation_gyro` is held as the left form `ΔR̂·∂δθ/∂bg`.
    deltas: PreintegratedDeltas,
    cov: Blocks9,
    bias_cov: Option<BiasBlocks>,
    /// The raw (uncorrected) samples and their steps, kept for re-integration.
    samples: Vec<RawStep>,
}

impl Preintegrated {
    /// An empty preintegration with the 9×9 covariance (for [`ImuFactor`](crate::ImuFactor)),
    /// correcting samples with `bias`.
    pub fn new(params: PreintegrationParams, bias: ImuBias) -> Self {
        let z = Matrix3::zeros();
        Self {
            params,
            deltas: PreintegratedDeltas {
                bias,
                dt: 0.0,
                rotation: Matrix3::identity(),
                position: Vector3::zeros(),
                velocity: Vector3::zeros(),
                jacobians: BiasJacobians::zero(),
                gravity: params.gravity,
            },
            cov: Blocks9 {
                tt: z,
                tp: z,
                tv: z,
                pp: z,
                pv: z,
                vv: z,
            },
            bias_cov: None,
            samples: Vec::new(),
        }
    }

    /// An empty preintegration that also propagates the bias random walk: the 15×15 covariance
    /// (for [`CombinedImuFactor`](crate::CombinedImuFactor)).
    pub fn new_combined(params: PreintegrationParams, bias: ImuBias) -> Self {
        let mut p = Self::new(params, bias);
        p.bias_cov = Some(BiasBlocks {
            cross: [[Matrix3::zeros(); 2]; 3],
            gyro_var: 0.0,
            accel_var: 0.0,
        });
        p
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
                start: self.deltas.dt,
                end: self.deltas.dt + dt,
            });
        }
        let finite = |v: &Vector3<f64>| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
        if !(finite(gyro) && finite(accel)) {
            return Err(non_finite("IMU reading", (gyro, accel)));
        }
        self.samples.push(RawStep::new(gyro, accel, dt));
        self.step(gyro, accel, dt);
        Ok(())
    }

    /// One step of mean, Jacobian and covariance propagation on checked inputs.
    ///
    /// Internally the rotation error is the *left* perturbation `ΔR = Exp(δφ)·ΔR̂` (in the frame
    /// at i, `δφ = ΔR̂·δθ`), and so is the rotation's gyro-bias Jacobian: the transition matrix is
    /// then the identity on `δφ` and every product with it is a cross product, which halves the
    /// cost of a step. The accessors convert to the right perturbation of the module docs.
    fn step(&mut self, gyro: &Vector3<f64>, accel: &Vector3<f64>, dt: f64) {
        propagate(
            &mut self.deltas,
            &mut self.cov,
            self.bias_cov.as_mut(),
            &self.params.noise,
            gyro,
            accel,
            dt,
        );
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
        &self.deltas.bias
    }

    /// Integrated time Δt in seconds.
    pub fn dt(&self) -> f64 {
        self.deltas.dt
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
        So3::from_matrix(&self.deltas.rotation)
    }

    /// `ΔR` as a matrix.
    pub fn delta_rotation_matrix(&self) -> &Matrix3<f64> {
        &self.deltas.rotation
    }

    /// `Δp` at the linearisation bias.
    pub fn delta_position(&self) -> &Vector3<f64> {
        &self.deltas.position
    }

    /// `Δv` at the linearisation bias.
    pub fn delta_velocity(&self) -> &Vector3<f64> {
        &self.deltas.velocity
    }

    /// The bias Jacobians.
    pub fn bias_jacobians(&self) -> BiasJacobians {
        self.deltas().jacobians
    }

    /// The deltas, their Jacobians, Δt and gravity, without covariance and samples.
    pub fn deltas(&self) -> PreintegratedDeltas {
        let mut d = self.deltas;
        // Stored as a left perturbation (see `step`).
        d.jacobians.rotation_gyro = d.rotation.transpose() * d.jacobians.rotation_gyro;
        d
    }

    /// The covariance of `[δθ, δp, δv]` (with the bias drift folded in when combined).
    pub fn covariance(&self) -> Covariance9 {
        let c = &self.cov;
        // From the stored left perturbation δφ to δθ = ΔRᵀ δφ.
        let rt = self.deltas.rotation.transpose();
        let mut out = Covariance9::zeros();
        let blocks = [
            (0, 0, rt * c.tt * self.deltas.rotation),
            (0, 3, rt * c.tp),
            (0, 6, rt * c.tv),
            (3, 3, c.pp),
            (3, 6, c.pv),
            (6, 6, c.vv),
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
        let rt = self.deltas.rotation.transpose();
        for (row, blocks) in b.cross.iter().enumerate() {
            for (col, block) in blocks.iter().enumerate() {
                let (r, c) = (3 * row, 9 + 3 * col);
                let block = &if row == 0 { rt * block } else { *block };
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
            self.step(&s.gyro.into(), &s.accel.into(), s.dt);
        }
        self.samples = samples;
    }

    /// Re-integrates with `bias` if it moved from the linearisation bias by more than
    /// `max_gyro` (rad/s) or `max_accel` (m/s²) in norm, where the first-order correction would
    /// lose accuracy; returns whether it did.
    pub fn update_bias(&mut self, bias: ImuBias, max_gyro: f64, max_accel: f64) -> bool {
        let moved = (bias.gyro - self.deltas.bias.gyro).norm() > max_gyro
            || (bias.accel - self.deltas.bias.accel).norm() > max_accel;
        if moved {
            self.reintegrate(bias);
        }
        moved
    }
}

/// The body of [`Preintegrated::step`], compiled for the baseline CPU and for AVX2 (selected
/// once at run time): the wider register file removes most of the spills of the 3×3 block
/// arithmetic. An AVX-512 version was 15–20 % slower (the 3×3 blocks do not fill 8 lanes, and
/// the compiler spends the difference on lane permutes). Rust never contracts `a·b + c` into an
/// FMA by itself, so every version rounds the same way and gives bit-identical results.
#[multiversion(targets("x86_64+avx2+fma"))]
fn propagate(
    d: &mut PreintegratedDeltas,
    cov: &mut Blocks9,
    bias_cov: Option<&mut BiasBlocks>,
    noise: &ImuNoise,
    gyro: &Vector3<f64>,
    accel: &Vector3<f64>,
    dt: f64,
) {
    let w = (gyro - d.bias.gyro) * dt;
    let a = accel - d.bias.accel;
    let inc = Increment::new(&w);
    let r = d.rotation;
    let ra = r * a;
    let u = ra * dt;
    let half_dt = 0.5 * dt;
    let dt2_2 = half_dt * dt;
    // K = ΔR·Exp(w)·Jr(w) = ΔR·Jl(w): how gyro noise moves δφ.
    let (r_next, k) = inc.apply(&r);

    // Bias Jacobians, from the values before the step; [u]×·J for the rotated acceleration.
    let j = &mut d.jacobians;
    let u_jrg = skew_mul(&u, &j.rotation_gyro);
    j.position_accel += j.velocity_accel * dt - r * dt2_2;
    j.position_gyro += j.velocity_gyro * dt - u_jrg * half_dt;
    j.velocity_accel -= r * dt;
    j.velocity_gyro -= u_jrg;
    j.rotation_gyro -= k * dt;

    // Mean, with the rotation before the step.
    d.position += d.velocity * dt + ra * dt2_2;
    d.velocity += ra * dt;
    d.rotation = r_next;
    d.dt += dt;

    // Covariance: P ← L P Lᵀ + noise, L = [[I,0,0], [−½dt U, I, dt I], [−U, 0, I]], U = [u]×.
    // X = L P; the new θ-row blocks are X's θ column (L's θ row is [I 0 0]) transposed, as
    // P_θθ [u]× = −([u]× P_θθ)ᵀ for the symmetric P_θθ.
    let c = &*cov;
    let (pvt, ppt) = (c.tv.transpose(), c.tp.transpose());
    let u_tt = skew_mul(&u, &c.tt);
    let u_tp = skew_mul(&u, &c.tp);
    let u_tv = skew_mul(&u, &c.tv);
    let x_vt = pvt - u_tt;
    let x_vv = c.vv - u_tv;
    let x_pt = ppt + pvt * dt - u_tt * half_dt;
    let x_pp = c.pp + c.pv.transpose() * dt - u_tp * half_dt;
    let x_pv = c.pv + c.vv * dt - u_tv * half_dt;
    // X·Lᵀ: the θ columns of X times −Uᵀ = U.
    let pt_u = mul_skew(&x_pt, &u);
    let mut next = Blocks9 {
        tt: c.tt,
        tp: x_pt.transpose(),
        tv: x_vt.transpose(),
        pp: x_pp + x_pv * dt + pt_u * half_dt,
        pv: x_pv + pt_u,
        vv: x_vv + mul_skew(&x_vt, &u),
    };

    let n = noise;
    // Variances of the noise on one step's rotation and velocity increments, `σ²/dt · dt²`
    // (white noise of density σ held over dt), written without a division.
    let mut gyro_step_var = n.gyro_noise_density.powi(2) * dt;
    let mut accel_step_var = n.accel_noise_density.powi(2) * dt;
    if let Some(b) = bias_cov {
        // The bias error enters like the white noise, through G = −[K dt; ½ΔR dt²; ΔR dt]:
        // P_xx += L C Gᵀ + G Cᵀ Lᵀ + G P_bb Gᵀ, C ← L C + G P_bb.
        let [[c_tg, c_ta], [c_pg, c_pa], [c_vg, c_va]] = b.cross;
        let lc = |ct: Matrix3<f64>, cp: Matrix3<f64>, cv: Matrix3<f64>| {
            let uc = skew_mul(&u, &ct);
            [ct, cp + cv * dt - uc * half_dt, cv - uc]
        };
        let lg = lc(c_tg, c_pg, c_vg);
        let la = lc(c_ta, c_pa, c_va);
        let (kt, rt) = (k.transpose(), r.transpose());
        // L C Gᵀ, column blocks θ (from bg) and p, v (from ba).
        let kt_dt = kt * -dt;
        let cg_k = [lg[0] * kt_dt, lg[1] * kt_dt, lg[2] * kt_dt];
        let ca_r = [la[0] * rt, la[1] * rt, la[2] * rt];
        let lcg = [
            [cg_k[0], ca_r[0] * -dt2_2, ca_r[0] * -dt],
            [cg_k[1], ca_r[1] * -dt2_2, ca_r[1] * -dt],
            [cg_k[2], ca_r[2] * -dt2_2, ca_r[2] * -dt],
        ];
        next.tt += lcg[0][0] + lcg[0][0].transpose();
        next.tp += lcg[0][1] + lcg[1][0].transpose();
        next.tv += lcg[0][2] + lcg[2][0].transpose();
        next.pp += lcg[1][1] + lcg[1][1].transpose();
        next.pv += lcg[1][2] + lcg[2][1].transpose();
        next.vv += lcg[2][2] + lcg[2][2].transpose();
        // G P_bb Gᵀ has the form of the white noise: fold it into the variances.
        gyro_step_var += b.gyro_var * dt * dt;
        accel_step_var += b.accel_var * dt * dt;
        let (sg, sa) = (b.gyro_var, b.accel_var);
        b.cross = [
            [lg[0] - k * (dt * sg), la[0]],
            [lg[1], la[1] - r * (dt2_2 * sa)],
            [lg[2], la[2] - r * (dt * sa)],
        ];
        b.gyro_var += n.gyro_random_walk.powi(2) * dt;
        b.accel_var += n.accel_random_walk.powi(2) * dt;
    }
    // White noise through [K dt; 0; 0] (gyro) and [0; ½ΔR dt²; ΔR dt] (accel, ΔR ΔRᵀ = I).
    next.tt += inc.rotated_jr_jrt(&(r * w)) * gyro_step_var;
    let i = Matrix3::identity();
    next.pp += i * (accel_step_var * (0.25 * dt * dt));
    next.pv += i * (accel_step_var * half_dt);
    next.vv += i * accel_step_var;
    *cov = next;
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
