//! EuRoC `sensor.yaml` files: extrinsics `T_BS` and the camera or IMU parameters.
//!
//! The files begin with `%YAML:1.0`, an OpenCV-style directive that is not valid YAML; it is
//! dropped before parsing, the rest is plain YAML (`T_BS` as `{cols, rows, data}`).

use std::path::Path;

use nalgebra::Matrix4;
use serde::Deserialize;
use slam_optim::lie::{Se3, So3};

use crate::error::{Error, Result};

/// A camera's `sensor.yaml`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CameraCalibration {
    /// `T_BS` as written: the camera in the body (IMU) frame, `T_bc`.
    pub t_bs: Matrix4<f64>,
    /// Frame rate in Hz.
    pub rate_hz: f64,
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Camera model name as written (`pinhole`).
    pub camera_model: String,
    /// Intrinsics as written, for pinhole `[fu, fv, cu, cv]`.
    pub intrinsics: Vec<f64>,
    /// Distortion model name as written (`radial-tangential`, `equidistant`).
    pub distortion_model: String,
    /// Distortion coefficients as written (radial-tangential: `k1, k2, p1, p2`).
    pub distortion_coefficients: Vec<f64>,
    /// The file's comment.
    pub comment: Option<String>,
}

/// The IMU's `sensor.yaml`; noise in Kalibr/EuRoC units.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuCalibration {
    /// `T_BS` as written: the IMU in the body frame (identity for EuRoC).
    pub t_bs: Matrix4<f64>,
    /// Sample rate in Hz.
    pub rate_hz: f64,
    /// Gyroscope white noise, rad/s/√Hz.
    pub gyroscope_noise_density: f64,
    /// Gyroscope bias random walk, rad/s²/√Hz.
    pub gyroscope_random_walk: f64,
    /// Accelerometer white noise, m/s²/√Hz.
    pub accelerometer_noise_density: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accelerometer_random_walk: f64,
    /// The file's comment.
    pub comment: Option<String>,
}

impl CameraCalibration {
    /// Reads a camera `sensor.yaml`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let raw: RawSensor = parse(path)?;
        let missing = |field: &str| yaml_error(path, format!("missing field {field}"));
        Ok(Self {
            t_bs: raw.t_bs(path)?,
            rate_hz: raw.rate_hz.ok_or_else(|| missing("rate_hz"))?,
            resolution: raw.resolution.ok_or_else(|| missing("resolution"))?,
            camera_model: raw.camera_model.ok_or_else(|| missing("camera_model"))?,
            intrinsics: raw.intrinsics.ok_or_else(|| missing("intrinsics"))?,
            distortion_model: raw
                .distortion_model
                .ok_or_else(|| missing("distortion_model"))?,
            distortion_coefficients: raw
                .distortion_coefficients
                .ok_or_else(|| missing("distortion_coefficients"))?,
            comment: raw.comment,
        })
    }

    /// `T_bc` as a rigid motion (rotation re-orthonormalised).
    pub fn t_bc(&self) -> Se3 {
        se3(&self.t_bs)
    }
}

impl ImuCalibration {
    /// Reads an IMU `sensor.yaml`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let raw: RawSensor = parse(path)?;
        let missing = |field: &str| yaml_error(path, format!("missing field {field}"));
        Ok(Self {
            t_bs: raw.t_bs(path)?,
            rate_hz: raw.rate_hz.ok_or_else(|| missing("rate_hz"))?,
            gyroscope_noise_density: raw
                .gyroscope_noise_density
                .ok_or_else(|| missing("gyroscope_noise_density"))?,
            gyroscope_random_walk: raw
                .gyroscope_random_walk
                .ok_or_else(|| missing("gyroscope_random_walk"))?,
            accelerometer_noise_density: raw
                .accelerometer_noise_density
                .ok_or_else(|| missing("accelerometer_noise_density"))?,
            accelerometer_random_walk: raw
                .accelerometer_random_walk
                .ok_or_else(|| missing("accelerometer_random_walk"))?,
            comment: raw.comment,
        })
    }

    /// `T_bs` as a rigid motion.
    pub fn t_bi(&self) -> Se3 {
        se3(&self.t_bs)
    }
}

/// Reads only `T_BS` of any `sensor.yaml` (ground truth, body).
pub fn read_t_bs(path: impl AsRef<Path>) -> Result<Matrix4<f64>> {
    let path = path.as_ref();
    parse::<RawSensor>(path)?.t_bs(path)
}

fn se3(m: &Matrix4<f64>) -> Se3 {
    Se3::new(
        So3::from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned()),
        m.fixed_view::<3, 1>(0, 3).into_owned(),
    )
}

#[derive(Deserialize)]
struct RawMatrix {
    cols: usize,
    rows: usize,
    data: Vec<f64>,
}

#[derive(Deserialize)]
struct RawSensor {
    comment: Option<String>,
    #[serde(rename = "T_BS")]
    t_bs: Option<RawMatrix>,
    rate_hz: Option<f64>,
    resolution: Option<[u32; 2]>,
    camera_model: Option<String>,
    intrinsics: Option<Vec<f64>>,
    distortion_model: Option<String>,
    distortion_coefficients: Option<Vec<f64>>,
    gyroscope_noise_density: Option<f64>,
    gyroscope_random_walk: Option<f64>,
    accelerometer_noise_density: Option<f64>,
    accelerometer_random_walk: Option<f64>,
}

impl RawSensor {
    fn t_bs(&self, path: &Path) -> Result<Matrix4<f64>> {
        let m = self
            .t_bs
            .as_ref()
            .ok_or_else(|| yaml_error(path, "missing field T_BS".into()))?;
        if m.rows != 4 || m.cols != 4 || m.data.len() != 16 {
            return Err(yaml_error(
                path,
                format!(
                    "T_BS must be 4x4 with 16 numbers, found {}x{} with {}",
                    m.rows,
                    m.cols,
                    m.data.len()
                ),
            ));
        }
        let t = Matrix4::from_row_slice(&m.data);
        let last = t.fixed_view::<1, 4>(3, 0);
        if !t.iter().all(|v| v.is_finite()) || last != nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)
        {
            return Err(yaml_error(
                path,
                format!("T_BS is not a finite rigid transform: {t}"),
            ));
        }
        Ok(t)
    }
}

fn yaml_error(path: &Path, message: String) -> Error {
    Error::Yaml {
        path: path.to_path_buf(),
        message,
    }
}

fn parse<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
    // `%YAML:1.0` (OpenCV's spelling) is not a valid YAML directive: drop it.
    let body = match text.strip_prefix("%YAML") {
        Some(rest) => rest.split_once('\n').map_or("", |(_, body)| body),
        None => &text,
    };
    serde_saphyr::from_str(body).map_err(|e| yaml_error(path, e.to_string()))
}
