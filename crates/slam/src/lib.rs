#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

#[cfg(feature = "cli")]
pub mod cli;
pub mod config;
mod error;
mod imu;
mod mode;
mod outage;
mod report;
mod run;
mod sequence;
mod settings;
mod system;
mod truth;
mod vocabulary;

pub use config::{Cameras, DepthOverrides, DepthSensor, RgbdCalibration, Rig, StereoSetup};
pub use error::{Error, Result};
pub use mode::Mode;
pub use report::{Accuracy, GpsFigures, ImuFigures, RunReport, SkippedFrame, Timing};
pub use run::{Run, RunSettings, run};
pub use sequence::{Images, Sequence};
pub use settings::Settings;
pub use slam_vio::{KeyFrameId, MapStore, TrackingResult, TrackingState};
pub use system::{
    Depth, Event, Execution, Finished, FramePose, GeoKeyFrame, Georeferenced, GpsSettings,
    ImuInitialised, KeyFramePose, LoopClosed, MapsMerged, StateChange, System, SystemBuilder,
};
pub use truth::{GroundTruth, QuaternionConvention, TruthFrame, guess_frame};
pub use vocabulary::load_vocabulary;
