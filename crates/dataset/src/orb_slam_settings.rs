//! ORB-SLAM3's settings files (OpenCV `%YAML:1.0`): cameras, stereo extrinsics, IMU noise and
//! `T_bc`, ORB extractor and depth settings, as its users keep them for their rigs.
//!
//! Two dialects, told apart by `File.version`:
//! - 1.0 (`File.version: "1.0"`, ORB-SLAM3's `Settings.cc`): `Camera.type` `PinHole`,
//!   `Rectified` or `KannalaBrandt8`; `Camera1.fx/fy/cx/cy`, `Camera1.k1..` (PinHole: optional
//!   `k1 k2 p1 p2 [k3]`; KannalaBrandt8: `k1..k4`), `Camera2.*` and `Stereo.T_c1_c2` for a raw
//!   stereo pair, `Stereo.b` for a rectified one or an RGB-D camera, `Stereo.ThDepth`,
//!   `IMU.T_b_c1`, `RGBD.DepthMapFactor`.
//! - the older one (ORB-SLAM2 and ORB-SLAM3's first examples): `Camera.fx..`, `Camera.k1..`,
//!   `Camera.bf` (`fx · baseline`), `ThDepth`, `DepthMapFactor`, `Tbc`, `Tlr` (`T_c1_c2`) with
//!   `Camera2.*`, or the raw pair's pre-rectification `LEFT.K/D/R/P`, `RIGHT.K/D/R/P`.
//!
//! Both: `Camera.width/height`, `Camera.fps`, `IMU.NoiseGyro/NoiseAcc/GyroWalk/AccWalk`
//! (continuous-time densities, Kalibr units) and `IMU.Frequency`,
//! `ORBextractor.nFeatures/scaleFactor/nLevels/iniThFAST/minThFAST`. Viewer and other keys are
//! ignored, `Camera.newWidth/newHeight` (ORB-SLAM3 resizes the images) refused. Every error
//! names the file, the key and its value.

use std::path::Path;

use nalgebra::{Matrix3, Matrix4, Vector3};
use slam_camera::{Camera, CameraCalibration};
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_preint::ImuNoise;

use crate::error::Result;
use crate::opencv_yaml::OpenCvYaml;
use crate::sensor::ImuCalibration;
use crate::transform::rigid;

/// What an ORB-SLAM3 settings file says of the rig and the pipeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbSlamSettings {
    /// The cameras; each one's `t_bc` is its pose in the body (IMU) frame, identity without
    /// an IMU.
    pub cameras: SettingsCameras,
    /// The IMU (`T_bi` identity: the body is the IMU), when the file has its noise.
    pub imu: Option<ImuCalibration>,
    /// The ORB extractor, when the file sets it.
    pub orb: Option<OrbParameters>,
    /// `ThDepth`: points closer than this many baselines are "close".
    pub close_depth_baselines: Option<f64>,
}

/// The cameras of a settings file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SettingsCameras {
    /// One camera (no second camera, baseline or depth factor).
    Monocular(CameraCalibration),
    /// A raw pair that needs rectification (`Camera2.*` with `Stereo.T_c1_c2` or `Tlr`, or
    /// `LEFT.*`/`RIGHT.*`).
    Stereo {
        /// Camera 1, the left one.
        left: CameraCalibration,
        /// Camera 2, the right one.
        right: CameraCalibration,
    },
    /// A rectified pair: its left camera, an ideal pinhole, and the baseline.
    RectifiedStereo {
        /// The left camera.
        left: CameraCalibration,
        /// Metres.
        baseline: f64,
    },
    /// A camera with a registered depth image.
    Rgbd {
        /// The colour camera.
        camera: CameraCalibration,
        /// The virtual baseline of ORB-SLAM's `bf = fx · baseline`, metres.
        baseline: f64,
        /// Depth image units per metre (`DepthMapFactor`: 5000 for TUM's PNGs).
        depth_map_factor: f64,
    },
}

/// ORB extractor settings (`ORBextractor.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbParameters {
    /// `nFeatures`: features per image.
    pub n_features: u32,
    /// `scaleFactor`: scale between pyramid levels (> 1).
    pub scale_factor: f64,
    /// `nLevels`: pyramid levels.
    pub n_levels: u32,
    /// `iniThFAST`: FAST threshold tried first.
    pub ini_th_fast: u8,
    /// `minThFAST`: FAST threshold of the second try.
    pub min_th_fast: u8,
}

