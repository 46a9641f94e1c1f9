//! The relative-measurement factor of pose graphs.

use crate::factor::{EvalResult, Factor, JacobianOut, Vars};
use crate::lie::LieGroup;
use crate::noise::SqrtInformation;
use crate::variable::{Key, Variable, VariableId};
use nalgebra::SMatrix;

/// A measurement `Z` of `X_i⁻¹ · X_j` with residual `r = Log(Z⁻¹ · X_i⁻¹ · X_j)`, exactly GTSAM's
/// `BetweenFactor`. Jacobians: `∂r/∂δ_j = Jr⁻¹(r)`, `∂r/∂δ_i = −Jr⁻¹(r) · Ad(X_j⁻¹ X_i)`.
#[derive(Debug, Clone)]
pub struct Between<G, const N: usize> {
    keys: [VariableId; 2],
    measured_inverse: G,
    sqrt_info: SqrtInformation<N>,
}

impl<G: LieGroup<N> + Variable, const N: usize> Between<G, N> {
    /// A factor between `i` and `j` measuring `measured` with the given noise.
    pub fn new(i: Key<G>, j: Key<G>, measured: &G, sqrt_info: SqrtInformation<N>) -> Self {
        Self {
            keys: [i.id(), j.id()],
            measured_inverse: measured.inverse(),
            sqrt_info,
        }
    }

    /// The measured relative element `Z`.
    pub fn measured(&self) -> G {
        self.measured_inverse.inverse()
    }

    /// The noise model.
    pub fn sqrt_information(&self) -> &SqrtInformation<N> {
        &self.sqrt_info
    }
}

impl<G: LieGroup<N> + Variable, const N: usize> Factor for Between<G, N> {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        N
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let xi = vars.get::<G>(0)?;
        let xj = vars.get::<G>(1)?;
        let xij = xi.between(xj);
        let r = self.measured_inverse.compose(&xij).log();
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let Some(mut j) = jacobian {
            let jr_inv = self.sqrt_info.matrix() * G::right_jacobian_inverse(&r);
            let ad = xij.inverse().adjoint();
            let ji: SMatrix<f64, N, N> = -jr_inv * ad;
            j.fixed_view_mut::<N, N>(0, 0).copy_from(&ji);
            j.fixed_view_mut::<N, N>(0, N).copy_from(&jr_inv);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::{analytic_jacobian, numeric_jacobian};
    use crate::lie::{Se2, Se3, Sim3, So3, laws};
    use crate::variable::Values;
    use nalgebra::SVector;
    use proptest::prelude::*;

    fn check<G: LieGroup<N> + Variable, const N: usize>(a: G, b: G, z: G) {
        let mut values = Values::new();
        let (i, j) = (values.insert(a), values.insert(b));
        let info = SMatrix::<f64, N, N>::from_fn(|r, c| if r == c { 2.0 + r as f64 } else { 0.1 });
        let f = Between::new(
            i,
            j,
            &z,
            SqrtInformation::from_information(&info, "t").unwrap(),
        );
        let an = analytic_jacobian(&f, &values).unwrap();
        let nu = numeric_jacobian(&f, &values).unwrap();
        assert!(
            (&an - &nu).amax() < 1e-6 * (1.0 + nu.amax()),
            "{an} vs {nu}"
        );
    }

    fn near<const N: usize>(xi: SVector<f64, N>, scale: f64) -> SVector<f64, N> {
        xi * scale
    }

    proptest! {
        #[test]
        fn se3_jacobians(a in laws::arb_se3(), b in laws::arb_se3(), e in laws::arb_se3()) {
            let (xa, xb) = (Se3::exp(&a), Se3::exp(&b));
            check(xa, xb, xa.between(&xb).plus(&near(e, 0.2)));
        }

        #[test]
        fn se2_jacobians(a in laws::arb_se2(), b in laws::arb_se2(), e in laws::arb_se2()) {
            let (xa, xb) = (Se2::exp(&a), Se2::exp(&b));
            check(xa, xb, xa.between(&xb).plus(&near(e, 0.2)));
        }

        #[test]
        fn sim3_and_so3_jacobians(a in laws::arb_sim3(), b in laws::arb_sim3(), e in laws::arb_sim3()) {
            let (xa, xb) = (Sim3::exp(&a), Sim3::exp(&b));
            check(xa, xb, xa.between(&xb).plus(&near(e, 0.2)));
            let (ra, rb) = (So3::exp(&a.fixed_rows::<3>(0).into()), So3::exp(&b.fixed_rows::<3>(0).into()));
            check(ra, rb, ra.between(&rb).plus(&near(e.fixed_rows::<3>(0).into(), 0.2)));
        }
    }
}
