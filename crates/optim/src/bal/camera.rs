//! The BAL (Snavely) camera and its reprojection factor, as Ceres's `SnavelyReprojectionError`:
//! `P = R(ω)·X + t`, `p = −P.xy / P.z`, `predicted = f · (1 + k₁‖p‖² + k₂‖p‖⁴) · p`,
//! residual `predicted − observed` in pixels.

use crate::factor::{EvalError, EvalResult, Factor, JacobianOut, Vars};
use crate::lie::{LieGroup, So3};
use crate::variable::{Key, Variable, VariableId};
use nalgebra::{Matrix2x3, Matrix3, Vector2, Vector3};

/// The nine BAL camera parameters. The variable's update is additive on all nine, angle-axis
/// included, as Ceres's `bundle_adjuster` does by default, so both follow the same objective
/// in the same coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalCamera {
    /// Angle-axis `ω` of the world-to-camera rotation.
    pub rotation: Vector3<f64>,
    /// World-to-camera translation.
    pub translation: Vector3<f64>,
    /// Focal length in pixels.
    pub focal: f64,
    /// Radial distortion, second order.
    pub k1: f64,
    /// Radial distortion, fourth order.
    pub k2: f64,
}

impl BalCamera {
    /// The camera from BAL's order `ω, t, f, k₁, k₂`.
    pub fn from_parameters(p: &[f64; 9]) -> Self {
        Self {
            rotation: Vector3::new(p[0], p[1], p[2]),
            translation: Vector3::new(p[3], p[4], p[5]),
            focal: p[6],
            k1: p[7],
            k2: p[8],
        }
    }

    /// The parameters in BAL's order.
    pub fn parameters(&self) -> [f64; 9] {
        let (r, t) = (&self.rotation, &self.translation);
        [r.x, r.y, r.z, t.x, t.y, t.z, self.focal, self.k1, self.k2]
    }

    /// The world-to-camera rotation `R(ω)`.
    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        So3::exp(&self.rotation).matrix()
    }

    /// The predicted pixel of world point `x`; `None` at zero or non-finite depth.
    pub fn project(&self, x: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobians(x, false).map(|(p, _)| p)
    }

    /// The prediction and, if asked, its Jacobians with respect to the nine parameters and the
    /// point.
    fn project_with_jacobians(
        &self,
        x: &Vector3<f64>,
        jacobians: bool,
    ) -> Option<(Vector2<f64>, Option<ProjectionJacobians>)> {
        let rotation = self.rotation_matrix();
        let rx = rotation * x;
        let cam = rx + self.translation;
        if cam.z == 0.0 || !cam.z.is_finite() {
            return None;
        }
        let p = Vector2::new(-cam.x / cam.z, -cam.y / cam.z);
        let r2 = p.norm_squared();
        let distortion = 1.0 + r2 * (self.k1 + self.k2 * r2);
        let predicted = self.focal * distortion * p;
        if !jacobians {
            return Some((predicted, None));
        }
        let iz = 1.0 / cam.z;
        // dp/dP, then d(predicted)/dp = f (d·I + p (dd/dp)), dd/dp = (2k₁ + 4k₂‖p‖²) pᵀ.
        let dp_dcam = Matrix2x3::new(-iz, 0.0, -p.x * iz, 0.0, -iz, -p.y * iz);
        let dd = 2.0 * self.k1 + 4.0 * self.k2 * r2;
        let dpred_dp =
            self.focal * (nalgebra::Matrix2::identity() * distortion + p * p.transpose() * dd);
        let dpred_dcam = dpred_dp * dp_dcam;
        // R(ω + δ) ≈ Exp(Jl(ω) δ) R(ω), so dP/dω = −[R x]× Jl(ω).
        let d_rotation = dpred_dcam * (-crate::lie::hat(&rx) * So3::jl(&self.rotation));
        Some((
            predicted,
            Some(ProjectionJacobians {
                rotation: d_rotation,
                translation: dpred_dcam,
                intrinsics: [
                    distortion * p,
                    self.focal * r2 * p,
                    self.focal * r2 * r2 * p,
                ],
                point: dpred_dcam * rotation,
            }),
        ))
    }
}

