//! What the solver does: the method, the linear solver, tolerances and damping.

use crate::linear::Storage;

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
    /// systems too large to factorise (with [`FactorGraph::eliminate`](crate::FactorGraph::eliminate) on the landmarks, this
    /// is Ceres's `ITERATIVE_SCHUR` with an explicit Schur complement).
    Iterative,
}

impl LinearSolver {
    /// The storage of the normal equations for a system of `dim` unknowns.
    pub(crate) fn storage(self, dim: usize) -> Storage {
        match self {
            Self::Dense => Storage::Dense,
            Self::Sparse | Self::Iterative => Storage::Sparse,
            Self::Auto => Storage::automatic(dim),
        }
    }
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
    /// Remove the variables marked by [`FactorGraph::eliminate`](crate::FactorGraph::eliminate) with the Schur complement;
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
