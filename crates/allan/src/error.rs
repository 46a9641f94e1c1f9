//! The crate's single error type.

use std::path::PathBuf;

/// Everything that can go wrong in `slam-allan`. Each variant carries what a user needs to find
/// the problem: the file, the line or sample index, the offending value.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A timestamp is earlier than the one before it.
    #[error("sample {index}: timestamp {stamp} s is before the previous one ({previous} s)")]
    OutOfOrder {
        /// Index of the sample.
        index: usize,
        /// Its stamp, s.
        stamp: f64,
        /// The previous stamp, s.
        previous: f64,
    },
    /// A sample is NaN or infinite.
    #[error("{axis}: sample {index} is not finite ({value})")]
    NonFinite {
        /// The axis (`gyr_x` … `acc_z`), empty for a lone series.
        axis: String,
        /// Index of the sample.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The sampling rate is not a positive finite number.
    #[error("invalid sampling rate {0} Hz")]
    InvalidRate(f64),
    /// Too few samples for the requested computation.
    #[error("{needed} samples needed, {got} given")]
    TooShort {
        /// Samples needed.
        needed: usize,
        /// Samples given.
        got: usize,
    },
    /// The record's timestamps leave too much of it uncovered to treat it as uniformly sampled.
    #[error(
        "non-uniform sampling: gaps cover {missing_fraction:.4} of the record \
         (allowed {allowed:.4}); first gap of {first_gap_seconds} s at {first_gap_at} s"
    )]
    NonUniform {
        /// Fraction of the nominal samples missing in gaps.
        missing_fraction: f64,
        /// The fraction allowed.
        allowed: f64,
        /// Stamp of the last sample before the first gap, s.
        first_gap_at: f64,
        /// Length of the first gap, s.
        first_gap_seconds: f64,
    },
    /// No averaging time of the requested set fits the record.
    #[error("no averaging time fits a record of {samples} samples")]
    NoValidTau {
        /// Samples in the record.
        samples: usize,
    },
    /// Drawing a plot failed.
    #[error("plot {path}: {message}")]
    Plot {
        /// The output file.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
