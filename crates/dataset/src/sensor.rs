//! EuRoC `sensor.yaml` files: extrinsics `T_BS` and the camera or IMU parameters, read into
//! slam-camera's [`CameraCalibration`] and slam-preint's [`ImuNoise`].
//!
//! The files begin with `%YAML:1.0`, an OpenCV-style directive that is not valid YAML; it is
//! dropped before parsing, the rest is plain YAML (`T_BS` as `{cols, rows, data}`).

use std::path::Path;

use nalgebra::Matrix4;
use serde::Deserialize;
use slam_camera::{Camera, CameraCalibration};
use slam_optim::lie::Se3;
use slam_preint::ImuNoise;

use crate::error::{Error, Result};
use crate::transform::rigid;

/// The IMU's `sensor.yaml`: its mounting, rate and noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuCalibration {
    /// `T_BS` as written: the IMU in the body frame (identity for EuRoC).
    pub t_bi: Se3,
    /// Sample rate in Hz.
    pub rate_hz: f64,
    /// White-noise densities and bias random walks, Kalibr/EuRoC units.
    pub noise: ImuNoise,
}

/// Reads a camera `sensor.yaml` (`T_BS`, `rate_hz`, `resolution`, `camera_model`,
/// `intrinsics`, `distortion_model`, `distortion_coefficients`) into a calibration; a missing
/// key or a model slam-camera rejects is an error naming the file.
pub fn read_camera_yaml(path: impl AsRef<Path>) -> Result<CameraCalibration> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let raw: RawSensor = parse(path, &text)?;
    let camera = Camera::from_kalibr(
        required(path, raw.camera_model.as_deref(), "camera_model")?,
        required(path, raw.intrinsics.as_deref(), "intrinsics")?,
        required(path, raw.distortion_model.as_deref(), "distortion_model")?,
        required(
            path,
            raw.distortion_coefficients.as_deref(),
            "distortion_coefficients",
        )?,
    )
    .map_err(|e| yaml_error(path, e.to_string()))?;
    let [width, height] = required(path, raw.resolution, "resolution")?;
    CameraCalibration::new(
        camera,
        (width, height),
        raw.t_bs(path)?,
        required(path, raw.rate_hz, "rate_hz")?,
    )
    .map_err(|e| yaml_error(path, e.to_string()))
}

/// Reads an IMU `sensor.yaml`; the noise keys are read by [`ImuNoise::from_yaml_str`], the
/// one parser of them.
pub fn read_imu_yaml(path: impl AsRef<Path>) -> Result<ImuCalibration> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let raw: RawSensor = parse(path, &text)?;
    let noise = ImuNoise::from_yaml_str(&text).map_err(|e| yaml_error(path, e.to_string()))?;
    Ok(ImuCalibration {
        t_bi: raw.t_bs(path)?,
        rate_hz: required(path, raw.rate_hz, "rate_hz")?,
        noise,
    })
}

/// Reads only `T_BS` of any `sensor.yaml` (ground truth, body).
pub fn read_t_bs(path: impl AsRef<Path>) -> Result<Se3> {
    let path = path.as_ref();
    let text = read_text(path)?;
    parse::<RawSensor>(path, &text)?.t_bs(path)
}

#[derive(Deserialize)]
struct RawMatrix {
    cols: usize,
    rows: usize,
    data: Vec<f64>,
}

#[derive(Deserialize)]
struct RawSensor {
    #[serde(rename = "T_BS")]
    t_bs: Option<RawMatrix>,
    rate_hz: Option<f64>,
    resolution: Option<[u32; 2]>,
    camera_model: Option<String>,
    intrinsics: Option<Vec<f64>>,
    distortion_model: Option<String>,
    distortion_coefficients: Option<Vec<f64>>,
}

impl RawSensor {
    fn t_bs(&self, path: &Path) -> Result<Se3> {
        let m = required(path, self.t_bs.as_ref(), "T_BS")?;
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
        rigid(&t).map_err(|reason| {
            yaml_error(
                path,
                format!("T_BS is not a finite rigid transform ({reason}): {t}"),
            )
        })
    }
}

/// A key the file must have.
fn required<T>(path: &Path, value: Option<T>, field: &str) -> Result<T> {
    value.ok_or_else(|| yaml_error(path, format!("missing field {field}")))
}

fn yaml_error(path: &Path, message: String) -> Error {
    Error::Yaml {
        path: path.to_path_buf(),
        message,
    }
}

fn read_text(path: &Path) -> Result<String> {
    crate::text::read_utf8(path)
}

fn parse<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T> {
    // `%YAML:1.0` (OpenCV's spelling) is not a valid YAML directive: drop it.
    let body = match text.strip_prefix("%YAML") {
        Some(rest) => rest.split_once('\n').map_or("", |(_, body)| body),
        None => text,
    };
    serde_saphyr::from_str(body).map_err(|e| yaml_error(path, e.to_string()))
}
