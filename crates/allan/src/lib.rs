#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod analysis;
mod confidence;
mod deviation;
mod error;
mod identify;
mod output;
#[cfg(feature = "plot")]
mod plot;
mod record;
mod simulate;
mod summary;

pub use analysis::{AnalysisConfig, AxisAnalysis, ImuAnalysis, analyze};
pub use confidence::{Confidence, NoiseType, bounds, chi2_quantile, edf_simple};
pub use deviation::{AdevPoint, AllanDeviation, TauSpec, allan_deviation, allan_deviation_with};
pub use error::{Error, Result};
pub use identify::{FLICKER_FLOOR, FitConfig, NoiseParameters, identify};
pub use output::{imu_utils_yaml, kalibr_yaml};
#[cfg(feature = "plot")]
pub use plot::write_plot;
pub use record::{Axis, Gap, ImuRecord, Sensor, Timing};
pub use simulate::{SimulatedImu, simulate};
pub use summary::{AxisSummary, PerSensor, Reading, Summary};
