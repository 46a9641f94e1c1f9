//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in slam-preint: bad samples, bad intervals, bad files.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A sample's time is not after the previous one.
    #[error("sample {index}: timestamp {time} s is not after the previous one ({previous} s)")]
    NonIncreasingTimestamp {
        /// Index of the offending sample.
        index: usize,
        /// Its time.
        time: f64,
        /// The previous sample's time.
        previous: f64,
    },
    /// A NaN or infinite value where a number was expected.
    #[error("{what} is not finite: {value}")]
    NonFinite {
        /// What the value is (with the sample index when there is one).
        what: String,
        /// The value as text.
        value: String,
    },
    /// An integration step or interval of zero or negative length.
    #[error("empty interval: [{start} s, {end} s]")]
    EmptyInterval {
        /// Start time.
        start: f64,
        /// End time.
        end: f64,
    },
    /// No samples to integrate.
    #[error("no IMU samples between {start} s and {end} s")]
    NoSamples {
        /// Start time.
        start: f64,
        /// End time.
        end: f64,
    },
    /// A noise parameter that is negative or not finite.
    #[error("noise parameter {name} must be finite and non-negative, got {value}")]
    InvalidNoise {
        /// The parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A covariance that cannot be inverted into a noise model.
    #[error("{what} covariance is not positive definite")]
    NotPositiveDefinite {
        /// Which covariance.
        what: &'static str,
    },
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A YAML file that does not parse or lacks a field.
    #[error("{path}: {message}")]
    Yaml {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column when the parser gives them.
        message: String,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// An error for a non-finite value.
pub(crate) fn non_finite(what: impl Into<String>, value: impl std::fmt::Debug) -> Error {
    Error::NonFinite {
        what: what.into(),
        value: format!("{value:?}"),
    }
}
