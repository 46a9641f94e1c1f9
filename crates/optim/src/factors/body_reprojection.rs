//! The reprojection factor of visual-inertial bundle adjustment (ORB-SLAM3's `EdgeMono` /
//! `EdgeStereo`): a world point (R³) seen from the body (IMU) pose `T_wb` (Se3, right
//! perturbation `T · Exp(δ)`) through the fixed camera extrinsic `T_bc`, in a rectified pinhole
//! camera, monocular `(u, v)` or stereo `(u, v, u_right)`, residual `measurement − projection`;
//! and the same with the image taken at an instant shifted by the camera–IMU time offset.

use super::observation::WeightedObservation;
use crate::camera::{Information, Measurement, StereoPinhole};
use crate::factor::{EvalResult, Factor, JacobianOut, Vars};
use crate::lie::{LieGroup, Se3};
use crate::variable::{Key, VariableId};
use nalgebra::{Matrix3, SMatrix, Vector1, Vector3, Vector6};

/// One keypoint observation of a map point by a keyframe whose state is its body pose `T_wb`
/// (so IMU factors share the pose variable), weighted as
/// [`Reprojection`](super::Reprojection) weighs it: the same residual as a `Reprojection` on
/// `T_cw = (T_wb · T_bc)⁻¹`.
///
/// ```
/// use nalgebra::{Vector2, Vector3, Vector6};
/// use slam_optim::camera::{Measurement, StereoPinhole};
/// use slam_optim::factors::BodyReprojection;
/// use slam_optim::lie::{LieGroup, Se3};
/// use slam_optim::{FactorGraph, Solver};
///
/// let camera = StereoPinhole { fx: 435.2, fy: 435.2, cx: 367.5, cy: 252.2, bf: 47.9 };
/// // The camera 5 cm to the right of the IMU, both looking along z.
/// let t_bc = Se3::from_translation(Vector3::new(0.05, 0.0, 0.0));
/// let mut graph = FactorGraph::new();
/// let t_wb0 = graph.add_variable(Se3::identity());
/// let t_wb1 = graph.add_variable(Se3::exp(&Vector6::new(0.0, 0.01, 0.0, 0.5, 0.0, 0.0)));
/// graph.fix(t_wb0);
/// graph.fix(t_wb1);
/// let point = graph.add_eliminated_variable(Vector3::new(0.3, -0.2, 4.0));
/// for (t_wb, pixel) in [(t_wb0, Vector2::new(390.0, 230.0)), (t_wb1, Vector2::new(330.0, 230.0))] {
///     let m = Measurement::Mono(pixel);
///     graph.add_factor(BodyReprojection::new(t_wb, point, &t_bc, camera, m, 1.0))?;
/// }
/// let summary = Solver::default().solve(&mut graph)?;
/// assert!(summary.final_cost < summary.initial_cost);
/// # Ok::<(), slam_optim::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct BodyReprojection {
    keys: [VariableId; 2],
    /// `T_cb = T_bc⁻¹`, and its rotation as a matrix.
    t_cb: Se3,
    r_cb: Matrix3<f64>,
    observation: WeightedObservation,
}

impl BodyReprojection {
    /// The observation `measurement` of `point` from the body pose `t_wb` by the camera mounted
    /// at `t_bc`, with information `1/σ²` (px⁻²): one `f64` for every row, or an
    /// [`Information`].
    pub fn new(
        t_wb: Key<Se3>,
        point: Key<Vector3<f64>>,
        t_bc: &Se3,
        camera: StereoPinhole,
        measurement: Measurement,
        information: impl Into<Information>,
    ) -> Self {
        let t_cb = t_bc.inverse();
        Self {
            keys: [t_wb.id(), point.id()],
            t_cb,
            r_cb: t_cb.rotation.matrix(),
            observation: WeightedObservation::new(camera, measurement, information.into()),
        }
    }
}

