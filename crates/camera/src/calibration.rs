//! The calibration of one camera of a rig: its projection model, image size, mounting `T_bc`
//! and frame rate. Dataset readers build it from their calibration files (EuRoC `sensor.yaml`,
//! KITTI `calib.txt`, TUM's published intrinsics), the simulator renders through it, and the
//! pipeline reads its cameras from it.

use slam_optim::lie::Se3;

use crate::error::{Error, Result};
use crate::model::Camera;

/// One calibrated camera.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CameraCalibration {
    /// The projection model with its intrinsics and distortion.
    pub camera: Camera,
    /// Image width and height in pixels.
    pub resolution: (u32, u32),
    /// The camera in the body (IMU) frame; identity where a dataset has no IMU.
    #[cfg_attr(feature = "serde", serde(with = "se3_rows"))]
    pub t_bc: Se3,
    /// Frame rate in Hz.
    pub rate_hz: f64,
}

impl CameraCalibration {
    /// A calibration with its image size and frame rate checked (both must be positive).
    pub fn new(camera: Camera, resolution: (u32, u32), t_bc: Se3, rate_hz: f64) -> Result<Self> {
        if resolution.0 == 0 || resolution.1 == 0 {
            return Err(Error::InvalidParameter {
                name: "resolution",
                value: format!("{}x{}", resolution.0, resolution.1),
                reason: "width and height must be > 0",
            });
        }
        crate::error::check_positive("rate_hz", rate_hz)?;
        Ok(Self {
            camera,
            resolution,
            t_bc,
            rate_hz,
        })
    }
}

/// `T_bc` in files as the 12 numbers of its top 3x4 rows, row by row (as EuRoC's `T_BS`).
#[cfg(feature = "serde")]
mod se3_rows {
    use nalgebra::{Matrix3, Vector3};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use slam_optim::lie::{Se3, So3};

    pub fn serialize<S: Serializer>(t: &Se3, s: S) -> Result<S::Ok, S::Error> {
        let m = t.matrix();
        let rows: Vec<f64> = (0..3)
            .flat_map(|r| (0..4).map(move |c| m[(r, c)]))
            .collect();
        rows.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Se3, D::Error> {
        let rows = <[f64; 12]>::deserialize(d)?;
        if rows.iter().any(|v| !v.is_finite()) {
            return Err(serde::de::Error::custom("T_bc has a non-finite number"));
        }
        let r = Matrix3::from_fn(|i, j| rows[4 * i + j]);
        let t = Vector3::new(rows[3], rows[7], rows[11]);
        Ok(Se3::new(So3::from_matrix(&r), t))
    }
}
