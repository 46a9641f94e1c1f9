//! Levenberg-Marquardt and Gauss-Newton on a [`FactorGraph`].

use crate::error::{Error, Result};
use crate::graph::FactorGraph;
use crate::linear::{Layout, NormalEquations, Storage, damping, dot};
use crate::linearization::Linearization;
use std::time::{Duration, Instant};

/// The nonlinear least-squares method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algorithm {
    /// Levenberg-Marquardt with Marquardt's diagonal scaling and Nielsen's damping update.
    LevenbergMarquardt,
    /// Undamped Gauss-Newton steps, accepted while the cost decreases; a singular system
    /// falls back to a damped step.
    GaussNewton,
}

/// How the normal equations are solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearSolver {
    /// Dense up to [`DENSE_LIMIT`] unknowns, sparse above.
    Auto,
    /// Dense Cholesky (nalgebra).
    Dense,
    /// faer's sparse Cholesky with AMD ordering, symbolic analysis reused across iterations.
    Sparse,
    /// Conjugate gradients with a block-Jacobi preconditioner on sparse storage: for camera
    /// systems too large to factorise (with [`FactorGraph::eliminate`] on the landmarks, this
    /// is Ceres's `ITERATIVE_SCHUR` with an explicit Schur complement).
    Iterative,
}

/// [`LinearSolver::Auto`] uses the dense solver up to this many unknowns.
pub const DENSE_LIMIT: usize = 150;

/// Settings of the solver. The defaults are Ceres's, except a tighter function tolerance (the
/// cost to 8 digits) and GTSAM's initial damping.
#[derive(Debug, Clone)]
pub struct SolverOptions {
    /// The method.
    pub algorithm: Algorithm,
    /// The linear solver.
    pub linear_solver: LinearSolver,
    /// Stop after this many iterations (accepted or not).
    pub max_iterations: usize,
    /// Stop when an accepted step decreases the cost by less than this fraction of it. Once a
    /// step decreased it by less than the square root of this, the next step is first solved
    /// with the last factorisation, and if it predicts a decrease within the tolerance, it is
    /// the last step (without the factorisation).
    pub function_tolerance: f64,
    /// Stop when the max-norm of the gradient `Jᵀr` falls to this.
    pub gradient_tolerance: f64,
    /// Stop when the max-norm of the step falls to this.
    pub parameter_tolerance: f64,
    /// Initial damping `λ` (relative to the diagonal of `JᵀJ`).
    pub initial_lambda: f64,
    /// Remove the variables marked by [`FactorGraph::eliminate`] with the Schur complement;
    /// `false` solves the full system instead (same steps, for comparison).
    pub schur: bool,
    /// Evaluate factors and reduce the system on rayon's thread pool (identical result to the
    /// serial path).
    pub parallel: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::LevenbergMarquardt,
            linear_solver: LinearSolver::Auto,
            max_iterations: 100,
            function_tolerance: 1e-8,
            gradient_tolerance: 1e-10,
            parameter_tolerance: 1e-8,
            initial_lambda: 1e-5,
            schur: true,
            parallel: cfg!(feature = "parallel"),
        }
    }
}

impl SolverOptions {
    /// Settings for pose graphs (and other problems that start in the basin of their minimum):
    /// Ceres's function tolerance and a damping of `1e-9` of the Hessian's diagonal. The slow,
    /// global bending modes of a long pose graph have eigenvalues far below that diagonal (about
    /// `diag / n²` for a chain of `n` poses); the default damping sits above them and costs one
    /// iteration per factor of three it must shrink (13 instead of 4 on parking-garage). A poor
    /// start costs only a few rejected steps, since Nielsen's rule raises `λ` geometrically.
    /// Bundle adjustment keeps the default: its larger first steps stay in the basin Ceres finds.
    pub fn pose_graph() -> Self {
        Self {
            function_tolerance: 1e-6,
            initial_lambda: 1e-9,
            ..Self::default()
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Relative cost decrease below `function_tolerance`.
    FunctionTolerance,
    /// Gradient max-norm below `gradient_tolerance`.
    GradientTolerance,
    /// Step max-norm below `parameter_tolerance`.
    ParameterTolerance,
    /// `max_iterations` reached.
    MaxIterations,
    /// No step decreases the cost any more (damping exhausted, or a Gauss-Newton step failed).
    NoProgress,
    /// Nothing to optimise (no free variable or no factor).
    NothingToDo,
}

/// One iteration as the caller can read it.
#[derive(Debug, Clone)]
pub struct IterationSummary {
    /// 0-based iteration number.
    pub iteration: usize,
    /// Cost after the iteration.
    pub cost: f64,
    /// Cost decrease of the trial step (negative if it increased the cost).
    pub cost_change: f64,
    /// Max-norm of the gradient at the start of the iteration.
    pub gradient_max_norm: f64,
    /// Max-norm of the trial step (0 if the system could not be factorised).
    pub step_max_norm: f64,
    /// Damping used for the trial step.
    pub lambda: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
    /// Whether the step came from a new factorisation (false for a last step solved with the
    /// previous iteration's factorisation, see [`SolverOptions::function_tolerance`]).
    pub factorized: bool,
    /// Time in factorisation and solve.
    pub linear_solver_time: Duration,
    /// Wall time of the whole iteration.
    pub time: Duration,
}

impl std::fmt::Display for IterationSummary {
    /// One line, as the examples print it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "iter {:3}  cost {:.6e}  |g| {:.2e}  |step| {:.2e}  lambda {:.1e}  {}  {:.1} ms \
             (linear solver {:.1} ms)",
            self.iteration,
            self.cost,
            self.gradient_max_norm,
            self.step_max_norm,
            self.lambda,
            if self.accepted {
                "accepted"
            } else {
                "rejected"
            },
            self.time.as_secs_f64() * 1e3,
            self.linear_solver_time.as_secs_f64() * 1e3
        )
    }
}

