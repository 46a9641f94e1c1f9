//! Marginal covariances of chosen variables at the current values: blocks of `(JᵀJ)⁻¹`, the
//! Laplace approximation GTSAM's `Marginals` computes.

use crate::error::{Error, Result};
use crate::graph::FactorGraph;
use crate::linear::{Layout, NormalEquations, Storage};
use crate::linearization::Linearization;
use crate::variable::VariableId;
use nalgebra::DMatrix;

/// The covariance (in the variable's tangent space at its current value) of each variable in
/// `ids`. A fixed variable has a zero covariance. Fails with [`Error::Singular`] when the
/// problem does not constrain all free variables.
pub fn marginal_covariances(graph: &FactorGraph, ids: &[VariableId]) -> Result<Vec<DMatrix<f64>>> {
    let layout = Layout::new(graph, false, Storage::automatic)?;
    let mut lin = Linearization::new(&layout);
    lin.linearize(graph, &layout, graph.values(), false)?;
    let mut equations = NormalEquations::new(&layout, false)?;
    equations.assemble(&layout, &lin, false);
    let chol = equations
        .factorize_undamped(&layout)
        .map_err(|_| Error::Singular)?;
    let mut column = vec![0.0; layout.dim];
    ids.iter()
        .map(|id| {
            let value = graph
                .values()
                .get_dyn(*id)
                .ok_or_else(|| Error::InvalidFactor {
                    factor: 0,
                    message: format!("variable {} does not exist", id.0),
                })?;
            let d = value.dim();
            let mut cov = DMatrix::zeros(d, d);
            if let Some(offset) = layout.offsets[id.0] {
                for j in 0..d {
                    column.iter_mut().for_each(|x| *x = 0.0);
                    column[offset + j] = 1.0;
                    chol.solve_in_place(&mut column);
                    for i in 0..d {
                        cov[(i, j)] = column[offset + i];
                    }
                }
            }
            Ok(cov)
        })
        .collect()
}
