//! The crate's error type: the error of the part that failed, kept whole.

/// Errors of building a rig or running a sequence.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A dataset file could not be read.
    #[error(transparent)]
    Dataset(#[from] slam_dataset::Error),
    /// A camera model or rectification could not be built.
    #[error(transparent)]
    Camera(#[from] slam_camera::Error),
    /// The pipeline rejected its settings or a frame.
    #[error(transparent)]
    Vio(#[from] slam_vio::Error),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] slam_sim::Error),
    /// IMU noise parameters are invalid.
    #[error(transparent)]
    Imu(#[from] slam_preint::Error),
    /// The GPS fallback refused its input.
    #[error(transparent)]
    Gnss(#[from] slam_gnss::Error),
    /// The sensors of a sequence do not make the rig asked for.
    #[error("{0}")]
    Rig(String),
    /// A thread of the pipeline panicked (a bug: said, never hidden behind empty statistics).
    #[error("{0} panicked")]
    Panicked(&'static str),
    /// A stamp not after the one before it on the same input of a [`crate::System`] (out of
    /// order or a duplicate): refused, never reordered.
    #[error("{input} stamp {t} s is not after the previous one, {previous} s")]
    OutOfOrder {
        /// The input: "frame", "IMU sample" or "GPS fix".
        input: &'static str,
        /// The stamp refused, seconds.
        t: f64,
        /// The stamp of the last one accepted, seconds.
        previous: f64,
    },
    /// Input a [`crate::System`] cannot take: a stamp or sample that is not finite, images of
    /// another sensor setup than the system's.
    #[error("{0}")]
    Input(String),
    /// Flags that do not go together (a simulated sequence's flags given with a folder).
    #[error("{0}")]
    Usage(String),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
