//! The least-squares factor of a NIST problem: all observations in one residual vector.

use super::model::{MAX_PARAMETERS, Model};
use super::problem::Problem;
use crate::factor::{EvalError, EvalResult, Factor, JacobianOut, Vars};
use crate::variable::{Key, VariableId};
use nalgebra::SVector;

/// The residuals `r_i = y_i − f(x_i; b)` of every observation of a problem, over one parameter
/// variable `b ∈ Rᴺ` (`N` = the model's parameter count), so the cost `½ Σ r_i²` is half the
/// residual sum of squares NIST certifies.
#[derive(Debug, Clone)]
pub struct RegressionFactor<const N: usize> {
    keys: [VariableId; 1],
    model: Model,
    /// The model's response of each observation (`ln y` for Nelson).
    responses: Vec<f64>,
    /// The predictors of each observation.
    predictors: Vec<Vec<f64>>,
}

impl<const N: usize> RegressionFactor<N> {
    /// The factor of `problem` on the parameter variable `parameters`. `N` must be the model's
    /// parameter count (checked when evaluating).
    pub fn new(problem: &Problem, parameters: Key<SVector<f64, N>>) -> Self {
        Self {
            keys: [parameters.id()],
            model: problem.model,
            responses: problem
                .observations
                .iter()
                .map(|o| problem.model.response(o.y))
                .collect(),
            predictors: problem.observations.iter().map(|o| o.x.clone()).collect(),
        }
    }
}

impl<const N: usize> Factor for RegressionFactor<N> {
    fn keys(&self) -> &[VariableId] {
        &self.keys
    }

    fn residual_dim(&self) -> usize {
        self.responses.len()
    }

    fn evaluate(
        &self,
        vars: &Vars<'_>,
        out: &mut [f64],
        mut jacobian: JacobianOut<'_>,
    ) -> EvalResult {
        if N != self.model.num_parameters() {
            return Err(EvalError(format!(
                "{:?} has {} parameters, the variable {N}",
                self.model,
                self.model.num_parameters()
            )));
        }
        let b = vars.get::<SVector<f64, N>>(0)?;
        let mut gradient = [0.0; MAX_PARAMETERS];
        for (i, (y, x)) in self.responses.iter().zip(&self.predictors).enumerate() {
            out[i] = y - self.model.evaluate(x, b.as_slice(), &mut gradient[..N]);
            if let Some(j) = jacobian.as_mut() {
                for (k, g) in gradient[..N].iter().enumerate() {
                    j[(i, k)] = -g;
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
    use crate::nist::model::PROBLEMS;
    use crate::nist::problem::{Observation, Parameter};
    use crate::variable::Values;

    /// A test point for each model: parameters of moderate size (so the fixed central-difference
    /// step of `numeric_jacobian` is accurate) and predictors inside the model's domain.
    fn test_point(model: Model) -> (Vec<f64>, Vec<Vec<f64>>) {
        let x1 = |xs: &[f64]| xs.iter().map(|&x| vec![x]).collect::<Vec<_>>();
        let xs = [0.3, 1.1, 2.4, 3.7];
        let b: &[f64] = match model {
            Model::ExponentialRise => &[2.4, 0.55],
            Model::Chwirut => &[0.19, 0.61, 1.3],
            Model::DanWood => &[0.77, 3.9],
            Model::Enso => &[10.5, 3.1, 0.53, 4.4, -1.6, 0.5, 2.7, -0.2, 1.3],
            Model::Eckerle4 => &[1.55, 0.9, 2.0],
            Model::Gauss => &[1.2, 0.31, 1.0, 1.1, 0.8, 0.7, 2.9, 0.6],
            Model::RationalCubic => &[1.08, -0.12, 0.04, -0.01, -0.05, 0.24, -0.12],
            Model::RationalQuadratic => &[1.67, -0.14, 0.26, -0.1, 0.2],
            Model::Lanczos => &[0.09, 1.1, 0.8, 2.9, 1.5, 5.0],
            Model::Mgh09 => &[0.19, 0.19, 0.12, 0.14],
            Model::Mgh10 => &[0.56, 6.1, 3.4],
            Model::Mgh17 => &[0.37, 1.9, -1.5, 0.69, 1.3],
            Model::Misra1b => &[3.4, 0.5],
            Model::Misra1c => &[6.4, 0.44],
            Model::Misra1d => &[4.4, 0.4],
            Model::Nelson => &[2.6, 0.56, 0.17],
            Model::Rat42 => &[0.72, 2.6, 0.67],
            Model::Rat43 => &[0.7, 3.5, 0.9, 1.3],
            Model::Roszman1 => &[0.2, -0.6, 1.2, -1.8],
            Model::Bennett5 => &[-2.5, 4.7, 0.93],
        };
        let x = if model == Model::Nelson {
            vec![
                vec![1.0, 1.8],
                vec![2.0, 2.5],
                vec![8.0, 3.0],
                vec![16.0, 0.5],
            ]
        } else {
            x1(&xs)
        };
        (b.to_vec(), x)
    }

    fn problem(name: &str, model: Model, b: &[f64], x: Vec<Vec<f64>>) -> Problem {
        Problem {
            name: name.into(),
            model_text: String::new(),
            model,
            parameters: b
                .iter()
                .enumerate()
                .map(|(k, &v)| Parameter {
                    name: format!("b{}", k + 1),
                    starts: [v, v],
                    certified: v,
                    standard_deviation: 1.0,
                })
                .collect(),
            residual_sum_of_squares: 0.0,
            observations: x
                .into_iter()
                .enumerate()
                .map(|(i, x)| Observation {
                    y: 1.0 + i as f64,
                    x,
                })
                .collect(),
        }
    }

    fn check<const N: usize>(name: &str, model: Model) {
        let (b, x) = test_point(model);
        let p = problem(name, model, &b, x);
        let mut values = Values::new();
        let key = values.insert(SVector::<f64, N>::from_column_slice(&b));
        let factor = RegressionFactor::new(&p, key);
        let analytic = analytic_jacobian(&factor, &values).unwrap();
        let numeric = numeric_jacobian(&factor, &values).unwrap();
        assert_eq!(analytic.shape(), (4, N), "{name}");
        for (a, n) in analytic.iter().zip(numeric.iter()) {
            assert!(
                (a - n).abs() <= 1e-7 * (1.0 + a.abs()),
                "{name}: analytic {a} vs numeric {n}\n{analytic}\n{numeric}"
            );
        }
        // The residual is y − f: zero exactly at a model-generated response.
        let mut r = vec![0.0; 4];
        factor
            .evaluate(&Vars::new(&values, factor.keys()), &mut r, None)
            .unwrap();
        let mut g = [0.0; MAX_PARAMETERS];
        let f0 = model.evaluate(&p.observations[0].x, &b, &mut g[..N]);
        assert_eq!(r[0], model.response(1.0) - f0, "{name}");
    }

    #[test]
    fn analytic_jacobians_match_central_differences() {
        for (name, model) in PROBLEMS {
            let n = model.num_parameters();
            for_parameter_count!(n, check(name, model), panic!("{name}: {n} parameters"));
        }
    }

    #[test]
    fn wrong_dimension_is_an_error() {
        let (b, x) = test_point(Model::Misra1b);
        let p = problem("Misra1b", Model::Misra1b, &b, x);
        let mut values = Values::new();
        let key = values.insert(SVector::<f64, 3>::new(1.0, 2.0, 3.0));
        let factor = RegressionFactor::new(&p, key);
        assert!(analytic_jacobian(&factor, &values).is_err());
    }
}