impl Factor for BodyReprojection {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        self.observation.rows()
    }

    /// Fails when the point is not in front of the camera (depth ≤ ε or NaN).
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let t_wb = vars.get::<Se3>(0)?;
        let point = vars.get::<Vector3<f64>>(1)?;
        let mut j = jacobian.is_some().then(Matrix3x9::zeros);
        self.project(t_wb, point, out, j.as_mut())?;
        if let (Some(mut out_j), Some(j)) = (jacobian, j) {
            for r in 0..self.residual_dim() {
                for c in 0..9 {
                    out_j[(r, c)] = j[(r, c)];
                }
            }
        }
        Ok(())
    }
}

/// The Jacobian rows (up to 3) of a body reprojection: the pose's tangent `(ω, v)`, then the
/// point.
type Matrix3x9 = SMatrix<f64, 3, 9>;

impl BodyReprojection {
    /// The whitened residual of the point at `point` seen from `t_wb` into `out` and, if asked,
    /// its Jacobian (the first [`Factor::residual_dim`] rows of `jacobian`).
    fn project(
        &self,
        t_wb: &Se3,
        point: &Vector3<f64>,
        out: &mut [f64],
        jacobian: Option<&mut Matrix3x9>,
    ) -> EvalResult {
        let r_wb = t_wb.rotation.matrix();
        let pb = r_wb.transpose() * (point - t_wb.translation);
        let pc = self.r_cb * pb + self.t_cb.translation;
        self.observation.whitened_residual(&pc, out)?;
        if let Some(j) = jacobian {
            // T_wb·Exp(δ) moves pb by −ω×pb − v: dpc/dω = R_cb[pb]×, dpc/dv = −R_cb, and
            // dpc/dp = R_cb R_wbᵀ; the residual is minus the projection.
            let rows = self.observation.projection_rows(&pc, &self.r_cb);
            for (i, (row, w)) in rows.enumerate() {
                let d_rotation = pb.cross(&row);
                let d_point = r_wb * row;
                for c in 0..3 {
                    j[(i, c)] = w * d_rotation[c];
                    j[(i, 3 + c)] = w * row[c];
                    j[(i, 6 + c)] = -w * d_point[c];
                }
            }
        }
        Ok(())
    }
}

/// A [`BodyReprojection`] whose image was taken at another instant than the body pose's: the
/// camera–IMU time offset `t_d` (`t_imu = t_camera + t_d`) as a variable, VINS-Mono's online
/// temporal calibration. The pose variable is the body at `t_camera + t_d⁰` (the offset the IMU
/// was integrated with); the image saw the body `t_d − t_d⁰` later, where the body's twist
/// `ξ = (ω_b, v_b)` (body-frame angular and linear velocity) moved it to
/// `T_wb · Exp(ξ · (t_d − t_d⁰))`. Over a few milliseconds the twist is constant, so this is
/// VINS's shift of the keypoint along its image velocity, with the velocity from the IMU state
/// instead of the keypoint's track.
#[derive(Debug, Clone)]
pub struct TimeShiftedBodyReprojection {
    keys: [VariableId; 3],
    observation: BodyReprojection,
    twist: Vector6<f64>,
    integrated_offset: f64,
}

impl TimeShiftedBodyReprojection {
    /// The observation of [`BodyReprojection::new`] with the time offset `offset` (s, a
    /// 1-vector), the body's `twist` `(ω_b, v_b)` at the pose's instant and the offset the pose's
    /// instant was computed with, `integrated_offset`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        t_wb: Key<Se3>,
        point: Key<Vector3<f64>>,
        offset: Key<Vector1<f64>>,
        t_bc: &Se3,
        camera: StereoPinhole,
        measurement: Measurement,
        information: impl Into<Information>,
        twist: Vector6<f64>,
        integrated_offset: f64,
    ) -> Self {
        let observation =
            BodyReprojection::new(t_wb, point, t_bc, camera, measurement, information);
        Self {
            keys: [t_wb.id(), point.id(), offset.id()],
            observation,
            twist,
            integrated_offset,
        }
    }
}

