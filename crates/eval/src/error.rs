//! The crate's error type.

use std::path::PathBuf;

/// Errors of evaluation and plotting.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Evaluation input or settings that cannot give a result (too few pairs, non-finite
    /// poses, decreasing stamps, a degenerate alignment).
    #[error("evaluation: {0}")]
    Invalid(String),
    /// A trajectory file could not be read.
    #[error(transparent)]
    Dataset(#[from] slam_dataset::Error),
    /// A picture could not be drawn.
    #[error("{path}: plotting failed: {message}")]
    Plot {
        /// The output file.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// Result with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