/// The outcome of a solve.
#[derive(Debug, Clone)]
pub struct SolverSummary {
    /// Cost at the initial values.
    pub initial_cost: f64,
    /// Cost at the returned values.
    pub final_cost: f64,
    /// Every iteration.
    pub iterations: Vec<IterationSummary>,
    /// Why it stopped.
    pub termination: Termination,
    /// Total wall time.
    pub total_time: Duration,
    /// Number of unknowns of the linear system.
    pub num_unknowns: usize,
}

impl std::fmt::Display for SolverSummary {
    /// Every iteration on its own line, then the outcome.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for it in &self.iterations {
            writeln!(f, "  {it}")?;
        }
        write!(
            f,
            "cost {:.6e} -> {:.6e} in {} iterations ({:?}), {:.3} s",
            self.initial_cost,
            self.final_cost,
            self.iterations.len(),
            self.termination,
            self.total_time.as_secs_f64()
        )
    }
}

impl SolverSummary {
    /// Number of accepted steps.
    pub fn accepted_steps(&self) -> usize {
        self.iterations.iter().filter(|i| i.accepted).count()
    }
}

/// The solver; holds only settings, so one can be reused for many problems.
#[derive(Debug, Clone, Default)]
pub struct Solver {
    /// Settings.
    pub options: SolverOptions,
}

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

impl Solver {
    /// A solver with the given settings.
    pub fn new(options: SolverOptions) -> Self {
        Self { options }
    }

    /// The storage chosen for a system of `dim` unknowns.
    fn storage(&self, dim: usize) -> Storage {
        match self.options.linear_solver {
            LinearSolver::Dense => Storage::Dense,
            LinearSolver::Sparse | LinearSolver::Iterative => Storage::Sparse,
            LinearSolver::Auto => Storage::automatic(dim),
        }
    }

