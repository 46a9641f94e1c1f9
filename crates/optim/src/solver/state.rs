//! One Levenberg-Marquardt (or Gauss-Newton) solve as named steps on its working state.

use super::options::{Algorithm, LinearSolver, SolverOptions};
use super::summary::{IterationSummary, Termination};
use crate::error::Result;
use crate::graph::FactorGraph;
use crate::linear::{Layout, NormalEquations, damping, dot};
use crate::linearization::Linearization;
use crate::variable::Values;
use std::time::{Duration, Instant};

/// Damping of the retry after an undamped (Gauss-Newton, or `initial_lambda = 0`) step failed.
const RETRY_LAMBDA: f64 = 1e-6;

/// Largest damping for which the last step of a converging solve is taken without factorising
/// the matrix again: the last factorisation `F` is then the matrix to about this relative
/// precision. Once a step decreases the cost by at most √(function tolerance) relative,
/// quadratic convergence makes the next decrease about the tolerance, and the matrix barely
/// changes: `F` predicts the next step and its decrease `½ gᵀF⁻¹g`. If that is within the
/// tolerance, the step is the last one, at the price of a triangular solve instead of a
/// factorisation. (Earlier in the solve, the gradient of the new point reaches the soft modes
/// where `F` and the new matrix differ most: such a step's prediction is off by orders of
/// magnitude.)
const LAST_STEP_MAX_LAMBDA: f64 = 1e-3;

/// The max-norm of a gradient or a step.
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Everything one solve carries from iteration to iteration.
pub(super) struct SolveState<'a> {
    options: &'a SolverOptions,
    graph: &'a FactorGraph,
    layout: Layout,
    /// The linearisation at `current`.
    lin: Linearization,
    /// The linearisation at `candidate`, made with its cost so that an accepted step needs no
    /// second evaluation of the factors; valid when `trial_linearized`.
    trial: Linearization,
    trial_linearized: bool,
    /// Cost at `candidate`.
    candidate_cost: f64,
    equations: NormalEquations,
    /// The point the normal equations were assembled at.
    current: Values,
    /// The trial point `current ⊕ step` (the previous point once a step was accepted).
    candidate: Values,
    step: Vec<f64>,
    /// Cost at `current`.
    cost: f64,
    /// Damping `λ` (relative to the diagonal of `JᵀJ`); 0 for Gauss-Newton.
    lambda: f64,
    /// Nielsen's growth factor of `λ` over consecutive rejections.
    nu: f64,
    /// Relative cost decrease of the last step if it was accepted, else infinity.
    last_decrease: f64,
}

impl<'a> SolveState<'a> {
    /// Linearises at the graph's values and assembles the first normal equations.
    pub fn new(options: &'a SolverOptions, graph: &'a FactorGraph) -> Result<Self> {
        let layout = Layout::new(graph, options.schur, |dim| {
            options.linear_solver.storage(dim)
        })?;
        let mut lin = Linearization::new(&layout);
        let trial = Linearization::new(&layout);
        let cost = lin.linearize(graph, &layout, graph.values(), options.parallel)?;
        let iterative = options.linear_solver == LinearSolver::Iterative;
        let mut equations = NormalEquations::new(&layout, iterative)?;
        equations.assemble(&layout, &lin, options.parallel);
        let current = graph.values().clone();
        let candidate = current.clone();
        let lambda = if options.algorithm == Algorithm::GaussNewton {
            0.0
        } else {
            options.initial_lambda
        };
        let step = vec![0.0; layout.dim];
        Ok(Self {
            options,
            graph,
            layout,
            lin,
            trial,
            trial_linearized: false,
            candidate_cost: cost,
            equations,
            current,
            candidate,
            step,
            cost,
            lambda,
            nu: 2.0,
            last_decrease: f64::INFINITY,
        })
    }

    /// Cost at the current point.
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// Number of unknowns of the linear system.
    pub fn num_unknowns(&self) -> usize {
        self.layout.dim
    }

