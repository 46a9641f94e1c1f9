//! What the solver reports: why it stopped and every iteration.

use std::time::Duration;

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
    /// The stop flag of [`Solver::solve_with_stop`](super::Solver::solve_with_stop) was
    /// raised.
    Interrupted,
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
    /// previous iteration's factorisation, see [`SolverOptions::function_tolerance`](super::SolverOptions::function_tolerance)).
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
