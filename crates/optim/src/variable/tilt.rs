//! A rotation with two degrees of freedom: the direction of one axis, the rotation about that
//! axis held fixed.

use super::Variable;
use crate::lie::{LieGroup, So3, hat};
use nalgebra::{Matrix3x2, Vector3};

/// A rotation `R` perturbed about its own x and y axes only: `R ⊕ δ = R · Exp([δx, δy, 0])`.
///
/// It is the direction `R · e_z` with two degrees of freedom. Inertial initialisation estimates
/// the rotation `R_wg` from a gravity-aligned frame G into the world this way (ORB-SLAM3's
/// `VertexGDir`): gravity fixes the tilt of G, not the rotation about its vertical, so that one
/// stays where the initial value put it and the problem keeps a full-rank Hessian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltRotation {
    /// The rotation `R`.
    pub rotation: So3,
}

impl TiltRotation {
    /// The variable at `rotation`.
    pub fn new(rotation: So3) -> Self {
        Self { rotation }
    }

    /// `R · v`.
    pub fn act(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.act(v)
    }

    /// The Jacobian of `(R ⊕ δ) · v` with respect to `δ` at `δ = 0`: `−R [v]× [e_x e_y]`.
    pub fn act_jacobian(&self, v: &Vector3<f64>) -> Matrix3x2<f64> {
        (-self.rotation.matrix() * hat(v))
            .fixed_columns::<2>(0)
            .into_owned()
    }
}

impl Variable for TiltRotation {
    const DIM: usize = 2;
    fn retract(&self, delta: &[f64]) -> Self {
        Self::new(self.rotation.plus(&Vector3::new(delta[0], delta[1], 0.0)))
    }
    /// The x and y components of `Log(R⁻¹ · other)`: exact for an `other` reached by
    /// [`retract`](Variable::retract), the projection on the two free axes otherwise.
    fn local(&self, other: &Self, out: &mut [f64]) {
        let w = self.rotation.minus(&other.rotation);
        out.copy_from_slice(&[w.x, w.y]);
    }
    fn is_finite(&self) -> bool {
        self.rotation
            .quaternion()
            .coords
            .iter()
            .all(|x| x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::laws;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn local_inverts_retract(r in laws::arb_so3(), dx in -1.0..1.0f64, dy in -1.0..1.0f64) {
            let x = TiltRotation::new(So3::exp(&r));
            let mut out = [0.0; 2];
            x.local(&x.retract(&[dx, dy]), &mut out);
            prop_assert!((out[0] - dx).abs() < 1e-9 && (out[1] - dy).abs() < 1e-9);
        }

        #[test]
        fn act_jacobian_matches_central_differences(r in laws::arb_so3(), v in laws::arb_vec3(10.0)) {
            let x = TiltRotation::new(So3::exp(&r));
            let j = x.act_jacobian(&v);
            for k in 0..2 {
                let mut d = [0.0; 2];
                d[k] = laws::H;
                let up = x.retract(&d).act(&v);
                d[k] = -laws::H;
                let down = x.retract(&d).act(&v);
                let numeric = (up - down) / (2.0 * laws::H);
                prop_assert!((numeric - j.column(k)).amax() < laws::JAC_TOL * (1.0 + v.norm()));
            }
        }
    }

    #[test]
    fn the_rotation_about_the_own_z_axis_is_not_a_degree_of_freedom() {
        let x = TiltRotation::new(So3::exp(&Vector3::new(0.3, -0.2, 0.9)));
        // The two free axes reach every direction of the tangent plane of R·e_z (rank 2).
        let j = x.act_jacobian(&Vector3::z());
        assert!(j.svd(false, false).singular_values.min() > 0.99);
        // A rotation about the own z axis leaves R·e_z where it is, so local() sees none of it.
        let spun = TiltRotation::new(x.rotation.plus(&Vector3::new(0.0, 0.0, 0.4)));
        let mut out = [1.0; 2];
        x.local(&spun, &mut out);
        assert!(out.iter().all(|d| d.abs() < 1e-12));
        assert!((spun.act(&Vector3::z()) - x.act(&Vector3::z())).norm() < 1e-12);
    }
}
