//! Dataset readers: EuRoC MAV (ASL layout) and TUM RGB-D.

pub mod euroc;
pub mod sensor;
pub mod tum;

pub use euroc::{Euroc, Event, ImuSample, StereoFrame};
pub use sensor::{CameraCalibration, ImuCalibration};
pub use tum::{RgbdPair, TumRgbd};
