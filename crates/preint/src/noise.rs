//! IMU noise parameters in Kalibr/EuRoC units and their loaders.
//!
//! Two file layouts carry the same four numbers: EuRoC's `imu0/sensor.yaml` (top-level keys,
//! preceded by OpenCV's `%YAML:1.0` line, which is not valid YAML and is skipped) and Kalibr's
//! `imu.yaml` (the keys under `imu0:`, or at the top level as imu_utils and slam-allan write them).

use crate::error::{Error, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Continuous-time IMU noise: white-noise densities and bias random walks, in Kalibr/EuRoC units.
///
/// A sample integrated over `dt` gets the discrete covariance `density² / dt` (Forster et al.,
/// eq. 50); a bias drifts by the covariance `random_walk² · Δt` over `Δt`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuNoise {
    /// Gyroscope white noise, rad/s/√Hz.
    pub gyro_noise_density: f64,
    /// Accelerometer white noise, m/s²/√Hz.
    pub accel_noise_density: f64,
    /// Gyroscope bias random walk, rad/s²/√Hz.
    pub gyro_random_walk: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accel_random_walk: f64,
}

/// The four keys, as both EuRoC and Kalibr spell them.
#[derive(Debug, Deserialize)]
struct RawNoise {
    gyroscope_noise_density: Option<f64>,
    accelerometer_noise_density: Option<f64>,
    gyroscope_random_walk: Option<f64>,
    accelerometer_random_walk: Option<f64>,
}

impl ImuNoise {
    /// The noise parameters, checked to be finite and non-negative.
    pub fn new(
        gyro_noise_density: f64,
        accel_noise_density: f64,
        gyro_random_walk: f64,
        accel_random_walk: f64,
    ) -> Result<Self> {
        let noise = Self {
            gyro_noise_density,
            accel_noise_density,
            gyro_random_walk,
            accel_random_walk,
        };
        noise.validate()?;
        Ok(noise)
    }

    /// The ADIS16448 of the EuRoC MAV dataset, as its `imu0/sensor.yaml` gives it.
    pub fn euroc() -> Self {
        Self {
            gyro_noise_density: 1.6968e-4,
            accel_noise_density: 2.0e-3,
            gyro_random_walk: 1.9393e-5,
            accel_random_walk: 3.0e-3,
        }
    }

    /// An error if a parameter is negative or not finite.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("gyroscope_noise_density", self.gyro_noise_density),
            ("accelerometer_noise_density", self.accel_noise_density),
            ("gyroscope_random_walk", self.gyro_random_walk),
            ("accelerometer_random_walk", self.accel_random_walk),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::InvalidNoise { name, value });
            }
        }
        Ok(())
    }

    /// Reads EuRoC's `imu0/sensor.yaml` or Kalibr's `imu.yaml` (see the module docs).
    pub fn from_yaml_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml_str(&text).map_err(|e| match e {
            Error::Yaml { message, .. } => Error::Yaml {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })
    }

    /// Parses the text of a EuRoC `sensor.yaml` or Kalibr `imu.yaml`; errors carry an empty path.
    pub fn from_yaml_str(text: &str) -> Result<Self> {
        let yaml_error = |message: String| Error::Yaml {
            path: Default::default(),
            message,
        };
        // OpenCV's `%YAML:1.0` first line is not a YAML directive: skip directive lines.
        let body: String = text
            .lines()
            .map(|l| if l.starts_with('%') { "" } else { l })
            .collect::<Vec<_>>()
            .join("\n");
        let raw: RawNoise = serde_saphyr::from_str(&body).map_err(|e| yaml_error(e.to_string()))?;
        let raw = if raw.gyroscope_noise_density.is_some() {
            raw
        } else {
            // Kalibr: the keys sit under the IMU's name (`imu0:`); take the first such entry.
            let map: BTreeMap<String, RawNoise> =
                serde_saphyr::from_str(&body).map_err(|e| yaml_error(e.to_string()))?;
            map.into_values()
                .find(|r| r.gyroscope_noise_density.is_some())
                .ok_or_else(|| {
                    yaml_error(
                        "no gyroscope_noise_density at the top level or under an IMU entry".into(),
                    )
                })?
        };
        let get = |v: Option<f64>, name: &str| {
            v.ok_or_else(|| yaml_error(format!("missing field {name}")))
        };
        Self::new(
            get(raw.gyroscope_noise_density, "gyroscope_noise_density")?,
            get(
                raw.accelerometer_noise_density,
                "accelerometer_noise_density",
            )?,
            get(raw.gyroscope_random_walk, "gyroscope_random_walk")?,
            get(raw.accelerometer_random_walk, "accelerometer_random_walk")?,
        )
    }
}
