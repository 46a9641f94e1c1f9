//! IMU factors for slam-optim: the preintegrated IMU factor, its combined 15-dimensional variant
//! and the bias random walk.
//!
//! Variables: poses are [`Se3`] `T_wb` (slam-optim's right perturbation `T·Exp(δ)`, GTSAM's
//! `Pose3` expmap retraction; to first order it is `R·Exp(δθ)`, `p + R·δp`, so the Jacobians
//! below hold for the SO(3)×R³ retraction too), velocities are world-frame `Vector3` (additive,
//! as GTSAM's), biases are [`ImuBias`] (additive, `[bg, ba]`).
//!
//! The residual is Forster's (TRO 2017, eq. 45), ordered `[r_θ, r_p, r_v]` like the covariance:
//!
//! ```text
//! r_θ = Log(ΔR(b)ᵀ · R_iᵀ R_j)
//! r_p = R_iᵀ (p_j − p_i − v_i Δt − ½ g Δt²) − Δp(b)
//! r_v = R_iᵀ (v_j − v_i − g Δt) − Δv(b)
//! ```
//!
//! with the deltas corrected to the bias variable `b = b_i` to first order. Its squared norm
//! weighted by the preintegration covariance equals GTSAM's `ImuFactor` error to first order
//! (GTSAM states the same error in the frame of `j`).

use crate::error::{Error, Result};
use crate::preintegrated::{Preintegrated, PreintegratedDeltas};
use crate::so3::exp_and_right_jacobian;
use crate::types::ImuBias;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector6};
use slam_optim::lie::{LieGroup, Se3, So3, hat};
use slam_optim::{
    EvalError, EvalResult, Factor, JacobianOut, Key, SqrtInformation, VariableId, Vars,
};

type Vector9 = SVector<f64, 9>;

/// Jacobians of the 9-dimensional residual, one block per variable.
struct ResidualJacobians {
    pose_i: SMatrix<f64, 9, 6>,
    vel_i: SMatrix<f64, 9, 3>,
    pose_j: SMatrix<f64, 9, 6>,
    vel_j: SMatrix<f64, 9, 3>,
    bias_i: SMatrix<f64, 9, 6>,
}

impl ResidualJacobians {
    /// The blocks side by side, in the order of the keys `(t_wb_i, vel_i, t_wb_j, vel_j,
    /// bias_i)`.
    fn stacked(&self) -> SMatrix<f64, 9, 24> {
        let mut j = SMatrix::<f64, 9, 24>::zeros();
        j.fixed_view_mut::<9, 6>(0, 0).copy_from(&self.pose_i);
        j.fixed_view_mut::<9, 3>(0, 6).copy_from(&self.vel_i);
        j.fixed_view_mut::<9, 6>(0, 9).copy_from(&self.pose_j);
        j.fixed_view_mut::<9, 3>(0, 15).copy_from(&self.vel_j);
        j.fixed_view_mut::<9, 6>(0, 18).copy_from(&self.bias_i);
        j
    }
}

/// The variables of the 9-dim residual between the states `i` and `j`, in the order
/// [`residual`] reads them and [`ResidualJacobians::stacked`] lays out their blocks.
fn residual_keys(i: &InertialStateKeys, j: &InertialStateKeys) -> [VariableId; 5] {
    [
        i.t_wb.id(),
        i.velocity.id(),
        j.t_wb.id(),
        j.velocity.id(),
        i.bias.id(),
    ]
}

