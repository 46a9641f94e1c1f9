#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod error;
pub mod frame;
pub mod frontend;
pub mod geometry;
pub mod inertial;
pub mod local_mapping;
pub mod loop_closing;
pub mod map;
pub mod matcher;
pub mod monocular;
pub mod stress;
#[cfg(any(test, feature = "synthetic"))]
pub mod test_scene;
pub mod tracking;

pub use error::{Error, Result};
pub use frame::Frame;
pub use frontend::{
    KINECT_DEPTH_NOISE, KINECT_REGISTRATION_PX, MonocularFrontEnd, RgbdFrontEnd, StereoFrontEnd,
};
pub use local_mapping::{
    LocalMapping, LocalMappingConfig, LocalMappingThread, MappingStats, pipeline,
};
pub use loop_closing::{LoopClosing, LoopClosingConfig, LoopCorrection, LoopStats};
pub use map::{Atlas, KeyFrame, KeyFrameId, Map, MapId, MapMerge, MapPoint, MapPointId, MapStore};
pub use monocular::{MonocularStartConfig, NotYet, TwoViewStart};
pub use tracking::{
    KeyFrameRequest, KeyFrameSink, Tracker, TrackerConfig, TrackingResult, TrackingState,
    ViewingKeyFrames,
};
