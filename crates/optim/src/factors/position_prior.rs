//! A measured position of a point carried by a pose: a GPS antenna on a body.

use crate::factor::{EvalResult, Factor, JacobianOut, Vars};
use crate::lie::{Se3, hat};
use crate::noise::SqrtInformation;
use crate::variable::{Key, VariableId};
use nalgebra::{Matrix3, Vector3};

/// A measurement `z` of `T · p`, the point `p` (fixed, in the pose's frame) carried by the pose
/// `T`: residual `r = T·p − z`. Under the right perturbation `T · Exp(ω, v)` the point moves
/// by `R (ω × p + v)`, so `∂r/∂ω = −R [p]×` and `∂r/∂v = R`.
#[derive(Debug, Clone)]
pub struct PositionPrior {
    keys: [VariableId; 1],
    point: Vector3<f64>,
    measured: Vector3<f64>,
    sqrt_info: SqrtInformation<3>,
}

impl PositionPrior {
    /// A measurement `measured` of the point `point` of the pose `key`, with the given noise.
    pub fn new(
        key: Key<Se3>,
        point: Vector3<f64>,
        measured: Vector3<f64>,
        sqrt_info: SqrtInformation<3>,
    ) -> Self {
        Self {
            keys: [key.id()],
            point,
            measured,
            sqrt_info,
        }
    }
}

impl Factor for PositionPrior {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        3
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let t = vars.get::<Se3>(0)?;
        let r = t.act(&self.point) - self.measured;
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let Some(mut j) = jacobian {
            let rotation: Matrix3<f64> = t.rotation.matrix();
            let info = self.sqrt_info.matrix();
            j.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(info * -rotation * hat(&self.point)));
            j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(info * rotation));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::{analytic_jacobian, numeric_jacobian};
    use crate::lie::{LieGroup, laws};
    use crate::variable::Values;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn jacobian_matches_numeric(a in laws::arb_se3(), b in laws::arb_se3()) {
            let mut values = Values::new();
            let pose = Se3::exp(&a);
            let k = values.insert(pose);
            let point = Vector3::new(b[0], b[1], b[2]) * 3.0;
            let info = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
            let f = PositionPrior::new(
                k,
                point,
                pose.act(&point) + Vector3::new(b[3], b[4], b[5]),
                SqrtInformation::from_information(&info, "p").unwrap(),
            );
            let an = analytic_jacobian(&f, &values).unwrap();
            let nu = numeric_jacobian(&f, &values).unwrap();
            prop_assert!((an - &nu).amax() < 1e-6 * (1.0 + nu.amax()));
        }
    }

    /// At the pose that carries the point onto the measurement the residual is zero; moved
    /// by 1 m along x it is the whitened 1 m.
    #[test]
    fn residual_is_the_whitened_position_error() {
        let mut values = Values::new();
        let pose = Se3::exp(&nalgebra::Vector6::new(0.1, -0.2, 0.3, 1.0, 2.0, 3.0));
        let k = values.insert(pose);
        let point = Vector3::new(0.0, 0.0, 0.1);
        let sqrt_info = SqrtInformation::from_sigmas(&Vector3::repeat(0.5), "p").unwrap();
        let mut r = [0.0; 3];
        let exact = PositionPrior::new(k, point, pose.act(&point), sqrt_info);
        exact
            .evaluate(&Vars::new(&values, exact.keys()), &mut r, None)
            .unwrap();
        assert!(r.iter().all(|x| x.abs() < 1e-12));
        let off = PositionPrior::new(k, point, pose.act(&point) - Vector3::x(), sqrt_info);
        off.evaluate(&Vars::new(&values, off.keys()), &mut r, None)
            .unwrap();
        assert!((r[0] - 2.0).abs() < 1e-12 && r[1].abs() < 1e-12 && r[2].abs() < 1e-12);
    }
}
