//! Kalibr's calibration output: `camchain.yaml` (`cam0`, `cam1` with `camera_model`,
//! `intrinsics`, `distortion_model`, `distortion_coeffs`, `resolution`, `T_cam_imu`,
//! `T_cn_cnm1`) and the IMU's `imu.yaml` (noise densities, random walks, `update_rate`).
//!
//! Transforms: `T_cam_imu` maps IMU coordinates into the camera's (`T_cb`, so `T_bc` is its
//! inverse); `T_cn_cnm1` maps camera n-1's into camera n's. A camera without `T_cam_imu` is
//! placed through `T_cn_cnm1` from the one before it (identity body = cam0 without an IMU).
//! Camchains carry no frame rate: the caller gives it.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Matrix4;
use serde::Deserialize;
use slam_camera::{Camera, CameraCalibration};
use slam_optim::lie::{LieGroup, Se3};
use slam_preint::ImuNoise;

use crate::error::{Error, Result};
use crate::orb_slam_settings::SettingsCameras;
use crate::sensor::ImuCalibration;
use crate::transform::rigid;

/// A rig from Kalibr's files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalibrRig {
    /// `cam0` alone, or `cam0` and `cam1` as a raw stereo pair; `t_bc` in the IMU's frame.
    pub cameras: SettingsCameras,
    /// The IMU of `imu.yaml`, when one was given.
    pub imu: Option<ImuCalibration>,
}

/// Reads a camchain and, when given, the IMU's yaml; the cameras run at `camera_rate_hz`.
pub fn read_kalibr(
    camchain: impl AsRef<Path>,
    imu: Option<&Path>,
    camera_rate_hz: f64,
) -> Result<KalibrRig> {
    let camchain = camchain.as_ref();
    let cameras =
        parse_kalibr_camchain(camchain, &crate::text::read_utf8(camchain)?, camera_rate_hz)?;
    let imu = match imu {
        Some(path) => Some(parse_kalibr_imu(path, &crate::text::read_utf8(path)?)?),
        None => None,
    };
    Ok(KalibrRig { cameras, imu })
}

#[derive(Deserialize)]
#[allow(non_snake_case)] // Kalibr's key names
struct RawCamera {
    camera_model: Option<String>,
    intrinsics: Option<Vec<f64>>,
    distortion_model: Option<String>,
    distortion_coeffs: Option<Vec<f64>>,
    resolution: Option<Vec<f64>>,
    T_cam_imu: Option<Vec<Vec<f64>>>,
    T_cn_cnm1: Option<Vec<Vec<f64>>>,
}

