//! A prior on one variable.

use crate::factor::{EvalResult, Factor, JacobianOut, Vars};
use crate::lie::LieGroup;
use crate::noise::SqrtInformation;
use crate::variable::{Key, Variable, VariableId};

/// A measurement `Z` of `X` with residual `r = Log(Z⁻¹ · X)` and Jacobian `Jr⁻¹(r)` (GTSAM's
/// `PriorFactor`). On vectors it is the plain difference `X − Z`.
#[derive(Debug, Clone)]
pub struct Prior<G, const N: usize> {
    keys: [VariableId; 1],
    measured_inverse: G,
    sqrt_info: SqrtInformation<N>,
}

impl<G: LieGroup<N> + Variable, const N: usize> Prior<G, N> {
    /// A prior `measured` on `key` with the given noise.
    pub fn new(key: Key<G>, measured: &G, sqrt_info: SqrtInformation<N>) -> Self {
        Self {
            keys: [key.id()],
            measured_inverse: measured.inverse(),
            sqrt_info,
        }
    }
}

impl<G: LieGroup<N> + Variable, const N: usize> Factor for Prior<G, N> {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        N
    }

    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        let x = vars.get::<G>(0)?;
        let r = self.measured_inverse.compose(x).log();
        out.copy_from_slice(self.sqrt_info.whiten(&r).as_slice());
        if let Some(mut j) = jacobian {
            j.fixed_view_mut::<N, N>(0, 0)
                .copy_from(&(self.sqrt_info.matrix() * G::right_jacobian_inverse(&r)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::factor::{analytic_jacobian, numeric_jacobian};
    use crate::lie::{Se3, laws};
    use crate::variable::Values;
    use nalgebra::Vector6;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn jacobian_matches_numeric(a in laws::arb_se3(), b in laws::arb_se3()) {
            let mut values = Values::new();
            let k = values.insert(Se3::exp(&a));
            let f = Prior::new(k, &Se3::exp(&a).plus(&(b * 0.3)), SqrtInformation::from_sigmas(&Vector6::repeat(0.5), "p").unwrap());
            let an = analytic_jacobian(&f, &values).unwrap();
            let nu = numeric_jacobian(&f, &values).unwrap();
            prop_assert!((an - &nu).amax() < 1e-6 * (1.0 + nu.amax()));
        }
    }
}
