#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod align;
mod dd;
pub mod error;
pub mod eskf;
pub mod export;
pub mod fallback;
pub mod fix;
pub mod local;
pub mod outage;
mod trig;
pub mod validate;
pub mod wgs84;

pub use align::{Aligner, Alignment, AlignmentConfig, AlignmentModel, AlignmentPair};
pub use error::{Error, Result};
pub use eskf::{FallbackFilter, FilterConfig, InitialSigmas, PoseEstimate};
pub use fallback::{GpsFallback, GpsOutcome};
pub use fix::{Accuracy, FixStatus, GnssFix};
pub use local::LocalFrame;
pub use outage::{OutageConfig, OutageReport};
pub use validate::{EnuPosition, GpsHealth, Rejection, ValidatedFix, ValidationConfig, Validator};
pub use wgs84::Geodetic;
