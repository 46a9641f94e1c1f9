//! The crate's error type.

/// Errors of frames and tracking.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Two inputs that must agree in size do not.
    #[error("{what}: expected {expected}, got {got}")]
    SizeMismatch {
        /// What was compared.
        what: &'static str,
        /// The expected size.
        expected: String,
        /// The size given.
        got: String,
    },
    /// A computation had no solution for this input (e.g. the cameras share their centre).
    #[error("{what} is degenerate: {reason}")]
    Degenerate {
        /// What was computed.
        what: &'static str,
        /// Why it failed.
        reason: String,
    },
    /// A camera model, remap table or rectification could not be built.
    #[error("camera: {0}")]
    Camera(#[from] slam_camera::Error),
    /// An ORB extractor could not be built.
    #[error("ORB extractor: {0}")]
    Orb(#[from] slam_orb::Error),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// `Ok(v)` when `v` is finite and positive, else an [`Error::InvalidParameter`].
pub(crate) fn check_positive(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::InvalidParameter {
            name,
            value: v.to_string(),
            reason: "must be finite and > 0",
        })
    }
}