/// The unwhitened residual (module docs) and, if asked, its Jacobians.
fn residual(
    d: &PreintegratedDeltas,
    vars: &Vars<'_>,
    with_jacobians: bool,
) -> std::result::Result<(Vector9, Option<ResidualJacobians>), EvalError> {
    let xi = vars.get::<Se3>(0)?;
    let vi = vars.get::<Vector3<f64>>(1)?;
    let xj = vars.get::<Se3>(2)?;
    let vj = vars.get::<Vector3<f64>>(3)?;
    let b = vars.get::<ImuBias>(4)?;
    let j = &d.jacobians;
    let dbg = b.gyro - d.bias.gyro;
    let dba = b.accel - d.bias.accel;
    let x = j.rotation_gyro * dbg;
    let (exp_x, jr_x) = exp_and_right_jacobian(&x);
    let ri = xi.rotation.matrix();
    let rj = xj.rotation.matrix();
    let rit = ri.transpose();
    let rel = rit * rj;
    let err_rot = (d.rotation * exp_x).transpose() * rel;
    let r_theta = So3::from_matrix(&err_rot).log();
    let (g, dt) = (d.gravity, d.dt);
    let rp_i = rit * (xj.translation - xi.translation - vi * dt - g * (0.5 * dt * dt));
    let rv_i = rit * (vj - vi - g * dt);
    let r_p = rp_i - (d.position + j.position_gyro * dbg + j.position_accel * dba);
    let r_v = rv_i - (d.velocity + j.velocity_gyro * dbg + j.velocity_accel * dba);
    let mut r = Vector9::zeros();
    r.fixed_rows_mut::<3>(0).copy_from(&r_theta);
    r.fixed_rows_mut::<3>(3).copy_from(&r_p);
    r.fixed_rows_mut::<3>(6).copy_from(&r_v);
    if !with_jacobians {
        return Ok((r, None));
    }
    let jr_inv = So3::jr_inv(&r_theta);
    let i3 = Matrix3::identity();
    let mut pose_i = SMatrix::<f64, 9, 6>::zeros();
    pose_i
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-jr_inv * rel.transpose()));
    pose_i.fixed_view_mut::<3, 3>(3, 0).copy_from(&hat(&rp_i));
    pose_i.fixed_view_mut::<3, 3>(6, 0).copy_from(&hat(&rv_i));
    pose_i.fixed_view_mut::<3, 3>(3, 3).copy_from(&-i3);
    let mut vel_i = SMatrix::<f64, 9, 3>::zeros();
    vel_i.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-rit * dt));
    vel_i.fixed_view_mut::<3, 3>(6, 0).copy_from(&-rit);
    let mut pose_j = SMatrix::<f64, 9, 6>::zeros();
    pose_j.fixed_view_mut::<3, 3>(0, 0).copy_from(&jr_inv);
    pose_j.fixed_view_mut::<3, 3>(3, 3).copy_from(&rel);
    let mut vel_j = SMatrix::<f64, 9, 3>::zeros();
    vel_j.fixed_view_mut::<3, 3>(6, 0).copy_from(&rit);
    let mut bias_i = SMatrix::<f64, 9, 6>::zeros();
    bias_i
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-jr_inv * err_rot.transpose() * jr_x * j.rotation_gyro));
    for (row, col, block) in [
        (3, 0, &j.position_gyro),
        (3, 3, &j.position_accel),
        (6, 0, &j.velocity_gyro),
        (6, 3, &j.velocity_accel),
    ] {
        bias_i.fixed_view_mut::<3, 3>(row, col).copy_from(&-block);
    }
    Ok((
        r,
        Some(ResidualJacobians {
            pose_i,
            vel_i,
            pose_j,
            vel_j,
            bias_i,
        }),
    ))
}

/// The drift `b_j − b_i` between the bias variables at `vars` positions `i` and `j`.
fn bias_drift(vars: &Vars<'_>, i: usize, j: usize) -> std::result::Result<Vector6<f64>, EvalError> {
    let b_i = vars.get::<ImuBias>(i)?;
    Ok(vars.get::<ImuBias>(j)?.to_vector() - b_i.to_vector())
}

/// The noise model of a covariance: `R` with `Rᵀ R = Σ⁻¹`.
fn sqrt_information<const N: usize>(
    cov: &SMatrix<f64, N, N>,
    what: &'static str,
) -> Result<SqrtInformation<N>> {
    let info = cov
        .cholesky()
        .ok_or(Error::NotPositiveDefinite { what })?
        .inverse();
    let info = (info + info.transpose()) * 0.5;
    SqrtInformation::from_information(&info, what).map_err(|_| Error::NotPositiveDefinite { what })
}