/// Reads an ORB-SLAM3 settings file.
pub fn read_orb_slam_settings(path: impl AsRef<Path>) -> Result<OrbSlamSettings> {
    let path = path.as_ref();
    parse_orb_slam_settings(path, &crate::text::read_utf8(path)?)
}

/// Parses the text of an ORB-SLAM3 settings file; `path` names it in errors.
pub fn parse_orb_slam_settings(path: &Path, text: &str) -> Result<OrbSlamSettings> {
    let yaml = OpenCvYaml::parse(path, text)?;
    let keys = match yaml.optional_text("File.version")? {
        None => &OLD_KEYS,
        Some("1.0") => &V1_KEYS,
        Some(other) => {
            return Err(yaml.bad(
                "File.version",
                format!("{other:?}"),
                "only \"1.0\" is known",
            ));
        }
    };
    Reader { yaml, keys }.settings()
}

/// Where a dialect keeps what both say.
struct Keys {
    camera1: &'static str,
    camera_type_required: bool,
    close_depth: &'static str,
    depth_map_factor: &'static str,
    t_bc: &'static str,
    t_c1_c2: &'static str,
}

const V1_KEYS: Keys = Keys {
    camera1: "Camera1.",
    camera_type_required: true,
    close_depth: "Stereo.ThDepth",
    depth_map_factor: "RGBD.DepthMapFactor",
    t_bc: "IMU.T_b_c1",
    t_c1_c2: "Stereo.T_c1_c2",
};

const OLD_KEYS: Keys = Keys {
    camera1: "Camera.",
    camera_type_required: false,
    close_depth: "ThDepth",
    depth_map_factor: "DepthMapFactor",
    t_bc: "Tbc",
    t_c1_c2: "Tlr",
};

/// The camera models of `Camera.type`.
#[derive(Clone, Copy, PartialEq)]
enum Model {
    PinHole,
    Rectified,
    KannalaBrandt8,
}

struct Reader {
    yaml: OpenCvYaml,
    keys: &'static Keys,
}

impl Reader {
    fn settings(&self) -> Result<OrbSlamSettings> {
        let model = self.model()?;
        let fps = self.yaml.positive("Camera.fps")?;
        let imu = self.imu()?;
        let t_bc = match imu {
            Some(_) => self.transform(self.keys.t_bc)?,
            None => Se3::identity(),
        };
        let cameras = self.cameras(model, fps, t_bc)?;
        Ok(OrbSlamSettings {
            cameras,
            imu,
            orb: self.orb()?,
            close_depth_baselines: match self.yaml.optional_number(self.keys.close_depth)? {
                Some(_) => Some(self.yaml.positive(self.keys.close_depth)?),
                None => None,
            },
        })
    }

    fn model(&self) -> Result<Model> {
        let key = "Camera.type";
        match self.yaml.optional_text(key)? {
            Some("PinHole") => Ok(Model::PinHole),
            Some("Rectified") => Ok(Model::Rectified),
            Some("KannalaBrandt8") => Ok(Model::KannalaBrandt8),
            Some(other) => Err(self.yaml.bad(
                key,
                format!("{other:?}"),
                "known: PinHole, Rectified, KannalaBrandt8",
            )),
            None if self.keys.camera_type_required => Err(self.yaml.missing(key)),
            // ORB-SLAM2's files have no type: a pinhole.
            None => Ok(Model::PinHole),
        }
    }

    fn transform(&self, key: &str) -> Result<Se3> {
        self.yaml
            .optional_transform(key)?
            .ok_or_else(|| self.yaml.missing(key))
    }

