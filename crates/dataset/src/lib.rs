#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod error;
pub mod euroc;
pub mod gnss;
mod image_file;
pub mod imu;
pub mod kitti;
pub mod sensor;
mod text;
mod trajectory;
pub mod tum;

pub use error::{Error, Result, SkippedRow};
pub use euroc::{Euroc, Event, StampedImuSample, StereoFrame};
pub use kitti::{Kitti, KittiCalibration};
pub use sensor::{ImuCalibration, read_camera_yaml, read_imu_yaml};
pub use trajectory::{Trajectory, TrajectoryFormat};
pub use tum::{RgbdPair, TumRgbd};
