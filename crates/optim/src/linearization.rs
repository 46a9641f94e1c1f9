//! Evaluation of all factors at given values: residuals, Jacobians and robust reweighting.
//! Factors are evaluated in parallel (rayon, `parallel` feature) into per-factor buffers, so the
//! result does not depend on the number of threads.

use crate::factor::{EvalError, Vars};
use crate::graph::FactorGraph;
use crate::linear::{FactorLayout, Layout};
use crate::variable::Values;
use nalgebra::DMatrixViewMut;

/// Residual and Jacobian buffers of every factor.
pub(crate) struct Linearization {
    residual_offsets: Vec<usize>,
    jacobian_offsets: Vec<usize>,
    residuals: Vec<f64>,
    jacobians: Vec<f64>,
    costs: Vec<f64>,
}

/// A factor that failed to evaluate, with its index.
pub(crate) struct FactorFailure {
    pub factor: usize,
    pub error: EvalError,
}

impl From<FactorFailure> for crate::Error {
    fn from(f: FactorFailure) -> Self {
        crate::Error::Evaluation {
            factor: f.factor,
            message: f.error.0,
        }
    }
}

impl Linearization {
    pub fn new(layout: &Layout) -> Self {
        let mut residual_offsets = Vec::with_capacity(layout.factors.len() + 1);
        let mut jacobian_offsets = Vec::with_capacity(layout.factors.len() + 1);
        let (mut r, mut j) = (0, 0);
        for f in &layout.factors {
            residual_offsets.push(r);
            jacobian_offsets.push(j);
            r += f.residual_dim;
            j += f.residual_dim * f.jacobian_cols;
        }
        residual_offsets.push(r);
        jacobian_offsets.push(j);
        Self {
            residual_offsets,
            jacobian_offsets,
            residuals: vec![0.0; r],
            jacobians: vec![0.0; j],
            costs: vec![0.0; layout.factors.len()],
        }
    }

    /// The whitened (and robustly reweighted) residual of factor `i`.
    pub fn residual(&self, i: usize) -> &[f64] {
        &self.residuals[self.residual_offsets[i]..self.residual_offsets[i + 1]]
    }

    /// The Jacobian of factor `i` (column-major, one row per residual entry).
    pub fn jacobian(&self, i: usize) -> &[f64] {
        &self.jacobians[self.jacobian_offsets[i]..self.jacobian_offsets[i + 1]]
    }

    /// The total cost `Σ ½ ρ(‖r‖²)` at `values`, without Jacobians.
    pub fn cost(
        &mut self,
        graph: &FactorGraph,
        values: &Values,
        parallel: bool,
    ) -> Result<f64, FactorFailure> {
        self.evaluate(graph, None, values, parallel)
    }

    /// Evaluates residuals and Jacobians at `values`; returns the cost.
    pub fn linearize(
        &mut self,
        graph: &FactorGraph,
        layout: &Layout,
        values: &Values,
        parallel: bool,
    ) -> Result<f64, FactorFailure> {
        self.evaluate(graph, Some(layout), values, parallel)
    }

    fn evaluate(
        &mut self,
        graph: &FactorGraph,
        layout: Option<&Layout>,
        values: &Values,
        parallel: bool,
    ) -> Result<f64, FactorFailure> {
        let factors = graph.factors();
        let layouts = layout.map(|l| &l.factors[..]);
        let tasks = self.buffers(layout.is_some());
        let run = |(i, r, j, cost): (usize, &mut [f64], &mut [f64], &mut f64)| {
            evaluate_one(factors, layouts, values, i, r, j, cost)
        };
        crate::parallel::try_for_each(tasks, parallel, run)?;
        Ok(self.costs.iter().sum())
    }

    /// Every factor's index with its residual, Jacobian (empty without `with_jacobian`) and
    /// cost buffers.
    fn buffers(
        &mut self,
        with_jacobian: bool,
    ) -> impl Iterator<Item = (usize, &mut [f64], &mut [f64], &mut f64)> + Send {
        let (mut residuals, mut jacobians) = (&mut self.residuals[..], &mut self.jacobians[..]);
        let (residual_offsets, jacobian_offsets) = (&self.residual_offsets, &self.jacobian_offsets);
        self.costs.iter_mut().enumerate().map(move |(i, cost)| {
            let rlen = residual_offsets[i + 1] - residual_offsets[i];
            let (r, rest) = std::mem::take(&mut residuals).split_at_mut(rlen);
            residuals = rest;
            let jlen = if with_jacobian {
                jacobian_offsets[i + 1] - jacobian_offsets[i]
            } else {
                0
            };
            let (j, rest) = std::mem::take(&mut jacobians).split_at_mut(jlen);
            jacobians = rest;
            (i, r, j, cost)
        })
    }
}

/// Evaluates factor `i`, applies its robust kernel to residual and Jacobian, stores its cost.
fn evaluate_one(
    factors: &[crate::graph::GraphFactor],
    layouts: Option<&[FactorLayout]>,
    values: &Values,
    i: usize,
    residual: &mut [f64],
    jacobian: &mut [f64],
    cost: &mut f64,
) -> Result<(), FactorFailure> {
    let f = &factors[i];
    let vars = Vars::new(values, f.factor.keys());
    let jac = layouts
        .map(|l| DMatrixViewMut::from_slice(jacobian, l[i].residual_dim, l[i].jacobian_cols));
    f.factor
        .evaluate(&vars, residual, jac)
        .map_err(|error| FactorFailure { factor: i, error })?;
    let s: f64 = residual.iter().map(|x| x * x).sum();
    if !s.is_finite() {
        return Err(FactorFailure {
            factor: i,
            error: EvalError("residual is not finite".into()),
        });
    }
    *cost = 0.5 * s;
    // Without short-circuit, so that the check is vectorised.
    if layouts.is_some() && !jacobian.iter().fold(true, |ok, x| ok & x.is_finite()) {
        return Err(FactorFailure {
            factor: i,
            error: EvalError("Jacobian is not finite".into()),
        });
    }
    if let Some(kernel) = f.kernel {
        let [rho, d_rho] = kernel.evaluate(s);
        *cost = 0.5 * rho;
        let w = d_rho.sqrt();
        residual.iter_mut().for_each(|x| *x *= w);
        if layouts.is_some() {
            jacobian.iter_mut().for_each(|x| *x *= w);
        }
    }
    Ok(())
}