    fn cameras(&self, model: Model, fps: f64, t_bc: Se3) -> Result<SettingsCameras> {
        let old = std::ptr::eq(self.keys, &OLD_KEYS);
        let resolution = |prefix: &str| -> Result<(u32, u32)> {
            let size = |what: &str| -> Result<u32> {
                let key = format!("{prefix}{what}");
                self.yaml
                    .optional_count(&key, 1..=65535)?
                    .ok_or_else(|| self.yaml.missing(&key))
            };
            Ok((size("width")?, size("height")?))
        };
        let calibration = |camera: Camera, size, t_bc| {
            CameraCalibration::new(camera, size, t_bc, fps).map_err(|e| {
                self.yaml
                    .bad("Camera.width", e.to_string(), "bad calibration")
            })
        };
        // The pre-rectification of a raw pair (ORB-SLAM3's old EuRoC files).
        if old && self.yaml.has("LEFT.K") {
            let (left, r_left) = self.rectified_side("LEFT.")?;
            let (right, r_right) = self.rectified_side("RIGHT.")?;
            let baseline = self.rectified_baseline()?;
            // The rectified cameras share their orientation and sit `baseline` apart along
            // x: p_rl = R_l p_l, p_rr = R_r p_r = p_rl - b e_x.
            let t_c1_c2 = Se3::new(
                So3::from_matrix(&(r_left.transpose() * r_right)),
                r_left.transpose() * Vector3::new(baseline, 0.0, 0.0),
            );
            return Ok(SettingsCameras::Stereo {
                left: calibration(left, resolution("LEFT.")?, t_bc)?,
                right: calibration(right, resolution("RIGHT.")?, t_bc.compose(&t_c1_c2))?,
            });
        }
        let size = resolution("Camera.")?;
        // ORB-SLAM3 resizes the images to these (and scales the intrinsics): not done here,
        // so refused rather than ignored.
        for key in ["Camera.newWidth", "Camera.newHeight"] {
            if let Some(value) = self.yaml.optional_number(key)? {
                return Err(self
                    .yaml
                    .bad(key, value, "resizing the images is not supported"));
            }
        }
        let camera1 = self.camera(self.keys.camera1, model)?;
        let fx = camera1.pinhole().fx;
        let left = calibration(camera1, size, t_bc)?;
        if let Some(factor) = self.yaml.optional_number(self.keys.depth_map_factor)? {
            let key = self.keys.depth_map_factor;
            if factor <= 0.0 {
                return Err(self.yaml.bad(key, factor, "must be > 0"));
            }
            return Ok(SettingsCameras::Rgbd {
                camera: left,
                baseline: self.baseline(fx)?,
                depth_map_factor: factor,
            });
        }
        if model != Model::Rectified && self.yaml.has("Camera2.fx") {
            let t_c1_c2 = self.transform(self.keys.t_c1_c2)?;
            let right = self.camera("Camera2.", model)?;
            return Ok(SettingsCameras::Stereo {
                left,
                right: calibration(right, size, t_bc.compose(&t_c1_c2))?,
            });
        }
        let has_baseline = if old {
            self.yaml.has("Camera.bf")
        } else {
            self.yaml.has("Stereo.b")
        };
        if model == Model::Rectified || has_baseline {
            return Ok(SettingsCameras::RectifiedStereo {
                left,
                baseline: self.baseline(fx)?,
            });
        }
        Ok(SettingsCameras::Monocular(left))
    }

    /// The baseline: `Stereo.b`, or the old `Camera.bf` over `fx`.
    fn baseline(&self, fx: f64) -> Result<f64> {
        if std::ptr::eq(self.keys, &OLD_KEYS) {
            Ok(self.yaml.positive("Camera.bf")? / fx)
        } else {
            self.yaml.positive("Stereo.b")
        }
    }

    /// Camera `prefix` (`Camera1.`, `Camera2.`, `Camera.`) of `model`.
    fn camera(&self, prefix: &str, model: Model) -> Result<Camera> {
        let number = |name: &str| self.yaml.number(&format!("{prefix}{name}"));
        let focal = |name: &str| self.yaml.positive(&format!("{prefix}{name}"));
        let intrinsics = [focal("fx")?, focal("fy")?, number("cx")?, number("cy")?];
        let (distortion_model, coefficients) = match model {
            Model::Rectified => ("radial-tangential", vec![0.0; 4]),
            Model::PinHole if !self.yaml.has(&format!("{prefix}k1")) => {
                ("radial-tangential", vec![0.0; 4])
            }
            Model::PinHole => {
                let mut k = vec![number("k1")?, number("k2")?, number("p1")?, number("p2")?];
                if let Some(k3) = self.yaml.optional_number(&format!("{prefix}k3"))? {
                    k.push(k3);
                }
                ("radial-tangential", k)
            }
            Model::KannalaBrandt8 => (
                "equidistant",
                vec![number("k1")?, number("k2")?, number("k3")?, number("k4")?],
            ),
        };
        Camera::from_kalibr("pinhole", &intrinsics, distortion_model, &coefficients).map_err(|e| {
            self.yaml.bad(
                &format!("{prefix}fx"),
                format!("{intrinsics:?} {coefficients:?}"),
                e.to_string(),
            )
        })
    }