/// Parses a camchain's text (`path` names it in errors).
pub fn parse_kalibr_camchain(
    path: &Path,
    text: &str,
    camera_rate_hz: f64,
) -> Result<SettingsCameras> {
    let chain: BTreeMap<String, RawCamera> =
        serde_saphyr::from_str(text).map_err(|e| Error::Yaml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let mut t_b_previous = Se3::identity();
    let mut read = |name: &str| -> Result<Option<CameraCalibration>> {
        let Some(raw) = chain.get(name) else {
            return Ok(None);
        };
        let t_bc = match (&raw.T_cam_imu, &raw.T_cn_cnm1) {
            (Some(t_cb), _) => transform(path, &format!("{name}.T_cam_imu"), t_cb)?.inverse(),
            (None, Some(t_cn_cnm1)) => {
                let key = format!("{name}.T_cn_cnm1");
                t_b_previous.compose(&transform(path, &key, t_cn_cnm1)?.inverse())
            }
            (None, None) => t_b_previous,
        };
        t_b_previous = t_bc;
        Ok(Some(camera(path, name, raw, t_bc, camera_rate_hz)?))
    };
    let left = read("cam0")?.ok_or_else(|| Error::MissingKey {
        path: path.to_path_buf(),
        key: "cam0".into(),
    })?;
    Ok(match read("cam1")? {
        Some(right) => SettingsCameras::Stereo { left, right },
        None => SettingsCameras::Monocular(left),
    })
}

fn camera(
    path: &Path,
    name: &str,
    raw: &RawCamera,
    t_bc: Se3,
    rate_hz: f64,
) -> Result<CameraCalibration> {
    let missing = |key: &str| Error::MissingKey {
        path: path.to_path_buf(),
        key: format!("{name}.{key}"),
    };
    let bad = |key: &str, value: String, reason: String| Error::BadValue {
        path: path.to_path_buf(),
        key: format!("{name}.{key}"),
        value,
        reason,
    };
    let intrinsics = raw
        .intrinsics
        .as_deref()
        .ok_or_else(|| missing("intrinsics"))?;
    let coefficients = raw
        .distortion_coeffs
        .as_deref()
        .ok_or_else(|| missing("distortion_coeffs"))?;
    let camera = Camera::from_kalibr(
        raw.camera_model
            .as_deref()
            .ok_or_else(|| missing("camera_model"))?,
        intrinsics,
        raw.distortion_model
            .as_deref()
            .ok_or_else(|| missing("distortion_model"))?,
        coefficients,
    )
    .map_err(|e| {
        bad(
            "intrinsics",
            format!("{intrinsics:?}, distortion {coefficients:?}"),
            e.to_string(),
        )
    })?;
    let resolution = raw
        .resolution
        .as_deref()
        .ok_or_else(|| missing("resolution"))?;
    let size = match resolution {
        &[w, h]
            if [w, h]
                .iter()
                .all(|v| v.fract() == 0.0 && (1.0..=65535.0).contains(v)) =>
        {
            (w as u32, h as u32)
        }
        _ => {
            return Err(bad(
                "resolution",
                format!("{resolution:?}"),
                "must be [width, height], whole numbers > 0".into(),
            ));
        }
    };
    CameraCalibration::new(camera, size, t_bc, rate_hz)
        .map_err(|e| bad("resolution", format!("{resolution:?}"), e.to_string()))
}

/// A 4x4 transform written as four rows.
fn transform(path: &Path, key: &str, rows: &[Vec<f64>]) -> Result<Se3> {
    let bad = |reason: &str| Error::BadValue {
        path: path.to_path_buf(),
        key: key.into(),
        value: format!("{rows:?}"),
        reason: reason.into(),
    };
    if rows.len() != 4 || rows.iter().any(|row| row.len() != 4) {
        return Err(bad("must be 4 rows of 4 numbers"));
    }
    let m = Matrix4::from_fn(|r, c| rows[r][c]);
    rigid(&m).map_err(bad)
}

#[derive(Deserialize)]
struct RawRate {
    update_rate: Option<f64>,
}

/// Parses an IMU yaml of Kalibr (the keys at the top level, or under the IMU's name as
/// `imu0:`); the noise keys are read by [`ImuNoise::from_yaml_str`], their one parser.
pub fn parse_kalibr_imu(path: &Path, text: &str) -> Result<ImuCalibration> {
    let yaml_error = |message: String| Error::Yaml {
        path: path.to_path_buf(),
        message,
    };
    let noise = ImuNoise::from_yaml_str(text).map_err(|e| yaml_error(e.to_string()))?;
    let top: RawRate = serde_saphyr::from_str(text).map_err(|e| yaml_error(e.to_string()))?;
    let rate = match top.update_rate {
        Some(rate) => Some(rate),
        None => serde_saphyr::from_str::<BTreeMap<String, RawRate>>(text)
            .ok()
            .and_then(|entries| entries.into_values().find_map(|e| e.update_rate)),
    };
    let rate = rate.ok_or_else(|| Error::MissingKey {
        path: path.to_path_buf(),
        key: "update_rate".into(),
    })?;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(Error::BadValue {
            path: path.to_path_buf(),
            key: "update_rate".into(),
            value: rate.to_string(),
            reason: "must be a finite number > 0".into(),
        });
    }
    Ok(ImuCalibration {
        t_bi: Se3::identity(),
        rate_hz: rate,
        noise,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    const CAM0: &str = "cam0:\n  T_cam_imu:\n  - [0.0, 1.0, 0.0, 0.1]\n  - [-1.0, 0.0, 0.0, 0.2]\n  \
                        - [0.0, 0.0, 1.0, 0.3]\n  - [0.0, 0.0, 0.0, 1.0]\n  camera_model: pinhole\n  \
                        distortion_coeffs: [-0.28, 0.07, 0.0002, 0.00002]\n  distortion_model: radtan\n  \
                        intrinsics: [458.6, 457.3, 367.2, 248.4]\n  resolution: [752, 480]\n  \
                        rostopic: /cam0/image_raw\n";
    const CAM1: &str = "cam1:\n  T_cn_cnm1:\n  - [1.0, 0.0, 0.0, -0.11]\n  - [0.0, 1.0, 0.0, 0.0]\n  \
                        - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n  camera_model: pinhole\n  \
                        distortion_coeffs: [-0.28, 0.07, 0.0, 0.0]\n  distortion_model: radtan\n  \
                        intrinsics: [457.6, 456.1, 380.0, 255.2]\n  resolution: [752, 480]\n";

    fn parse(text: &str) -> Result<SettingsCameras> {
        parse_kalibr_camchain(Path::new("camchain.yaml"), text, 20.0)
    }

    #[test]
    fn cam1_is_placed_through_t_cn_cnm1_from_cam0_on_the_imu() {
        let SettingsCameras::Stereo { left, right } = parse(&format!("{CAM0}{CAM1}")).unwrap()
        else {
            panic!("not a stereo pair")
        };
        // T_cam_imu maps the IMU's origin to (0.1, 0.2, 0.3) in cam0.
        assert!(
            (left.t_bc.inverse().act(&Vector3::zeros()) - Vector3::new(0.1, 0.2, 0.3)).norm()
                < 1e-12
        );
        // cam1's centre is 0.11 m along cam0's x.
        let t_c0_c1 = left.t_bc.inverse().compose(&right.t_bc);
        assert!((t_c0_c1.translation - Vector3::new(0.11, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(right.camera.pinhole().cx, 380.0);
        assert!(matches!(
            parse(CAM0).unwrap(),
            SettingsCameras::Monocular(_)
        ));
    }

    #[test]
    fn bad_values_name_the_file_camera_key_and_value() {
        let nan = CAM0.replace("458.6", ".nan");
        let e = parse(&nan).unwrap_err();
        assert!(
            matches!(&e, Error::BadValue { key, value, .. } if key == "cam0.intrinsics" && value.contains("NaN")),
            "{e}"
        );
        assert!(e.to_string().starts_with("camchain.yaml: "), "{e}");
        let e = parse(&CAM0.replace("  intrinsics", "  other")).unwrap_err();
        assert!(
            matches!(&e, Error::MissingKey { key, .. } if key == "cam0.intrinsics"),
            "{e}"
        );
        let e = parse(&CAM0.replace("  - [0.0, 0.0, 0.0, 1.0]\n", "")).unwrap_err();
        assert!(
            matches!(&e, Error::BadValue { key, .. } if key == "cam0.T_cam_imu"),
            "{e}"
        );
        let e = parse(&CAM0.replace("[752, 480]", "[752.5, 480]")).unwrap_err();
        assert!(
            matches!(&e, Error::BadValue { key, .. } if key == "cam0.resolution"),
            "{e}"
        );
        assert!(matches!(parse(CAM1).unwrap_err(), Error::MissingKey { key, .. } if key == "cam0"));
        assert!(matches!(
            parse("cam0: [1, 2").unwrap_err(),
            Error::Yaml { .. }
        ));
    }

    #[test]
    fn the_imu_yaml_reads_at_the_top_level_or_under_its_name() {
        let top = "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n\
                   gyroscope_noise_density: 1.7e-4\ngyroscope_random_walk: 1.9e-5\n\
                   rostopic: /imu0\nupdate_rate: 200.0\n";
        let path = Path::new("imu.yaml");
        let imu = parse_kalibr_imu(path, top).unwrap();
        assert_eq!((imu.rate_hz, imu.noise.gyro_noise_density), (200.0, 1.7e-4));
        let nested: String = std::iter::once("imu0:\n".to_string())
            .chain(top.lines().map(|l| format!("  {l}\n")))
            .collect();
        assert_eq!(parse_kalibr_imu(path, &nested).unwrap(), imu);
        let e = parse_kalibr_imu(path, &top.replace("update_rate: 200.0", "update_rate: -1"))
            .unwrap_err();
        assert!(
            matches!(&e, Error::BadValue { key, value, .. } if key == "update_rate" && value == "-1"),
            "{e}"
        );
    }
}
