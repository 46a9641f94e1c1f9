//! The crate's error type.

/// Errors of frames and tracking.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A camera parameter of a front end is not finite and positive.
    #[error("invalid {name} = {value}: must be finite and > 0")]
    InvalidCamera {
        /// Which parameter (`fx`, `fy`, `bf`).
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An image has another size than its front end was built for.
    #[error("{what} is {}x{}, the front end expects {}x{}", got.0, got.1, expected.0, expected.1)]
    ImageSize {
        /// Which image.
        what: &'static str,
        /// Width and height of the front end.
        expected: (u32, u32),
        /// Width and height given.
        got: (u32, u32),
    },
    /// A depth image has another number of values than its colour image has pixels.
    #[error("depth image of {got} values for {expected} pixels")]
    DepthSize {
        /// Pixels of the colour image.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A depth image without any finite positive value (a failed sensor).
    #[error("depth image: no pixel has a finite positive depth")]
    NoDepth,
    /// An image corner the camera model cannot undistort (its distortion folds over).
    #[error("RGB-D image bounds: cannot undistort corner ({u}, {v})")]
    Undistortion {
        /// Column of the corner.
        u: f64,
        /// Row of the corner.
        v: f64,
    },
    /// A camera model, remap table or rectification could not be built.
    #[error("camera: {0}")]
    Camera(#[from] slam_camera::Error),
    /// An ORB extractor could not be built.
    #[error("ORB extractor: {0}")]
    Orb(#[from] slam_orb::Error),
    /// A map file could not be written or read back (see [`crate::map::file`]).
    #[cfg(feature = "serde")]
    #[error("map file {}: {problem}", path.display())]
    MapFile {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        problem: crate::map::MapFileProblem,
    },
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// `Ok(v)` when `v` is finite and positive, else an [`Error::InvalidCamera`].
pub(crate) fn check_positive(name: &'static str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::InvalidCamera { name, value: v })
    }
}