    /// A raw camera of the old files' pre-rectification (`LEFT.K`, `LEFT.D`) and its
    /// rectifying rotation `LEFT.R`.
    fn rectified_side(&self, prefix: &str) -> Result<(Camera, Matrix3<f64>)> {
        let matrix = |name: &str, shapes: &[(usize, usize)]| {
            let key = format!("{prefix}{name}");
            self.yaml
                .optional_matrix(&key, shapes)?
                .ok_or_else(|| self.yaml.missing(&key))
        };
        let k = matrix("K", &[(3, 3)])?;
        let d = matrix("D", &[(1, 4), (1, 5), (4, 1), (5, 1)])?;
        let r = matrix("R", &[(3, 3)])?;
        let key_k = format!("{prefix}K");
        for (value, what) in [(k[(0, 0)], "fx"), (k[(1, 1)], "fy")] {
            if value <= 0.0 {
                return Err(self.yaml.bad(&key_k, value, format!("{what} must be > 0")));
            }
        }
        let intrinsics = [k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]];
        let coefficients: Vec<f64> = d.iter().copied().collect();
        let camera =
            Camera::from_kalibr("pinhole", &intrinsics, "radial-tangential", &coefficients)
                .map_err(|e| self.yaml.bad(&key_k, k.clone(), e.to_string()))?;
        let mut r4 = Matrix4::identity();
        r4.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        rigid(&r4).map_err(|reason| self.yaml.bad(&format!("{prefix}R"), r.clone(), reason))?;
        Ok((camera, r.fixed_view::<3, 3>(0, 0).into_owned()))
    }

    /// The baseline of the old files' rectified pair: `RIGHT.P`'s `-fx · b` over its `fx`.
    fn rectified_baseline(&self) -> Result<f64> {
        let key = "RIGHT.P";
        let p = self
            .yaml
            .optional_matrix(key, &[(3, 4)])?
            .ok_or_else(|| self.yaml.missing(key))?;
        let baseline = -p[(0, 3)] / p[(0, 0)];
        if baseline.is_finite() && baseline > 0.0 {
            Ok(baseline)
        } else {
            Err(self
                .yaml
                .bad(key, p, "-P[0,3] / P[0,0] must be a baseline > 0"))
        }
    }

    /// The IMU, when the file has `IMU.NoiseGyro`.
    fn imu(&self) -> Result<Option<ImuCalibration>> {
        if !self.yaml.has("IMU.NoiseGyro") {
            return Ok(None);
        }
        let noise = ImuNoise::new(
            self.yaml.positive("IMU.NoiseGyro")?,
            self.yaml.positive("IMU.NoiseAcc")?,
            self.yaml.positive("IMU.GyroWalk")?,
            self.yaml.positive("IMU.AccWalk")?,
        )
        .map_err(|e| {
            self.yaml
                .bad("IMU.NoiseGyro", e.to_string(), "bad IMU noise")
        })?;
        Ok(Some(ImuCalibration {
            t_bi: Se3::identity(),
            rate_hz: self.yaml.positive("IMU.Frequency")?,
            noise,
        }))
    }

    /// The ORB extractor, when the file has `ORBextractor.nFeatures`.
    fn orb(&self) -> Result<Option<OrbParameters>> {
        if !self.yaml.has("ORBextractor.nFeatures") {
            return Ok(None);
        }
        let count = |name: &str, range| {
            let key = format!("ORBextractor.{name}");
            self.yaml
                .optional_count(&key, range)?
                .ok_or_else(|| self.yaml.missing(&key))
        };
        let scale_key = "ORBextractor.scaleFactor";
        let scale_factor = self.yaml.number(scale_key)?;
        if scale_factor <= 1.0 {
            return Err(self.yaml.bad(scale_key, scale_factor, "must be > 1"));
        }
        Ok(Some(OrbParameters {
            n_features: count("nFeatures", 1..=1_000_000)?,
            scale_factor,
            n_levels: count("nLevels", 1..=32)?,
            ini_th_fast: count("iniThFAST", 1..=255)? as u8,
            min_th_fast: count("minThFAST", 1..=255)? as u8,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    /// A TUM-like RGB-D file of the 1.0 dialect, with `extra` lines appended and the lines
    /// starting with `drop` left out.
    fn rgbd(drop: &str, extra: &str) -> String {
        let base = "%YAML:1.0\nFile.version: \"1.0\"\nCamera.type: \"PinHole\"\n\
                    Camera1.fx: 500.0\nCamera1.fy: 501.0\nCamera1.cx: 320.0\nCamera1.cy: 240.0\n\
                    Camera.width: 640\nCamera.height: 480\nCamera.fps: 30\nStereo.b: 0.08\n\
                    RGBD.DepthMapFactor: 5000.0\n";
        let mut text: String = base
            .lines()
            .filter(|l| drop.is_empty() || !l.starts_with(drop))
            .map(|l| format!("{l}\n"))
            .collect();
        text.push_str(extra);
        text
    }

    fn parse(text: &str) -> Result<OrbSlamSettings> {
        parse_orb_slam_settings(Path::new("rig.yaml"), text)
    }

    /// The error's key and value, checking that its message names the file.
    fn key_and_value(text: &str) -> (String, String) {
        let e = parse(text).unwrap_err();
        assert!(e.to_string().starts_with("rig.yaml: "), "{e}");
        match e {
            Error::BadValue { key, value, .. } => (key, value),
            Error::MissingKey { key, .. } => (key, String::new()),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn an_rgbd_file_reads_its_camera_baseline_and_depth_factor() {
        let s = parse(&rgbd("", "Stereo.ThDepth: 40.0\n")).unwrap();
        let SettingsCameras::Rgbd {
            camera,
            baseline,
            depth_map_factor,
        } = s.cameras
        else {
            panic!("{:?}", s.cameras)
        };
        assert_eq!(camera.camera.pinhole().fy, 501.0);
        assert_eq!(camera.resolution, (640, 480));
        assert_eq!((baseline, depth_map_factor), (0.08, 5000.0));
        assert_eq!(s.close_depth_baselines, Some(40.0));
        assert!(s.imu.is_none() && s.orb.is_none());
    }

    #[test]
    fn a_missing_key_is_named() {
        assert_eq!(key_and_value(&rgbd("Camera1.fy", "")).0, "Camera1.fy");
        assert_eq!(key_and_value(&rgbd("Camera.fps", "")).0, "Camera.fps");
        let imu = "IMU.NoiseGyro: 1e-4\nIMU.NoiseAcc: 1e-3\nIMU.GyroWalk: 1e-5\nIMU.AccWalk: 1e-3\n\
                   IMU.Frequency: 200\n";
        assert_eq!(key_and_value(&rgbd("", imu)).0, "IMU.T_b_c1");
    }

    #[test]
    fn nan_infinite_text_and_non_positive_intrinsics_are_refused_with_their_value() {
        for (line, value) in [
            ("Camera1.fx: .nan", "NaN"),
            ("Camera1.fx: nan", "NaN"),
            ("Camera1.fx: .inf", "inf"),
            ("Camera1.fx: -5.0", "-5"),
            ("Camera1.fx: 0", "0"),
            ("Camera1.fx: abc", "\"abc\""),
        ] {
            let (key, found) = key_and_value(&rgbd("Camera1.fx", &format!("{line}\n")));
            assert_eq!(
                (key.as_str(), found.as_str()),
                ("Camera1.fx", value),
                "{line}"
            );
        }
        let (key, value) = key_and_value(&rgbd("Camera1.cx", "Camera1.cx: .nan\n"));
        assert_eq!((key.as_str(), value.as_str()), ("Camera1.cx", "NaN"));
    }

    #[test]
    fn a_matrix_of_the_wrong_size_is_refused_with_its_shape() {
        let imu = "IMU.NoiseGyro: 1e-4\nIMU.NoiseAcc: 1e-3\nIMU.GyroWalk: 1e-5\nIMU.AccWalk: 1e-3\n\
                   IMU.Frequency: 200\nIMU.T_b_c1: !!opencv-matrix\n   rows: 3\n   cols: 4\n   \
                   dt: f\n   data:[1,0,0,0, 0,1,0,0, 0,0,1,0]\n";
        let (key, value) = key_and_value(&rgbd("", imu));
        assert_eq!(
            (key.as_str(), value.as_str()),
            ("IMU.T_b_c1", "3x4 with 12 numbers")
        );
        // The right size but not a rotation.
        let skewed = imu
            .replace("rows: 3", "rows: 4")
            .replace("0,0,1,0]", "0,0,2,0, 0,0,0,1]");
        let (key, _) = key_and_value(&rgbd("", &skewed));
        assert_eq!(key, "IMU.T_b_c1");
    }

    #[test]
    fn malformed_yaml_an_unknown_model_version_and_a_resize_name_the_file() {
        let e = parse(&rgbd("", "Camera1.k1: [1, 2\n")).unwrap_err();
        assert!(
            matches!(e, Error::Yaml { .. }) && e.to_string().starts_with("rig.yaml"),
            "{e}"
        );
        let e = parse(&rgbd("Camera.type", "Camera.type: \"Omni\"\n")).unwrap_err();
        assert!(e.to_string().contains("Camera.type = \"Omni\""), "{e}");
        let (key, value) = key_and_value(&rgbd("File.version", "File.version: \"2.0\"\n"));
        assert_eq!((key.as_str(), value.as_str()), ("File.version", "\"2.0\""));
        let (key, _) = key_and_value(&rgbd("", "Camera.newWidth: 320\n"));
        assert_eq!(key, "Camera.newWidth");
    }

    #[test]
    fn the_old_dialect_reads_bf_as_fx_times_the_baseline() {
        let text = "%YAML:1.0\nCamera.fx: 400.0\nCamera.fy: 400.0\nCamera.cx: 320.0\n\
                    Camera.cy: 240.0\nCamera.width: 640\nCamera.height: 480\nCamera.fps: 10\n\
                    Camera.bf: 40.0\nThDepth: 35\nORBextractor.nFeatures: 2000\n\
                    ORBextractor.scaleFactor: 1.2\nORBextractor.nLevels: 8\n\
                    ORBextractor.iniThFAST: 20\nORBextractor.minThFAST: 7\n";
        let s = parse(text).unwrap();
        assert!(
            matches!(s.cameras, SettingsCameras::RectifiedStereo { baseline, .. } if baseline == 0.1),
            "{:?}",
            s.cameras
        );
        assert_eq!(
            s.orb.map(|o| (o.n_features, o.min_th_fast)),
            Some((2000, 7))
        );
        let bad = text.replace("nLevels: 8", "nLevels: 8.5");
        let (key, value) = key_and_value(&bad);
        assert_eq!(
            (key.as_str(), value.as_str()),
            ("ORBextractor.nLevels", "8.5")
        );
    }

    #[test]
    fn a_raw_pair_sits_where_its_rectification_puts_it() {
        // LEFT.R turns the left camera by 0.1 rad about y; RIGHT.R by 0.05; the rectified
        // right camera is 0.2 m right of the rectified left one.
        let rot = |a: f64| {
            let (s, c) = a.sin_cos();
            format!("[{c}, 0, {s}, 0, 1, 0, {}, 0, {c}]", -s)
        };
        let side = |name: &str, r: String, p03: f64| {
            format!(
                "{name}.width: 640\n{name}.height: 480\n\
                 {name}.K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [400, 0, 320, 0, 400, 240, 0, 0, 1]\n\
                 {name}.D: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data:[0.1, 0, 0, 0, 0]\n\
                 {name}.R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: {r}\n\
                 {name}.P: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d\n   data: [400, 0, 320, {p03}, 0, 400, 240, 0, 0, 0, 1, 0]\n"
            )
        };
        let text = format!(
            "%YAML:1.0\nCamera.fx: 400.0\nCamera.fy: 400.0\nCamera.cx: 320.0\nCamera.cy: 240.0\n\
             Camera.width: 640\nCamera.height: 480\nCamera.fps: 20\nCamera.bf: 80.0\n{}{}",
            side("LEFT", rot(0.1), 0.0),
            side("RIGHT", rot(0.05), -80.0)
        );
        let s = parse(&text).unwrap();
        let SettingsCameras::Stereo { left, right } = s.cameras else {
            panic!("{:?}", s.cameras)
        };
        assert_eq!(left.camera.k1(), 0.1);
        // The right centre in the left camera: R_l^T (0.2, 0, 0); the relative rotation
        // R_l^T R_r is 0.05 rad about y.
        let t_lr = left.t_bc.inverse().compose(&right.t_bc);
        let expected = So3::from_matrix(&Matrix3::new(
            0.1f64.cos(),
            0.0,
            -0.1f64.sin(),
            0.0,
            1.0,
            0.0,
            0.1f64.sin(),
            0.0,
            0.1f64.cos(),
        ))
        .act(&Vector3::new(0.2, 0.0, 0.0));
        assert!((t_lr.translation - expected).norm() < 1e-12, "{t_lr:?}");
        assert!((t_lr.rotation.log().norm() - 0.05).abs() < 1e-12);
    }
}
