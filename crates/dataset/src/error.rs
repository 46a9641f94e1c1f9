//! The crate's error type: every failure names the file, and for text files the line.

use std::path::PathBuf;

/// Errors of dataset reading and trajectory IO.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or directory could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A row of a text file could not be parsed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong, with the offending text.
        message: String,
    },
    /// A timestamp is out of order: before the previous one (trajectories), or not after it
    /// (sensor listings).
    #[error("{path}:{line}: timestamp {stamp} is not {allowed} the previous one ({previous})")]
    NonMonotonic {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The offending stamp, as written.
        stamp: String,
        /// The previous stamp, as written.
        previous: String,
        /// What the file's stamps must be: `after` or `not before` the previous one.
        allowed: &'static str,
    },
    /// A `sensor.yaml` could not be parsed or lacks a field.
    #[error("{path}: {message}")]
    Yaml {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// A settings or calibration file lacks a key it needs.
    #[error("{path}: missing key {key}")]
    MissingKey {
        /// The file.
        path: PathBuf,
        /// The key, dotted as written (`Camera1.fx`) or as a path (`cam0.intrinsics`).
        key: String,
    },
    /// A key of a settings or calibration file has a value that cannot be used.
    #[error("{path}: {key} = {value}: {reason}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// Its value as read (or a description of it: a matrix's shape).
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An image decodes, but with another sample depth or channel layout than the reader
    /// needs (16-bit where 8-bit gray is expected, 8-bit or colour where 16-bit depth is).
    #[error("{path}: {found} image, expected {expected}")]
    ImageFormat {
        /// The image file.
        path: PathBuf,
        /// What the file holds, as the decoder names it (`L16`, `Rgb8`, …).
        found: String,
        /// What the reader needs.
        expected: &'static str,
    },
    /// An image could not be decoded.
    #[error("{path}: {source}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's error.
        source: image::ImageError,
    },
    /// A required part of a dataset is missing.
    #[error("{path}: {what} not found")]
    Missing {
        /// Where it was looked for.
        path: PathBuf,
        /// What is missing.
        what: &'static str,
    },
    /// A per-frame file (KITTI `times.txt`, `poses.txt`) has another number of rows than the
    /// sequence has frames.
    #[error("{path}: {found} {what} for {frames} frames")]
    FrameCount {
        /// The file or sequence folder.
        path: PathBuf,
        /// What was counted (`stamps`, `poses`).
        what: &'static str,
        /// How many the file has.
        found: usize,
        /// How many frames the sequence has.
        frames: usize,
    },
    /// An NMEA sentence that does not parse (bad checksum, missing or malformed fields).
    #[error("{path}:{line}: NMEA sentence {sentence:?}: {reason}")]
    Nmea {
        /// The log file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The sentence as read.
        sentence: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An MCAP recording could not be read.
    #[error("{path}: {message}")]
    Mcap {
        /// The recording.
        path: PathBuf,
        /// What is wrong, naming the topic and message.
        message: String,
    },
    /// A trajectory without stamps cannot be written in a stamped format.
    #[error("{path}: {format} files need stamps, the trajectory has none")]
    MissingStamps {
        /// The output file.
        path: PathBuf,
        /// The format asked for.
        format: &'static str,
    },
}

/// A row of a sensor record that was dropped as one bad sample (see
/// [`crate::euroc::SensorFolder::skipped`]) instead of refusing the whole file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedRow {
    /// The file.
    pub path: PathBuf,
    /// 1-based line number.
    pub line: usize,
    /// What was wrong, with the offending text.
    pub reason: String,
}

impl std::fmt::Display for SkippedRow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.path.display(), self.line, self.reason)
    }
}

/// Result with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Io`] for `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }
}
