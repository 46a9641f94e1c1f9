//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong in slam-optim, with the context needed to find the cause.
#[derive(Debug, Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A malformed line in a text file.
    #[error("{path}:{line}: {message} (token `{token}`)")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// The offending token (or the whole line).
        token: String,
        /// What was expected.
        message: String,
    },
    /// A factor refers to a variable that does not exist, or of another type.
    #[error("factor {factor}: {message}")]
    InvalidFactor {
        /// Index of the factor in the graph (or in the file).
        factor: usize,
        /// What is wrong.
        message: String,
    },
    /// An information or covariance matrix is not symmetric positive definite.
    #[error("{what}: matrix is not symmetric positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
    },
    /// A value is NaN or infinite.
    #[error("{what}: value is not finite")]
    NonFinite {
        /// Which value.
        what: String,
    },
    /// A factor could not be evaluated at the initial values.
    #[error("factor {factor} cannot be evaluated: {message}")]
    Evaluation {
        /// Index of the factor in the graph.
        factor: usize,
        /// The factor's reason.
        message: String,
    },
    /// The sparse linear solver could not be set up (out of memory or index overflow).
    #[error("linear solver: {0}")]
    LinearSolver(String),
    /// Arguments that do not fit together (point sets of different lengths, a weight that is not
    /// positive).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// Input that does not determine the result (too few points, points that coincide or lie
    /// on a line).
    #[error("degenerate input: {0}")]
    Degenerate(String),
    /// The system matrix at the solution is singular, so no covariance exists.
    #[error("the information matrix is singular: the variables are not fully constrained")]
    Singular,
}

/// Result with the crate's [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Io`] for `path`, for `map_err`.
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
