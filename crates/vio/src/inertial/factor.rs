//! The inertial-only factor between two keyframes whose poses are fixed (ORB-SLAM3's
//! `EdgeInertialGS`): the unknowns are the velocities, the biases, the gravity direction and
//! the scale.
//!
//! With `R_i = R_wb_i`, the body position `p(s) = s·a + m` (`a` the part measured up to scale,
//! `m` the metric lever arm), `s = exp(σ)`, gravity `g = R_wg · g_G` (`g_G` the
//! preintegration's gravity, `(0, 0, −9.81)` in the gravity-aligned frame G) and the deltas
//! corrected to the bias to first order, the residual is Forster's, ordered `[r_θ, r_p, r_v]`
//! like slam-preint's covariance:
//!
//! ```text
//! r_θ = Log(ΔR(bg)ᵀ · R_iᵀ R_j)
//! r_p = R_iᵀ (p_j(s) − p_i(s) − v_i Δt − ½ g Δt²) − Δp(bg, ba)
//! r_v = R_iᵀ (v_j − v_i − g Δt) − Δv(bg, ba)
//! ```
//!
//! Velocities are metric, in W: only positions carry the unknown scale, so the problem is
//! linear in velocities and scale for a fixed gravity and gyroscope bias.

use crate::inertial::window::InertialKeyFrame;
use nalgebra::{Matrix3, SMatrix, SVector, Vector1, Vector3};
use slam_optim::lie::{LieGroup, So3};
use slam_optim::{
    EvalError, EvalResult, Factor, JacobianOut, Key, SqrtInformation, TiltRotation, VariableId,
    Vars,
};
use slam_preint::{Preintegrated, PreintegratedDeltas};

/// The variables of one [`InertialOnlyFactor`], in the order of its Jacobian's column blocks.
#[derive(Debug, Clone, Copy)]
pub struct InertialKeys {
    /// Velocity of keyframe i in W, m/s.
    pub vel_i: Key<Vector3<f64>>,
    /// Velocity of keyframe j in W, m/s.
    pub vel_j: Key<Vector3<f64>>,
    /// Gyroscope bias of the window, rad/s.
    pub gyro_bias: Key<Vector3<f64>>,
    /// Accelerometer bias of the window, m/s².
    pub accel_bias: Key<Vector3<f64>>,
    /// `R_wg`.
    pub r_wg: Key<TiltRotation>,
    /// `σ = ln s`.
    pub log_scale: Key<Vector1<f64>>,
}

/// The preintegrated IMU between two fixed keyframes as a 9-dim residual on
/// `(vel_i, vel_j, gyro_bias, accel_bias, r_wg, log_scale)` (module docs), weighted by the
/// preintegration's 9×9 covariance.
#[derive(Debug, Clone)]
pub struct InertialOnlyFactor {
    keys: [VariableId; 6],
    /// `R_wb_i`.
    r_i: Matrix3<f64>,
    /// `R_iᵀ R_j`.
    rel: Matrix3<f64>,
    /// `a_j − a_i`, the scaled part of the displacement.
    scaled: Vector3<f64>,
    /// `m_j − m_i`, the metric part.
    metric: Vector3<f64>,
    deltas: PreintegratedDeltas,
    sqrt_info: SqrtInformation<9>,
}

impl InertialOnlyFactor {
    /// The factor of the preintegration from keyframe `i` to `j`, its covariance multiplied by
    /// `variance_scale` (above 1 where the data show more noise than the IMU's model). `None`
    /// if that covariance is not positive definite (nothing integrated, or zero noise).
    pub fn new(
        keys: InertialKeys,
        i: &InertialKeyFrame,
        j: &InertialKeyFrame,
        preintegrated: &Preintegrated,
        variance_scale: f64,
    ) -> Option<Self> {
        let info = (preintegrated.covariance() * variance_scale)
            .cholesky()?
            .inverse();
        let sqrt_info =
            SqrtInformation::from_information(&((info + info.transpose()) * 0.5), "IMU").ok()?;
        let r_i = i.rotation().matrix();
        Some(Self {
            keys: [
                keys.vel_i.id(),
                keys.vel_j.id(),
                keys.gyro_bias.id(),
                keys.accel_bias.id(),
                keys.r_wg.id(),
                keys.log_scale.id(),
            ],
            r_i,
            rel: r_i.transpose() * j.rotation().matrix(),
            scaled: j.scaled_position() - i.scaled_position(),
            metric: j.metric_position() - i.metric_position(),
            deltas: preintegrated.deltas(),
            sqrt_info,
        })
    }

