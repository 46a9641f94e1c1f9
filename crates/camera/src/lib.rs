#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod calibration;
mod error;
pub mod model;
pub mod rectify;
pub mod remap;

pub use calibration::CameraCalibration;
pub use error::{Error, Result};
pub use model::{Camera, CameraModel, KannalaBrandt, Pinhole, RadTan};
pub use rectify::StereoRectification;
pub use remap::RemapTable;