    /// Minimises the graph's objective, leaving the solution in the graph's values. Fails if a
    /// factor cannot be evaluated at the initial values or an initial value is not finite.
    pub fn solve(&self, graph: &mut FactorGraph) -> Result<SolverSummary> {
        let start = Instant::now();
        let opts = &self.options;
        for (id, v) in graph.values().iter() {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    what: format!("initial value of variable {}", id.0),
                });
            }
        }
        let layout = Layout::new(graph, opts.schur, |dim| self.storage(dim))?;
        let mut lin = Linearization::new(&layout);
        let mut cost = lin.linearize(graph, &layout, graph.values(), opts.parallel)?;
        let iterative = opts.linear_solver == LinearSolver::Iterative;
        let mut equations = NormalEquations::new(&layout, iterative)?;
        equations.assemble(&layout, &lin, opts.parallel);
        let mut summary = SolverSummary {
            initial_cost: cost,
            final_cost: cost,
            iterations: Vec::new(),
            termination: Termination::NothingToDo,
            total_time: Duration::ZERO,
            num_unknowns: layout.dim,
        };
        if layout.dim == 0 || graph.num_factors() == 0 {
            summary.total_time = start.elapsed();
            return Ok(summary);
        }

        let mut current = graph.values().clone();
        let mut candidate = current.clone();
        let gauss_newton = opts.algorithm == Algorithm::GaussNewton;
        let mut lambda = if gauss_newton {
            0.0
        } else {
            opts.initial_lambda
        };
        let mut nu = 2.0;
        let mut step = vec![0.0; layout.dim];
        // Relative cost decrease of the last step if it was accepted.
        let mut last_decrease = f64::INFINITY;
        summary.termination = Termination::MaxIterations;

        for iteration in 0..opts.max_iterations {
            let iter_start = Instant::now();
            let gradient_max_norm = max_abs(&equations.gradient);
            if gradient_max_norm <= opts.gradient_tolerance {
                summary.termination = Termination::GradientTolerance;
                break;
            }
            let mut record = IterationSummary {
                iteration,
                cost,
                cost_change: 0.0,
                gradient_max_norm,
                step_max_norm: 0.0,
                lambda,
                accepted: false,
                factorized: true,
                linear_solver_time: Duration::ZERO,
                time: Duration::ZERO,
            };

            let solve_start = Instant::now();
            if last_decrease <= opts.function_tolerance.sqrt()
                && lambda <= LAST_STEP_MAX_LAMBDA
                && equations.solve_with_last_factor(&mut step)
            {
                // F δ = −g: the factorised model predicts the decrease −gᵀδ − ½ δᵀFδ = −½ gᵀδ.
                let predicted = -0.5 * dot(&step, &equations.gradient);
                if step.iter().all(|s| s.is_finite()) && predicted <= opts.function_tolerance * cost
                {
                    record.factorized = false;
                    record.linear_solver_time = solve_start.elapsed();
                    record.step_max_norm = max_abs(&step);
                    candidate.assign_retracted(&current, &layout.offsets, &step);
                    if let Ok(new_cost) = lin.cost(graph, &candidate, opts.parallel)
                        && new_cost < cost
                    {
                        record.cost_change = cost - new_cost;
                        record.accepted = true;
                        record.cost = new_cost;
                        cost = new_cost;
                        std::mem::swap(&mut current, &mut candidate);
                    }
                    record.time = iter_start.elapsed();
                    summary.iterations.push(record);
                    summary.termination = Termination::FunctionTolerance;
                    break;
                }
            }

            // Solve (H + λ D) δ = −g.
            let factored = equations
                .solve(&layout, lambda, &mut step, opts.parallel)
                .is_ok();
            record.linear_solver_time = solve_start.elapsed();

            let step_ok = factored && step.iter().all(|s| s.is_finite());
            let mut predicted = 0.0;
            if step_ok {
                record.step_max_norm = max_abs(&step);
                if record.step_max_norm <= opts.parameter_tolerance {
                    summary.termination = Termination::ParameterTolerance;
                    break;
                }
                candidate.assign_retracted(&current, &layout.offsets, &step);
                // Decrease predicted by the quadratic model: ½ δᵀ(λ D δ − g).
                predicted = equations
                    .diagonal
                    .iter()
                    .zip(&step)
                    .zip(&equations.gradient)
                    .map(|((&d, s), g)| 0.5 * s * (damping(lambda, d) * s - g))
                    .sum();
                if let Ok(new_cost) = lin.cost(graph, &candidate, opts.parallel) {
                    record.cost_change = cost - new_cost;
                    if record.cost_change > 0.0 && predicted > 0.0 {
                        record.accepted = true;
                        std::mem::swap(&mut current, &mut candidate);
                    }
                    if record.accepted && record.cost_change <= opts.function_tolerance * cost {
                        // Converged: the new point needs no linearisation.
                        record.cost = new_cost;
                        cost = new_cost;
                        record.time = iter_start.elapsed();
                        summary.iterations.push(record);
                        summary.termination = Termination::FunctionTolerance;
                        break;
                    }
                }
            }

            if record.accepted {
                match lin.linearize(graph, &layout, &current, opts.parallel) {
                    Ok(new_cost) => cost = new_cost,
                    Err(_) => {
                        // The new point has a cost but no usable Jacobian: step back.
                        std::mem::swap(&mut current, &mut candidate);
                        lin.linearize(graph, &layout, &current, opts.parallel)?;
                        record.accepted = false;
                    }
                }
                equations.assemble(&layout, &lin, opts.parallel);
            }
            if record.accepted {
                if gauss_newton {
                    lambda = 0.0;
                } else {
                    let rho = record.cost_change / predicted;
                    lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                }
                nu = 2.0;
                last_decrease = record.cost_change / record.cost;
                record.cost = cost;
                record.time = iter_start.elapsed();
                summary.iterations.push(record);
            } else {
                // Rejected or singular: damp harder (and factorise again).
                last_decrease = f64::INFINITY;
                if gauss_newton && step_ok {
                    record.time = iter_start.elapsed();
                    summary.iterations.push(record);
                    summary.termination = Termination::NoProgress;
                    break;
                }
                lambda = if lambda == 0.0 {
                    opts.initial_lambda.max(RETRY_LAMBDA)
                } else {
                    lambda * nu
                };
                nu *= 2.0;
                record.time = iter_start.elapsed();
                summary.iterations.push(record);
                if lambda > 1e32 {
                    summary.termination = Termination::NoProgress;
                    break;
                }
            }
        }

        graph.set_values(current);
        summary.final_cost = cost;
        summary.total_time = start.elapsed();
        Ok(summary)
    }
}