    /// The current point: the solution once the iterations stopped.
    pub fn into_values(self) -> Values {
        self.current
    }

    /// One iteration, recorded in `records` (except when a tolerance on the gradient or the
    /// step stops the solve before a step is tried); returns why the solve stops, if it does.
    pub fn iterate(
        &mut self,
        iteration: usize,
        records: &mut Vec<IterationSummary>,
    ) -> Option<Termination> {
        let iter_start = Instant::now();
        let gradient_max_norm = max_abs(&self.equations.gradient);
        if gradient_max_norm <= self.options.gradient_tolerance {
            return Some(Termination::GradientTolerance);
        }
        let mut record = IterationSummary {
            iteration,
            cost: self.cost,
            cost_change: 0.0,
            gradient_max_norm,
            step_max_norm: 0.0,
            lambda: self.lambda,
            accepted: false,
            factorized: true,
            linear_solver_time: Duration::ZERO,
            time: Duration::ZERO,
        };
        let solve_start = Instant::now();
        let termination = if self.try_last_step(&mut record, solve_start) {
            Some(Termination::FunctionTolerance)
        } else {
            let solved = self.solve_damped_system();
            record.linear_solver_time = solve_start.elapsed();
            let mut predicted = 0.0;
            if solved {
                record.step_max_norm = max_abs(&self.step);
                if record.step_max_norm <= self.options.parameter_tolerance {
                    return Some(Termination::ParameterTolerance);
                }
                predicted = self.predicted_decrease();
                if self.evaluate_step(&mut record, predicted) {
                    record.time = iter_start.elapsed();
                    records.push(record);
                    return Some(Termination::FunctionTolerance);
                }
            }
            if record.accepted {
                self.adopt_trial_linearization(&mut record);
            }
            self.update_damping(&mut record, predicted, solved)
        };
        record.time = iter_start.elapsed();
        records.push(record);
        termination
    }

    /// The last step of a converging solve, solved with the previous factorisation (see
    /// [`LAST_STEP_MAX_LAMBDA`]): taken, and the solve ends, when the decrease it predicts is
    /// within the function tolerance; `false` (nothing changed but `step`) when the solve is
    /// not there yet or the prediction is larger.
    fn try_last_step(&mut self, record: &mut IterationSummary, solve_start: Instant) -> bool {
        let tolerance = self.options.function_tolerance;
        if !(self.last_decrease <= tolerance.sqrt()
            && self.lambda <= LAST_STEP_MAX_LAMBDA
            && self
                .equations
                .solve_with_last_factor(&self.layout, &mut self.step))
        {
            return false;
        }
        // F δ = −g: the factorised model predicts the decrease −gᵀδ − ½ δᵀFδ = −½ gᵀδ.
        let predicted = -0.5 * dot(&self.step, &self.equations.gradient);
        if !(self.step.iter().all(|s| s.is_finite()) && predicted <= tolerance * self.cost) {
            return false;
        }
        record.factorized = false;
        record.linear_solver_time = solve_start.elapsed();
        record.step_max_norm = max_abs(&self.step);
        if let Some(new_cost) = self.trial_cost(false)
            && new_cost < self.cost
        {
            record.cost_change = self.cost - new_cost;
            record.accepted = true;
            record.cost = new_cost;
            self.cost = new_cost;
            std::mem::swap(&mut self.current, &mut self.candidate);
        }
        true
    }

    /// Solves `(H + λD) δ = −g` into `step`; `false` when the matrix cannot be factorised or
    /// the step is not finite, both of which call for more damping.
    fn solve_damped_system(&mut self) -> bool {
        let factored = self
            .equations
            .solve(
                &self.layout,
                self.lambda,
                &mut self.step,
                self.options.parallel,
            )
            .is_ok();
        factored && self.step.iter().all(|s| s.is_finite())
    }

    /// The decrease `½ δᵀ(λDδ − g)` the quadratic model predicts for `step`: the yardstick of
    /// the actual decrease, for acceptance and for the damping update.
    fn predicted_decrease(&self) -> f64 {
        let equations = &self.equations;
        equations
            .diagonal
            .iter()
            .zip(&self.step)
            .zip(&equations.gradient)
            .map(|((&d, s), g)| 0.5 * s * (damping(self.lambda, d) * s - g))
            .sum()
    }