/// The variables of one inertial state in a factor graph: the body pose `T_wb`, the world-frame
/// velocity and the IMU bias (GTSAM's `X(i)`, `V(i)`, `B(i)`; an ORB-SLAM3 keyframe's vertices).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialStateKeys {
    /// The body pose `T_wb`.
    pub t_wb: Key<Se3>,
    /// The velocity of the body in W.
    pub velocity: Key<Vector3<f64>>,
    /// The IMU bias.
    pub bias: Key<ImuBias>,
}

/// The preintegrated IMU factor between the states `i` and `j` on `(t_wb_i, vel_i, t_wb_j,
/// vel_j, bias_i)` with the 9-dim residual of the module docs, weighted by the preintegration's
/// 9×9 covariance (GTSAM's `ImuFactor`). The bias at `j` is not constrained: a
/// [`BiasRandomWalkFactor`] links it to `bias_i`.
#[derive(Debug, Clone)]
pub struct ImuFactor {
    keys: [VariableId; 5],
    deltas: PreintegratedDeltas,
    sqrt_info: SqrtInformation<9>,
}

impl ImuFactor {
    /// A factor from a preintegration between the two states. Errors if its covariance is not
    /// positive definite (nothing integrated, or zero noise).
    pub fn new(
        i: &InertialStateKeys,
        j: &InertialStateKeys,
        preintegrated: &Preintegrated,
    ) -> Result<Self> {
        Ok(Self {
            keys: residual_keys(i, j),
            deltas: preintegrated.deltas(),
            sqrt_info: sqrt_information(&preintegrated.covariance(), "IMU preintegration")?,
        })
    }

    /// The preintegrated deltas the factor measures.
    pub fn deltas(&self) -> &PreintegratedDeltas {
        &self.deltas
    }
}

impl Factor for ImuFactor {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        9
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let (r, jac) = residual(&self.deltas, vars, jacobian.is_some())?;
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let (Some(mut out), Some(j)) = (jacobian, jac) {
            let whitened = self.sqrt_info.matrix() * j.stacked();
            out.fixed_view_mut::<9, 24>(0, 0).copy_from(&whitened);
        }
        Ok(())
    }
}

/// GTSAM's `CombinedImuFactor`: the IMU residual and the bias drift `b_j − b_i` in one
/// 15-dim residual on `(t_wb_i, vel_i, t_wb_j, vel_j, bias_i, bias_j)`, weighted by the
/// preintegration's 15×15 covariance (made with [`Preintegrated::new_combined`]).
#[derive(Debug, Clone)]
pub struct CombinedImuFactor {
    keys: [VariableId; 6],
    deltas: PreintegratedDeltas,
    sqrt_info: SqrtInformation<15>,
}

impl CombinedImuFactor {
    /// A factor from a combined preintegration between the two states. Errors if it was not
    /// made with [`Preintegrated::new_combined`] or its covariance is not positive definite.
    pub fn new(
        i: &InertialStateKeys,
        j: &InertialStateKeys,
        preintegrated: &Preintegrated,
    ) -> Result<Self> {
        let what = "combined IMU preintegration";
        let cov = preintegrated
            .combined_covariance()
            .ok_or(Error::NotPositiveDefinite { what })?;
        let [t_wb_i, vel_i, t_wb_j, vel_j, bias_i] = residual_keys(i, j);
        Ok(Self {
            keys: [t_wb_i, vel_i, t_wb_j, vel_j, bias_i, j.bias.id()],
            deltas: preintegrated.deltas(),
            sqrt_info: sqrt_information(&cov, what)?,
        })
    }
}

