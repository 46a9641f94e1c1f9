//! The reprojection factor of ORB-SLAM2's bundle adjustment: a world point (R³) seen by a
//! camera with pose `T_cw` (Se3, right perturbation `T · Exp(δ)`) in a rectified pinhole camera,
//! monocular `(u, v)` or stereo `(u, v, u_right)`, residual `measurement − projection`.

use super::observation::WeightedObservation;
use crate::camera::{Information, Measurement, StereoPinhole};
use crate::factor::{EvalResult, Factor, JacobianOut, Vars};
use crate::lie::Se3;
use crate::variable::{Key, VariableId};
use nalgebra::Vector3;

/// One keypoint observation of a map point, weighted by `1/σ²` of its pyramid level
/// ([`level_information`](crate::camera::level_information)), the right column of an RGB-D
/// keypoint by its own ([`Information`]).
///
/// Bundle adjustment in ORB-SLAM2's form: `T_cw` poses, points eliminated by the Schur
/// complement.
///
/// ```
/// use nalgebra::{Vector2, Vector3, Vector6};
/// use slam_optim::camera::{Measurement, StereoPinhole};
/// use slam_optim::factors::Reprojection;
/// use slam_optim::lie::{LieGroup, Se3};
/// use slam_optim::{FactorGraph, Solver};
///
/// let camera = StereoPinhole { fx: 435.2, fy: 435.2, cx: 367.5, cy: 252.2, bf: 47.9 };
/// let mut graph = FactorGraph::new();
/// let t_c0w = graph.add_variable(Se3::identity());
/// let t_c1w = graph.add_variable(Se3::exp(&Vector6::new(0.0, 0.01, 0.0, -0.5, 0.0, 0.0)));
/// graph.fix(t_c0w);
/// graph.fix(t_c1w);
/// let point = graph.add_variable(Vector3::new(0.3, -0.2, 4.0));
/// graph.eliminate(point);
/// for (t_cw, pixel) in [(t_c0w, Vector2::new(400.0, 230.0)), (t_c1w, Vector2::new(340.0, 230.0))] {
///     let m = Measurement::Mono(pixel);
///     graph.add_factor(Reprojection::new(t_cw, point, camera, m, 1.0))?;
/// }
/// let summary = Solver::default().solve(&mut graph)?;
/// assert!(summary.final_cost < summary.initial_cost);
/// # Ok::<(), slam_optim::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Reprojection {
    keys: [VariableId; 2],
    observation: WeightedObservation,
}

impl Reprojection {
    /// The observation `measurement` of `point` from the camera pose `t_cw` with information `1/σ²` (px⁻²):
    /// one `f64` for every row, or an [`Information`].
    pub fn new(
        t_cw: Key<Se3>,
        point: Key<Vector3<f64>>,
        camera: StereoPinhole,
        measurement: Measurement,
        information: impl Into<Information>,
    ) -> Self {
        Self {
            keys: [t_cw.id(), point.id()],
            observation: WeightedObservation::new(camera, measurement, information.into()),
        }
    }
}

