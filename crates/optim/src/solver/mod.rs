//! Levenberg-Marquardt and Gauss-Newton on a [`FactorGraph`].

mod options;
mod state;
mod summary;

pub use options::{Algorithm, DENSE_LIMIT, LinearSolver, SolverOptions};
pub use summary::{IterationSummary, SolverSummary, Termination};

use crate::error::{Error, Result};
use crate::graph::FactorGraph;
use state::SolveState;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The solver; holds only settings, so one can be reused for many problems.
#[derive(Debug, Clone, Default)]
pub struct Solver {
    /// Settings.
    pub options: SolverOptions,
}

impl Solver {
    /// A solver with the given settings.
    pub fn new(options: SolverOptions) -> Self {
        Self { options }
    }

    /// Minimises the graph's objective, leaving the solution in the graph's values. Fails if a
    /// factor cannot be evaluated at the initial values or an initial value is not finite.
    pub fn solve(&self, graph: &mut FactorGraph) -> Result<SolverSummary> {
        self.solve_with_stop(graph, &AtomicBool::new(false))
    }

    /// [`solve`](Self::solve) that checks `stop` before each iteration, as g2o's force-stop
    /// flag: local mapping raises it from the tracking thread when a new keyframe is needed, and
    /// the bundle adjustment ends at once with [`Termination::Interrupted`] and the values of
    /// its last accepted step (the lowest cost so far; the initial values before any). A flag
    /// raised before the call runs no iteration.
    pub fn solve_with_stop(
        &self,
        graph: &mut FactorGraph,
        stop: &AtomicBool,
    ) -> Result<SolverSummary> {
        let start = Instant::now();
        check_initial_values(graph)?;
        let mut state = SolveState::new(&self.options, graph)?;
        let mut summary = SolverSummary {
            initial_cost: state.cost(),
            final_cost: state.cost(),
            iterations: Vec::new(),
            termination: Termination::NothingToDo,
            total_time: Duration::ZERO,
            num_unknowns: state.num_unknowns(),
        };
        if state.num_unknowns() == 0 || graph.num_factors() == 0 {
            summary.total_time = start.elapsed();
            return Ok(summary);
        }
        summary.termination = Termination::MaxIterations;
        for iteration in 0..self.options.max_iterations {
            if stop.load(Ordering::Relaxed) {
                summary.termination = Termination::Interrupted;
                break;
            }
            if let Some(termination) = state.iterate(iteration, &mut summary.iterations) {
                summary.termination = termination;
                break;
            }
        }
        summary.final_cost = state.cost();
        let solution = state.into_values();
        graph.set_values(solution);
        summary.total_time = start.elapsed();
        Ok(summary)
    }
}

/// Refuses NaN or infinite initial values: the first linearisation would spread them through
/// the whole system, and the solve would fail far from the cause.
fn check_initial_values(graph: &FactorGraph) -> Result<()> {
    for (id, v) in graph.values().iter() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                what: format!("initial value of variable {}", id.0),
            });
        }
    }
    Ok(())
}