    /// The unwhitened residual and, if asked, its 9×15 Jacobian.
    fn residual(
        &self,
        vars: &Vars<'_>,
        with_jacobian: bool,
    ) -> Result<(SVector<f64, 9>, Option<SMatrix<f64, 9, 15>>), EvalError> {
        let vi = vars.get::<Vector3<f64>>(0)?;
        let vj = vars.get::<Vector3<f64>>(1)?;
        let bg = vars.get::<Vector3<f64>>(2)?;
        let ba = vars.get::<Vector3<f64>>(3)?;
        let r_wg = vars.get::<TiltRotation>(4)?;
        let s = vars.get::<Vector1<f64>>(5)?.x.exp();
        let d = &self.deltas;
        let jb = &d.jacobians;
        let (dbg, dba) = (bg - d.bias.gyro, ba - d.bias.accel);
        let (dt, g) = (d.dt, r_wg.act(&d.gravity));
        let rit = self.r_i.transpose();
        let x = jb.rotation_gyro * dbg;
        let err_rot = (d.rotation * So3::exp(&x).matrix()).transpose() * self.rel;
        let r_theta = So3::from_matrix(&err_rot).log();
        let moved = self.scaled * s + self.metric;
        let r_p = rit * (moved - vi * dt - g * (0.5 * dt * dt))
            - (d.position + jb.position_gyro * dbg + jb.position_accel * dba);
        let r_v = rit * (vj - vi - g * dt)
            - (d.velocity + jb.velocity_gyro * dbg + jb.velocity_accel * dba);
        let mut r = SVector::<f64, 9>::zeros();
        r.fixed_rows_mut::<3>(0).copy_from(&r_theta);
        r.fixed_rows_mut::<3>(3).copy_from(&r_p);
        r.fixed_rows_mut::<3>(6).copy_from(&r_v);
        if !with_jacobian {
            return Ok((r, None));
        }
        let mut j = SMatrix::<f64, 9, 15>::zeros();
        let dg = r_wg.act_jacobian(&d.gravity);
        // Velocities.
        j.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-rit * dt));
        j.fixed_view_mut::<3, 3>(6, 0).copy_from(&-rit);
        j.fixed_view_mut::<3, 3>(6, 3).copy_from(&rit);
        // Biases: the first-order correction, and Log's right Jacobian for the rotation.
        let jr_inv = So3::jr_inv(&r_theta);
        j.fixed_view_mut::<3, 3>(0, 6)
            .copy_from(&(-jr_inv * err_rot.transpose() * So3::jr(&x) * jb.rotation_gyro));
        j.fixed_view_mut::<3, 3>(3, 6).copy_from(&-jb.position_gyro);
        j.fixed_view_mut::<3, 3>(6, 6).copy_from(&-jb.velocity_gyro);
        j.fixed_view_mut::<3, 3>(3, 9)
            .copy_from(&-jb.position_accel);
        j.fixed_view_mut::<3, 3>(6, 9)
            .copy_from(&-jb.velocity_accel);
        // Gravity direction and log-scale.
        j.fixed_view_mut::<3, 2>(3, 12)
            .copy_from(&(-rit * dg * (0.5 * dt * dt)));
        j.fixed_view_mut::<3, 2>(6, 12).copy_from(&(-rit * dg * dt));
        j.fixed_view_mut::<3, 1>(3, 14)
            .copy_from(&(rit * self.scaled * s));
        Ok((r, Some(j)))
    }
}

impl Factor for InertialOnlyFactor {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        9
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let (r, j) = self.residual(vars, jacobian.is_some())?;
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let (Some(mut out), Some(j)) = (jacobian, j) {
            out.fixed_view_mut::<9, 15>(0, 0)
                .copy_from(&(self.sqrt_info.matrix() * j));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_optim::Values;
    use slam_optim::factor::{analytic_jacobian, numeric_jacobian};
    use slam_optim::lie::Se3;
    use slam_preint::{ImuBias, ImuNoise, ImuSample, PreintegrationParams};

    /// A rotating, accelerating 0.3 s stretch, and the factor at values away from the truth.
    #[test]
    fn jacobian_matches_central_differences() {
        let samples: Vec<_> = (0..=60)
            .map(|k| {
                let t = k as f64 * 0.005;
                ImuSample::new(
                    t,
                    Vector3::new(0.4 + t, -0.3, 0.7 * t),
                    Vector3::new(0.5, 9.0 + t, -1.2),
                )
            })
            .collect();
        let bias = ImuBias::new(
            Vector3::new(0.01, -0.02, 0.005),
            Vector3::new(0.1, 0.0, -0.05),
        );
        let mut pim = Preintegrated::new(PreintegrationParams::new(ImuNoise::euroc()), bias);
        pim.integrate_between(&samples, 0.0, 0.3).unwrap();
        let t_wc = |w: [f64; 3], p: [f64; 3]| Se3::new(So3::exp(&w.into()), p.into());
        let t_bc = t_wc([0.1, -1.2, 0.3], [0.05, -0.02, 0.01]);
        let i = InertialKeyFrame::from_camera_pose(
            0.0,
            &t_wc([0.2, 0.1, -0.4], [1.0, 2.0, 0.5]),
            &t_bc,
        );
        let j = InertialKeyFrame::from_camera_pose(
            0.3,
            &t_wc([0.3, 0.05, -0.2], [1.2, 1.9, 0.6]),
            &t_bc,
        );
        let mut values = Values::new();
        let keys = InertialKeys {
            vel_i: values.insert(Vector3::new(0.3, -0.2, 0.1)),
            vel_j: values.insert(Vector3::new(0.5, -0.1, 0.0)),
            gyro_bias: values.insert(Vector3::new(0.02, -0.01, 0.0)),
            accel_bias: values.insert(Vector3::new(0.05, 0.1, -0.1)),
            r_wg: values.insert(TiltRotation::new(So3::exp(&Vector3::new(0.1, -0.05, 0.8)))),
            log_scale: values.insert(Vector1::new(0.4)),
        };
        let f = InertialOnlyFactor::new(keys, &i, &j, &pim, 2.5).unwrap();
        let an = analytic_jacobian(&f, &values).unwrap();
        let nu = numeric_jacobian(&f, &values).unwrap();
        let err = (&an - &nu).amax();
        assert!(err < 1e-6 * (1.0 + nu.amax()), "{err} of {}", nu.amax());
    }
}