impl Factor for CombinedImuFactor {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        15
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let mut r = SVector::<f64, 15>::zeros();
        let (r9, jac) = residual(&self.deltas, vars, jacobian.is_some())?;
        r.fixed_rows_mut::<9>(0).copy_from(&r9);
        r.fixed_rows_mut::<6>(9).copy_from(&bias_drift(vars, 4, 5)?);
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let (Some(mut out), Some(j)) = (jacobian, jac) {
            let mut full = SMatrix::<f64, 15, 30>::zeros();
            full.fixed_view_mut::<9, 24>(0, 0).copy_from(&j.stacked());
            full.fixed_view_mut::<6, 6>(9, 18)
                .copy_from(&-SMatrix::<f64, 6, 6>::identity());
            full.fixed_view_mut::<6, 6>(9, 24)
                .copy_from(&SMatrix::<f64, 6, 6>::identity());
            out.fixed_view_mut::<15, 30>(0, 0)
                .copy_from(&(self.sqrt_info.matrix() * full));
        }
        Ok(())
    }
}

/// A Gaussian prior on a bias variable: `r = b − b̄` with covariance `covariance` (the
/// marginal of an earlier estimate, as ORB-SLAM3's tracking keeps the last frame's).
#[derive(Debug, Clone)]
pub struct BiasPrior {
    keys: [VariableId; 1],
    mean: Vector6<f64>,
    sqrt_info: SqrtInformation<6>,
}

impl BiasPrior {
    /// The prior `mean` on `bias`. Errors if `covariance` (gyroscope block first) is not
    /// positive definite.
    pub fn new(
        bias: Key<ImuBias>,
        mean: &ImuBias,
        covariance: &SMatrix<f64, 6, 6>,
    ) -> Result<Self> {
        Ok(Self {
            keys: [bias.id()],
            mean: mean.to_vector(),
            sqrt_info: sqrt_information(covariance, "bias prior")?,
        })
    }
}

impl Factor for BiasPrior {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        6
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let r = vars.get::<ImuBias>(0)?.to_vector() - self.mean;
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let Some(mut j) = jacobian {
            j.fixed_view_mut::<6, 6>(0, 0)
                .copy_from(self.sqrt_info.matrix());
        }
        Ok(())
    }
}

/// The bias random walk between two bias variables: `r = b_j − b_i` with covariance
/// `diag(σ_gw² Δt, σ_aw² Δt)` from the random-walk densities (the factor ORB-SLAM3 and the
/// separate-bias GTSAM graphs add next to an [`ImuFactor`]).
#[derive(Debug, Clone)]
pub struct BiasRandomWalkFactor {
    keys: [VariableId; 2],
    sqrt_info: SqrtInformation<6>,
}

impl BiasRandomWalkFactor {
    /// A factor over `dt` seconds with the random walks of `noise`. Errors if `dt` is not
    /// positive or a random walk is zero.
    pub fn new(
        bias_i: Key<ImuBias>,
        bias_j: Key<ImuBias>,
        noise: &crate::ImuNoise,
        dt: f64,
    ) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::EmptyInterval {
                start: 0.0,
                end: dt,
            });
        }
        let (g, a) = (
            noise.gyro_random_walk * dt.sqrt(),
            noise.accel_random_walk * dt.sqrt(),
        );
        let sigmas = Vector6::new(g, g, g, a, a, a);
        let what = "bias random walk";
        Ok(Self {
            keys: [bias_i.id(), bias_j.id()],
            sqrt_info: SqrtInformation::from_sigmas(&sigmas, what)
                .map_err(|_| Error::NotPositiveDefinite { what })?,
        })
    }
}

impl Factor for BiasRandomWalkFactor {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        6
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let r = bias_drift(vars, 0, 1)?;
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let Some(mut j) = jacobian {
            let w = self.sqrt_info.matrix();
            j.fixed_view_mut::<6, 6>(0, 0).copy_from(&-w);
            j.fixed_view_mut::<6, 6>(0, 6).copy_from(w);
        }
        Ok(())
    }
}