impl Factor for TimeShiftedBodyReprojection {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        self.observation.residual_dim()
    }

    /// Fails when the point is not in front of the camera (depth ≤ ε or NaN).
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let t_wb = vars.get::<Se3>(0)?;
        let point = vars.get::<Vector3<f64>>(1)?;
        let offset = vars.get::<Vector1<f64>>(2)?.x;
        let shift = Se3::exp(&(self.twist * (offset - self.integrated_offset)));
        let mut j = jacobian.is_some().then(Matrix3x9::zeros);
        self.observation
            .project(&t_wb.compose(&shift), point, out, j.as_mut())?;
        if let (Some(mut out_j), Some(j)) = (jacobian, j) {
            // T·Exp(δ)·S = T·S·Exp(Ad(S⁻¹)·δ); d(T·Exp(ξt))/dt = T·Exp(ξt)·ξ.
            let d_pose = j.fixed_columns::<6>(0) * shift.inverse().adjoint();
            let d_offset = j.fixed_columns::<6>(0) * self.twist;
            for r in 0..self.residual_dim() {
                for c in 0..6 {
                    out_j[(r, c)] = d_pose[(r, c)];
                }
                for c in 0..3 {
                    out_j[(r, 6 + c)] = j[(r, 6 + c)];
                }
                out_j[(r, 9)] = d_offset[r];
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::{analytic_jacobian, numeric_jacobian};
    use crate::factors::Reprojection;
    use crate::synthetic::EUROC_RECTIFIED;
    use crate::variable::Values;
    use nalgebra::{Vector2, Vector6};
    use proptest::prelude::*;

    const DEPTH: Information = Information::Depth {
        pixel: 0.7,
        disparity: 30.0,
    };

    fn tangent(w: [f64; 3], v: [f64; 3]) -> Vector6<f64> {
        Vector6::new(w[0], w[1], w[2], v[0], v[1], v[2])
    }

    /// A body pose `T_wb`, an extrinsic `T_bc` and a camera-frame point 2–20 m in front.
    fn scenes() -> impl Strategy<Value = (Se3, Se3, Vector3<f64>)> {
        (
            prop::array::uniform3(-0.3f64..0.3),
            prop::array::uniform3(-1.0f64..1.0),
            prop::array::uniform3(-1.5f64..1.5),
            prop::array::uniform3(-0.2f64..0.2),
            prop::array::uniform2(-2.0f64..2.0),
            2.0f64..20.0,
        )
            .prop_map(|(w, v, w_bc, v_bc, p, depth)| {
                let t_wb = Se3::exp(&tangent(w, v));
                let t_bc = Se3::exp(&tangent(w_bc, v_bc));
                (t_wb, t_bc, Vector3::new(p[0], p[1], depth))
            })
    }

    fn measurements() -> [Measurement; 2] {
        [
            Measurement::Mono(Vector2::new(300.0, 200.0)),
            Measurement::Stereo(Vector3::new(300.0, 200.0, 290.0)),
        ]
    }

    /// The whitened residual of `factor` at `values`.
    fn residual_of(factor: &impl Factor, values: &Values) -> Vec<f64> {
        let mut r = vec![0.0; factor.residual_dim()];
        factor
            .evaluate(&Vars::new(values, factor.keys()), &mut r, None)
            .unwrap();
        r
    }

    proptest! {
        #[test]
        fn jacobians_match_central_differences((t_wb, t_bc, pc) in scenes()) {
            let mut values = Values::new();
            let point = values.insert(t_wb.compose(&t_bc).act(&pc));
            let t_wb = values.insert(t_wb);
            for m in measurements() {
                let f = BodyReprojection::new(t_wb, point, &t_bc, EUROC_RECTIFIED, m, DEPTH);
                let a = analytic_jacobian(&f, &values).unwrap();
                let n = numeric_jacobian(&f, &values).unwrap();
                prop_assert!((&a - &n).amax() < 1e-5 * (1.0 + n.amax()), "{a}\n{n}");
            }
        }

        #[test]
        fn time_shifted_jacobians_match_central_differences(
            (t_wb, t_bc, pc) in scenes(),
            w in prop::array::uniform3(-3.0f64..3.0),
            v in prop::array::uniform3(-2.0f64..2.0),
            offsets in prop::array::uniform2(-0.05f64..0.05),
        ) {
            let mut values = Values::new();
            let point = values.insert(t_wb.compose(&t_bc).act(&pc));
            let t_wb = values.insert(t_wb);
            let offset = values.insert(Vector1::new(offsets[0]));
            for m in measurements() {
                let f = TimeShiftedBodyReprojection::new(
                    t_wb, point, offset, &t_bc, EUROC_RECTIFIED, m, DEPTH, tangent(w, v), offsets[1],
                );
                let a = analytic_jacobian(&f, &values).unwrap();
                let n = numeric_jacobian(&f, &values).unwrap();
                prop_assert!((&a - &n).amax() < 1e-5 * (1.0 + n.amax()), "{a}\n{n}");
            }
        }

        /// The shifted factor is the plain one at the body pose moved along its twist: at the
        /// integrated offset the pose itself, at another offset the pose `T_wb · Exp(ξ·Δt)`.
        #[test]
        fn time_shift_moves_the_pose_along_its_twist(
            (t_wb, t_bc, pc) in scenes(),
            w in prop::array::uniform3(-3.0f64..3.0),
            v in prop::array::uniform3(-2.0f64..2.0),
            dt in -0.05f64..0.05,
        ) {
            let twist = tangent(w, v);
            let mut values = Values::new();
            let point = values.insert(t_wb.compose(&t_bc).act(&pc));
            let pose = values.insert(t_wb);
            let moved = values.insert(t_wb.compose(&Se3::exp(&(twist * dt))));
            let integrated = values.insert(Vector1::new(0.01));
            let shifted = values.insert(Vector1::new(0.01 + dt));
            for m in measurements() {
                let factor = |offset| TimeShiftedBodyReprojection::new(
                    pose, point, offset, &t_bc, EUROC_RECTIFIED, m, DEPTH, twist, 0.01,
                );
                let plain = |t_wb| BodyReprojection::new(t_wb, point, &t_bc, EUROC_RECTIFIED, m, DEPTH);
                for (offset, t_wb) in [(integrated, pose), (shifted, moved)] {
                    let (rs, rp) = (residual_of(&factor(offset), &values), residual_of(&plain(t_wb), &values));
                    for (a, b) in rs.iter().zip(&rp) {
                        prop_assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{rs:?} {rp:?}");
                    }
                }
            }
        }

        #[test]
        fn residual_is_reprojection_of_the_camera_pose(
            (t_wb, t_bc, pc) in scenes(),
            identity_extrinsic in any::<bool>(),
        ) {
            // With T_bc = I the body pose is the camera's: T_cw = T_wb⁻¹.
            let t_bc = if identity_extrinsic { Se3::identity() } else { t_bc };
            let t_wc = t_wb.compose(&t_bc);
            let mut values = Values::new();
            let t_cw = values.insert(t_wc.inverse());
            let t_wb = values.insert(t_wb);
            let point = values.insert(t_wc.act(&pc));
            for m in measurements() {
                let body = BodyReprojection::new(t_wb, point, &t_bc, EUROC_RECTIFIED, m, DEPTH);
                let camera = Reprojection::new(t_cw, point, EUROC_RECTIFIED, m, DEPTH);
                let (rb, rc) = (residual_of(&body, &values), residual_of(&camera, &values));
                for (b, c) in rb.iter().zip(&rc) {
                    prop_assert!((b - c).abs() < 1e-9 * (1.0 + c.abs()), "{rb:?} {rc:?}");
                }
            }
        }
    }

    #[test]
    fn point_behind_the_camera_is_an_evaluation_error() {
        let mut values = Values::new();
        let t_wb = values.insert(Se3::identity());
        // The camera 1 m ahead of the body: a point between them is behind it.
        let t_bc = Se3::from_translation(Vector3::new(0.0, 0.0, 1.0));
        let point = values.insert(Vector3::new(0.0, 0.0, 0.5));
        let m = Measurement::Mono(Vector2::new(1.0, 2.0));
        let f = BodyReprojection::new(t_wb, point, &t_bc, EUROC_RECTIFIED, m, 1.0);
        let mut r = [0.0; 2];
        assert!(
            f.evaluate(&Vars::new(&values, f.keys()), &mut r, None)
                .is_err()
        );
    }
}