/// Jacobians of the predicted pixel.
struct ProjectionJacobians {
    rotation: Matrix2x3<f64>,
    translation: Matrix2x3<f64>,
    /// Columns for `f`, `k₁`, `k₂`.
    intrinsics: [Vector2<f64>; 3],
    point: Matrix2x3<f64>,
}

impl Variable for BalCamera {
    const DIM: usize = 9;
    fn retract(&self, delta: &[f64]) -> Self {
        let mut p = self.parameters();
        p.iter_mut().zip(delta).for_each(|(p, d)| *p += d);
        Self::from_parameters(&p)
    }
    fn local(&self, other: &Self, out: &mut [f64]) {
        for ((o, a), b) in out
            .iter_mut()
            .zip(self.parameters())
            .zip(other.parameters())
        {
            *o = b - a;
        }
    }
    fn is_finite(&self) -> bool {
        self.parameters().iter().all(|x| x.is_finite())
    }
}

/// One BAL observation: residual `predicted − observed`, unit weight.
#[derive(Debug, Clone)]
pub struct BalReprojection {
    keys: [VariableId; 2],
    observed: Vector2<f64>,
}

impl BalReprojection {
    /// `point` observed at pixel `observed` by `camera`.
    pub fn new(camera: Key<BalCamera>, point: Key<Vector3<f64>>, observed: Vector2<f64>) -> Self {
        Self {
            keys: [camera.id(), point.id()],
            observed,
        }
    }
}

impl Factor for BalReprojection {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        2
    }

    /// Fails only at zero or non-finite depth: like Ceres, points behind the camera are
    /// evaluated as they are.
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let camera = vars.get::<BalCamera>(0)?;
        let point = vars.get::<Vector3<f64>>(1)?;
        let (predicted, jacobians) = camera
            .project_with_jacobians(point, jacobian.is_some())
            .ok_or_else(|| EvalError("point at zero depth".into()))?;
        out.copy_from_slice((predicted - self.observed).as_slice());
        if let (Some(mut j), Some(d)) = (jacobian, jacobians) {
            j.fixed_view_mut::<2, 3>(0, 0).copy_from(&d.rotation);
            j.fixed_view_mut::<2, 3>(0, 3).copy_from(&d.translation);
            for (c, column) in d.intrinsics.iter().enumerate() {
                j.fixed_view_mut::<2, 1>(0, 6 + c).copy_from(column);
            }
            j.fixed_view_mut::<2, 3>(0, 9).copy_from(&d.point);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::{analytic_jacobian, numeric_jacobian};
    use crate::variable::Values;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn jacobians_match_central_differences(
            w in prop::array::uniform3(-2.0f64..2.0),
            t in prop::array::uniform3(-1.0f64..1.0),
            x in prop::array::uniform3(-1.0f64..1.0),
            focal in 300.0f64..800.0,
            k1 in -0.3f64..0.3,
            k2 in -0.1f64..0.1,
        ) {
            let camera = BalCamera {
                rotation: Vector3::from(w),
                translation: Vector3::new(t[0], t[1], t[2] - 10.0),
                focal,
                k1,
                k2,
            };
            let mut values = Values::new();
            let c = values.insert(camera);
            // A point in front of the camera (negative z in BAL's camera frame).
            let r = camera.rotation_matrix();
            let in_camera = Vector3::new(x[0], x[1], -5.0 + x[2]);
            let p = values.insert(r.transpose() * (in_camera - camera.translation));
            let f = BalReprojection::new(c, p, Vector2::new(10.0, -20.0));
            let a = analytic_jacobian(&f, &values).unwrap();
            let n = numeric_jacobian(&f, &values).unwrap();
            prop_assert!((&a - &n).amax() < 1e-5 * (1.0 + n.amax()), "{a}\n{n}");
        }
    }

    #[test]
    fn zero_depth_is_an_evaluation_error() {
        let camera = BalCamera::from_parameters(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 500.0, 0.0, 0.0]);
        assert!(camera.project(&Vector3::new(1.0, 1.0, 0.0)).is_none());
        // In front: negative z; the prediction is f·(−x/z, −y/z).
        let p = camera.project(&Vector3::new(1.0, 2.0, -4.0)).unwrap();
        assert!((p - Vector2::new(125.0, 250.0)).norm() < 1e-12);
    }
}
