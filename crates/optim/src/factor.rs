//! The [`Factor`] trait, the variable view a factor evaluates on, and numeric differentiation.

use crate::variable::{DynVariable, Values, Variable, VariableId};
use nalgebra::{DMatrix, DMatrixViewMut};
use std::fmt;

/// Why a factor could not be evaluated (for example a point behind the camera). During the
/// optimisation such a trial step is rejected, as Ceres does; at the initial values it is an
/// error.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalError(pub String);

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The values of a factor's variables, in the order of [`Factor::keys`].
#[derive(Clone, Copy)]
pub struct Vars<'a> {
    values: &'a Values,
    keys: &'a [VariableId],
    /// A perturbed value standing in for key `.0` (numeric differentiation).
    replaced: Option<(usize, &'a dyn DynVariable)>,
}

impl<'a> Vars<'a> {
    /// The view of `keys` in `values`.
    pub fn new(values: &'a Values, keys: &'a [VariableId]) -> Self {
        Self {
            values,
            keys,
            replaced: None,
        }
    }

    /// The same view with the `k`-th variable replaced by `value`.
    pub fn with_replaced(self, k: usize, value: &'a dyn DynVariable) -> Self {
        Self {
            replaced: Some((k, value)),
            ..self
        }
    }

    /// The type-erased `k`-th variable.
    pub fn get_dyn(&self, k: usize) -> Result<&'a dyn DynVariable, EvalError> {
        if let Some((r, v)) = self.replaced
            && r == k
        {
            return Ok(v);
        }
        let id = self
            .keys
            .get(k)
            .ok_or_else(|| EvalError(format!("factor has no variable #{k}")))?;
        self.values
            .get_dyn(*id)
            .ok_or_else(|| EvalError(format!("variable {} does not exist", id.0)))
    }

    /// The `k`-th variable as a `V`.
    pub fn get<V: Variable>(&self, k: usize) -> Result<&'a V, EvalError> {
        let v = self.get_dyn(k)?;
        v.as_any().downcast_ref::<V>().ok_or_else(|| {
            EvalError(format!(
                "variable #{k} is a {}, the factor expects a {}",
                v.type_name(),
                std::any::type_name::<V>()
            ))
        })
    }

    /// Number of variables of the factor.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether the factor has no variables.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }
}

/// A term `½ ρ(‖r(x)‖²)` of the objective. The residual is already whitened (multiplied by the
/// square root of its information matrix), so the solver sees unit-covariance residuals.
pub trait Factor: Send + Sync {
    /// The variables this factor depends on, in the order of the Jacobian's column blocks.
    fn keys(&self) -> &[VariableId];
    /// Dimension of the residual.
    fn residual_dim(&self) -> usize;
    /// Writes the whitened residual into `out` and, if asked, its Jacobian with respect to the tangent
    /// perturbations of [`keys`](Self::keys) (rows: residual, columns: the variables' tangent
    /// coordinates one block after the other, including fixed variables).
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult;
}

/// Where [`Factor::evaluate`] writes the Jacobian: `None` when the solver asks for the residual
/// only.
pub type JacobianOut<'a> = Option<DMatrixViewMut<'a, f64>>;

/// The result of [`Factor::evaluate`].
pub type EvalResult = Result<(), EvalError>;

/// Central-difference step on each tangent coordinate.
const NUMERIC_STEP: f64 = 1e-6;

/// Jacobian of `residual` (a residual-only evaluation of the variables in `vars`) by central
/// differences on each tangent coordinate of each variable, written into `jacobian`.
fn central_differences(
    vars: &Vars<'_>,
    rows: usize,
    residual: impl Fn(&Vars<'_>, &mut [f64]) -> Result<(), EvalError>,
    mut jacobian: DMatrixViewMut<'_, f64>,
) -> Result<(), EvalError> {
    let (mut plus, mut minus) = (vec![0.0; rows], vec![0.0; rows]);
    let mut col = 0;
    for k in 0..vars.len() {
        let value = vars.get_dyn(k)?;
        let mut delta = vec![0.0; value.dim()];
        for i in 0..value.dim() {
            delta[i] = NUMERIC_STEP;
            let up = value.retract_boxed(&delta);
            delta[i] = -NUMERIC_STEP;
            let down = value.retract_boxed(&delta);
            delta[i] = 0.0;
            residual(&vars.with_replaced(k, &*up), &mut plus)?;
            residual(&vars.with_replaced(k, &*down), &mut minus)?;
            for r in 0..rows {
                jacobian[(r, col)] = (plus[r] - minus[r]) / (2.0 * NUMERIC_STEP);
            }
            col += 1;
        }
    }
    Ok(())
}

/// Columns of a factor's Jacobian: the sum of its variables' tangent dimensions.
fn jacobian_cols(vars: &Vars<'_>) -> Result<usize, EvalError> {
    (0..vars.len())
        .map(|k| vars.get_dyn(k).map(|v| v.dim()))
        .sum()
}

/// The Jacobian of any factor by central differences at `values`: the reference every
/// analytic Jacobian in the workspace is tested against.
pub fn numeric_jacobian(factor: &dyn Factor, values: &Values) -> Result<DMatrix<f64>, EvalError> {
    let vars = Vars::new(values, factor.keys());
    let cols = jacobian_cols(&vars)?;
    let rows = factor.residual_dim();
    let mut j = DMatrix::zeros(rows, cols);
    central_differences(
        &vars,
        rows,
        |v, r| factor.evaluate(v, r, None),
        j.as_view_mut(),
    )?;
    Ok(j)
}

/// The analytic Jacobian a factor reports at `values`.
pub fn analytic_jacobian(factor: &dyn Factor, values: &Values) -> Result<DMatrix<f64>, EvalError> {
    let vars = Vars::new(values, factor.keys());
    let cols = jacobian_cols(&vars)?;
    let mut j = DMatrix::zeros(factor.residual_dim(), cols);
    let mut r = vec![0.0; factor.residual_dim()];
    factor.evaluate(&vars, &mut r, Some(j.as_view_mut()))?;
    Ok(j)
}

/// A factor from a residual function alone, differentiated numerically: for prototyping a
/// model before writing its analytic Jacobian.
pub struct NumericFactor<F> {
    keys: Vec<VariableId>,
    dim: usize,
    residual: F,
}

impl<F> NumericFactor<F>
where
    F: Fn(&Vars<'_>, &mut [f64]) -> Result<(), EvalError> + Send + Sync,
{
    /// A factor on `keys` with a `dim`-dimensional whitened residual computed by `residual`.
    pub fn new(keys: Vec<VariableId>, dim: usize, residual: F) -> Self {
        Self {
            keys,
            dim,
            residual,
        }
    }
}

impl<F> Factor for NumericFactor<F>
where
    F: Fn(&Vars<'_>, &mut [f64]) -> Result<(), EvalError> + Send + Sync,
{
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }
    fn residual_dim(&self) -> usize {
        self.dim
    }
    fn evaluate(&self, vars: &Vars<'_>, out: &mut [f64], jacobian: JacobianOut<'_>) -> EvalResult {
        (self.residual)(vars, out)?;
        match jacobian {
            Some(j) => central_differences(vars, self.dim, &self.residual, j),
            None => Ok(()),
        }
    }
}
