//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in slam-gnss: out-of-range or non-finite coordinates, files
/// that cannot be written, too little data for an estimate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A coordinate outside its domain (latitude beyond ±90°, longitude beyond ±180°) or not
    /// finite.
    #[error("{what} = {value} is out of range ({range})")]
    OutOfRange {
        /// Which coordinate.
        what: &'static str,
        /// The value as given.
        value: f64,
        /// The admissible range, as text.
        range: &'static str,
    },
    /// A NaN or infinite number where a finite one was needed.
    #[error("{what} is not finite: {value}")]
    NonFinite {
        /// What the value is.
        what: String,
        /// The value as text.
        value: String,
    },
    /// A file that cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// Input and output slices of a batch conversion of different lengths.
    #[error("batch of {input} inputs but {output} outputs")]
    LengthMismatch {
        /// Number of inputs.
        input: usize,
        /// Number of outputs.
        output: usize,
    },
    /// Too few or degenerate data for an estimate (alignment with fewer than the minimum
    /// pairs, all points at one place, a filter update before it was started).
    #[error("{0}")]
    Degenerate(String),
    /// Timestamps that go backwards (IMU samples or fixes fed to the filter).
    #[error("{what}: time {time} s is before the previous {previous} s")]
    NonIncreasingTime {
        /// What was fed.
        what: &'static str,
        /// Its time.
        time: f64,
        /// The previous time.
        previous: f64,
    },
    /// An error from IMU preintegration.
    #[error(transparent)]
    Preint(#[from] slam_preint::Error),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

/// An error if `value` is not finite, naming it by `what`.
pub(crate) fn check_finite(what: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite {
            what: what(),
            value: value.to_string(),
        })
    }
}