    /// Evaluates the cost at `current ⊕ step` and accepts the step (it becomes `current`) when
    /// both the cost and the model decrease. Returns whether the solve has converged: an
    /// accepted step that decreased the cost within the function tolerance, whose point then
    /// needs no linearisation.
    fn evaluate_step(&mut self, record: &mut IterationSummary, predicted: f64) -> bool {
        let Some(new_cost) = self.trial_cost(true) else {
            return false;
        };
        record.cost_change = self.cost - new_cost;
        if record.cost_change > 0.0 && predicted > 0.0 {
            record.accepted = true;
            std::mem::swap(&mut self.current, &mut self.candidate);
        }
        let converged =
            record.accepted && record.cost_change <= self.options.function_tolerance * self.cost;
        if converged {
            record.cost = new_cost;
            self.cost = new_cost;
        }
        converged
    }

    /// Writes `current ⊕ step` into `candidate` and returns its cost, `None` where a factor
    /// cannot be evaluated there (which rejects the step). With `linearize`, the factors'
    /// Jacobians there go into `trial` as well (when they are finite).
    fn trial_cost(&mut self, linearize: bool) -> Option<f64> {
        self.candidate
            .assign_retracted(&self.current, &self.layout.offsets, &self.step);
        let (graph, parallel) = (self.graph, self.options.parallel);
        let linearized = linearize
            && self
                .trial
                .linearize(graph, &self.layout, &self.candidate, parallel)
                .map(|cost| self.candidate_cost = cost)
                .is_ok();
        self.trial_linearized = linearized;
        if !linearized {
            self.candidate_cost = self.trial.cost(graph, &self.candidate, parallel).ok()?;
        }
        Some(self.candidate_cost)
    }

    /// Moves to the accepted point (now `current`) the linearisation made with its cost, and
    /// assembles the next normal equations. A point with a cost but no usable Jacobian cannot
    /// be stepped from: back to the previous point, whose equations still stand, and the step
    /// counts as rejected.
    fn adopt_trial_linearization(&mut self, record: &mut IterationSummary) {
        if !self.trial_linearized {
            std::mem::swap(&mut self.current, &mut self.candidate);
            record.accepted = false;
            return;
        }
        std::mem::swap(&mut self.lin, &mut self.trial);
        self.trial_linearized = false;
        self.cost = self.candidate_cost;
        let parallel = self.options.parallel;
        self.equations.assemble(&self.layout, &self.lin, parallel);
    }

    /// Nielsen's damping update: after an accepted step `λ` shrinks by how well the model
    /// predicted the decrease, after a rejected or singular one it grows geometrically.
    /// Returns [`Termination::NoProgress`] when no step can decrease the cost any more (`λ`
    /// beyond `1e32`, or a failed Gauss-Newton step).
    fn update_damping(
        &mut self,
        record: &mut IterationSummary,
        predicted: f64,
        solved: bool,
    ) -> Option<Termination> {
        let gauss_newton = self.options.algorithm == Algorithm::GaussNewton;
        if record.accepted {
            if gauss_newton {
                self.lambda = 0.0;
            } else {
                let rho = record.cost_change / predicted;
                self.lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
            }
            self.nu = 2.0;
            // Relative to the cost before the step (`record.cost` until the line below).
            self.last_decrease = record.cost_change / record.cost;
            record.cost = self.cost;
            return None;
        }
        self.last_decrease = f64::INFINITY;
        if gauss_newton && solved {
            return Some(Termination::NoProgress);
        }
        self.lambda = if self.lambda == 0.0 {
            self.options.initial_lambda.max(RETRY_LAMBDA)
        } else {
            self.lambda * self.nu
        };
        self.nu *= 2.0;
        (self.lambda > 1e32).then_some(Termination::NoProgress)
    }
}
