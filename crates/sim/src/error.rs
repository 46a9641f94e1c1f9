//! The crate's single error type.

use std::path::PathBuf;

/// Everything that can go wrong while configuring a simulation or writing a dataset.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of its valid range (NaN, negative rate, empty interval...).
    #[error("invalid configuration: {what} = {value}")]
    InvalidConfig {
        /// Which setting.
        what: &'static str,
        /// The offending value, formatted.
        value: String,
    },
    /// The scenario name is not one of [`crate::Scenario::names`].
    #[error("unknown scenario {0:?} (known: {known})", known = crate::scenario::NAMES.join(", "))]
    UnknownScenario(String),
    /// An outage written as text is not `START:SECONDS[:black|blur]`.
    #[error("outage {value:?}: {reason} (expected START:SECONDS[:black|blur], e.g. 15:2:black)")]
    InvalidOutage {
        /// The text given.
        value: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A file or directory could not be created or written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("cannot encode {path}: {source}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that a configuration value is finite and `>= min`.
pub(crate) fn check_at_least(what: &'static str, value: f64, min: f64) -> Result<()> {
    if value.is_finite() && value >= min {
        Ok(())
    } else {
        Err(Error::InvalidConfig {
            what,
            value: value.to_string(),
        })
    }
}

/// Checks that a configuration value is finite and `> 0`.
pub(crate) fn check_positive(what: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidConfig {
            what,
            value: value.to_string(),
        })
    }
}