impl Factor for Reprojection {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        self.observation.rows()
    }

    /// Fails when the point is not in front of the camera (depth ≤ ε or NaN).
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let t_cw = vars.get::<Se3>(0)?;
        let point = vars.get::<Vector3<f64>>(1)?;
        let rotation = t_cw.rotation.matrix();
        let pc = rotation * point + t_cw.translation;
        self.observation.whitened_residual(&pc, out)?;
        if let Some(mut j) = jacobian {
            // dpc/dω = −R[p]×, dpc/dv = R, dpc/dp = R; the residual is minus the projection.
            let rows = self.observation.projection_rows(&pc, &rotation);
            for (i, (row, w)) in rows.enumerate() {
                let d_rotation = row.cross(point);
                for c in 0..3 {
                    j[(i, c)] = w * d_rotation[c];
                    j[(i, 3 + c)] = -w * row[c];
                    j[(i, 6 + c)] = -w * row[c];
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::{analytic_jacobian, numeric_jacobian};
    use crate::lie::LieGroup;
    use crate::synthetic::EUROC_RECTIFIED;
    use crate::variable::Values;
    use nalgebra::{Vector2, Vector6};
    use proptest::prelude::*;

    fn check(measurement: Measurement, xi: Vector6<f64>, point: Vector3<f64>) {
        let mut values = Values::new();
        let t_cw = values.insert(Se3::exp(&xi));
        let point = values.insert(point);
        let information = Information::Depth {
            pixel: 0.7,
            disparity: 30.0,
        };
        let f = Reprojection::new(t_cw, point, EUROC_RECTIFIED, measurement, information);
        let (Ok(a), Ok(n)) = (
            analytic_jacobian(&f, &values),
            numeric_jacobian(&f, &values),
        ) else {
            return;
        };
        assert!((&a - &n).amax() < 1e-5 * (1.0 + n.amax()), "{a}\n{n}");
    }

    proptest! {
        #[test]
        fn jacobians_match_central_differences(
            w in prop::array::uniform3(-0.3f64..0.3),
            v in prop::array::uniform3(-1.0f64..1.0),
            p in prop::array::uniform3(-2.0f64..2.0),
            depth in 2.0f64..20.0,
        ) {
            let xi = Vector6::new(w[0], w[1], w[2], v[0], v[1], v[2]);
            let point = Vector3::new(p[0], p[1], depth + p[2]);
            check(Measurement::Mono(Vector2::new(300.0, 200.0)), xi, point);
            check(Measurement::Stereo(Vector3::new(300.0, 200.0, 290.0)), xi, point);
        }
    }

    #[test]
    fn point_behind_the_camera_is_an_evaluation_error() {
        let mut values = Values::new();
        let t_cw = values.insert(Se3::identity());
        let point = values.insert(Vector3::new(0.0, 0.0, -1.0));
        let m = Measurement::Mono(Vector2::new(1.0, 2.0));
        let f = Reprojection::new(t_cw, point, EUROC_RECTIFIED, m, 1.0);
        let mut r = [0.0; 2];
        assert!(
            f.evaluate(&Vars::new(&values, f.keys()), &mut r, None)
                .is_err()
        );
        values.set(point, Vector3::zeros());
        assert!(
            f.evaluate(&Vars::new(&values, f.keys()), &mut r, None)
                .is_err()
        );
    }

    #[test]
    fn residual_is_measurement_minus_projection_weighted() {
        let mut values = Values::new();
        let t_cw = values.insert(Se3::identity());
        let point = values.insert(Vector3::new(1.0, -0.5, 4.0));
        let c = EUROC_RECTIFIED;
        let (u, v) = (c.fx * 0.25 + c.cx, -c.fy * 0.125 + c.cy);
        let m = Measurement::Stereo(Vector3::new(u + 1.0, v, u - c.bf / 4.0 - 2.0));
        let f = Reprojection::new(t_cw, point, c, m, 4.0);
        let mut r = [0.0; 3];
        f.evaluate(&Vars::new(&values, f.keys()), &mut r, None)
            .unwrap();
        assert!((r[0] - 2.0).abs() < 1e-9 && r[1].abs() < 1e-9 && (r[2] + 4.0).abs() < 1e-9);
        // RGB-D: the pixel (σ 0.5 px) and the disparity u − u_right (σ 0.1 px) on their own.
        let information = Information::Depth {
            pixel: 4.0,
            disparity: 100.0,
        };
        let f = Reprojection::new(t_cw, point, c, m, information);
        f.evaluate(&Vars::new(&values, f.keys()), &mut r, None)
            .unwrap();
        assert!((r[0] - 2.0).abs() < 1e-9 && r[1].abs() < 1e-9 && (r[2] - 30.0).abs() < 1e-9);
        let raw = Vector3::new(1.0, 0.0, -2.0);
        let whitened: f64 = r.iter().map(|x| x * x).sum();
        assert!((information.chi2(&m, &raw) - whitened).abs() < 1e-9);
    }
}
