//! The crate's error type.

/// Everything that can go wrong in `slam-orb`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A borrowed image buffer is too short for its declared geometry, or its stride is
    /// narrower than its width.
    #[error(
        "image buffer of {len} bytes does not hold {width}x{height} pixels with stride {stride} \
         (needs {needed} bytes and stride >= width)"
    )]
    BufferSize {
        /// Buffer length in bytes.
        len: usize,
        /// Declared width in pixels.
        width: usize,
        /// Declared height in pixels.
        height: usize,
        /// Declared row stride in bytes.
        stride: usize,
        /// Bytes the geometry needs.
        needed: usize,
    },
    /// An extractor or matcher parameter is out of its valid range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The offending value, printed.
        value: String,
        /// What the valid range is.
        reason: &'static str,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What the operating system said.
        message: String,
    },
    /// A line of a DBoW2 text vocabulary is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file (or `<memory>`).
        path: String,
        /// One-based line number.
        line: usize,
        /// What is wrong, with the offending token.
        message: String,
    },
    /// A binary vocabulary is truncated, corrupt or of an unknown version.
    #[error("binary vocabulary {path}: {message}")]
    Format {
        /// The file (or `<memory>`).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A vocabulary tree violates an invariant (parent after child, leaf with children, too
    /// deep, non-finite weight, ...).
    #[error("invalid vocabulary: {0}")]
    InvalidVocabulary(String),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// [`Error::InvalidParameter`] for `name` with the value `value` (printed).
    pub(crate) fn invalid(
        name: &'static str,
        value: impl std::fmt::Display,
        reason: &'static str,
    ) -> Self {
        Self::InvalidParameter {
            name,
            value: value.to_string(),
            reason,
        }
    }
}
