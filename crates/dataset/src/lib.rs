#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod error;
pub mod euroc;
pub mod gnss;
mod image_file;
pub mod imu;
pub mod kalibr;
pub mod kitti;
mod opencv_yaml;
pub mod orb_slam_settings;
pub mod sensor;
mod text;
mod trajectory;
mod transform;
pub mod tum;

pub use error::{Error, Result, SkippedRow};
pub use euroc::{Euroc, Event, StampedImuSample, StereoFrame};
pub use kalibr::{KalibrRig, parse_kalibr_camchain, parse_kalibr_imu, read_kalibr};
pub use kitti::{Kitti, KittiCalibration};
pub use orb_slam_settings::{
    OrbParameters, OrbSlamSettings, SettingsCameras, parse_orb_slam_settings,
    read_orb_slam_settings,
};
pub use sensor::{ImuCalibration, read_camera_yaml, read_imu_yaml};
pub use trajectory::{Trajectory, TrajectoryFormat};
pub use tum::{RgbdPair, TumRgbd};
