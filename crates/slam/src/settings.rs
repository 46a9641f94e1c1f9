//! A rig and the ORB and tracking settings from the files users already have for their
//! sensors: an ORB-SLAM3 settings YAML, a Kalibr calibration (a camchain, or a folder with
//! `camchain*.yaml` and `imu*.yaml`), or a EuRoC calibration folder (`cam0/sensor.yaml`,
//! `cam1/sensor.yaml`, `imu0/sensor.yaml`). The files are read by slam-dataset; this module
//! maps what they say onto a [`Rig`] and [`RunSettings`] (`--settings FILE` of the runners).

use std::path::{Path, PathBuf};

use slam_dataset::{
    KalibrRig, OrbParameters, OrbSlamSettings, SettingsCameras, read_camera_yaml, read_imu_yaml,
    read_kalibr, read_orb_slam_settings,
};
use slam_orb::OrbConfig;

use crate::config::{Cameras, DepthOverrides, Rig};
use crate::error::{Error, Result};
use crate::run::RunSettings;
use crate::sequence::Sequence;

/// What a settings file sets of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The file or folder it was read from.
    pub source: PathBuf,
    /// The rig, replacing the sequence's calibration.
    pub rig: Rig,
    /// The ORB extractor's settings, where the file has them.
    pub orb: Option<OrbParameters>,
    /// ORB-SLAM's `ThDepth`, where the file has it.
    pub close_depth_baselines: Option<f64>,
}

impl Settings {
    /// Reads `path` for a run over `sequence`: a folder is a EuRoC or Kalibr calibration, a
    /// file whose top level has `cam0:` a Kalibr camchain, any other file ORB-SLAM3's
    /// settings. The sequence gives what a file may lack (a Kalibr camera's frame rate) and
    /// is checked against the rig (stereo or RGB-D, the depth images' unit).
    pub fn load(path: &Path, sequence: &Sequence) -> Result<Self> {
        let settings = if path.is_dir() {
            Self::from_folder(path, sequence)?
        } else if is_camchain(path)? {
            Self::from_kalibr(path, None, sequence)?
        } else {
            Self::from_orb_slam(path, &read_orb_slam_settings(path)?, sequence)?
        };
        let rgbd_rig = matches!(settings.rig.cameras, Cameras::Rgbd { .. });
        if rgbd_rig != sequence.is_rgbd() {
            let (rig, frames) = match rgbd_rig {
                true => ("an RGB-D camera", "stereo pairs"),
                false => ("stereo cameras", "RGB-D images"),
            };
            return Err(Error::Usage(format!(
                "{}: its rig has {rig}, the sequence {frames}",
                path.display()
            )));
        }
        Ok(settings)
    }

    /// `run` with this rig, and the file's ORB extractor and `ThDepth` where it has them.
    pub fn apply(&self, run: &RunSettings) -> RunSettings {
        let mut run = run.clone();
        run.rig = Some(self.rig);
        if let Some(orb) = self.orb {
            run.orb = OrbConfig {
                n_features: orb.n_features as usize,
                scale_factor: orb.scale_factor as f32,
                n_levels: orb.n_levels as usize,
                ini_th_fast: orb.ini_th_fast,
                min_th_fast: orb.min_th_fast,
                ..run.orb
            };
        }
        if let Some(th_depth) = self.close_depth_baselines {
            run.tracker.close_depth_baselines = th_depth;
        }
        run
    }

    /// ORB-SLAM3's settings as a rig: its depth factor must be the sequence's own (TUM's
    /// depth PNGs are read in 1/5000 m), a monocular file makes no rig of the runners.
    fn from_orb_slam(path: &Path, file: &OrbSlamSettings, sequence: &Sequence) -> Result<Self> {
        let cameras = match file.cameras {
            SettingsCameras::Rgbd {
                camera,
                baseline,
                depth_map_factor,
            } => {
                if matches!(sequence, Sequence::Tum(..))
                    && depth_map_factor != slam_dataset::tum::DEPTH_SCALE
                {
                    return Err(Error::Usage(format!(
                        "{}: RGBD.DepthMapFactor = {depth_map_factor}: a TUM sequence's depth \
                         images are in 1/{} m",
                        path.display(),
                        slam_dataset::tum::DEPTH_SCALE
                    )));
                }
                let simulated = matches!(sequence, Sequence::Simulated(_));
                Cameras::Rgbd {
                    camera,
                    bf: baseline * camera.camera.pinhole().fx,
                    depth: DepthOverrides::default().sensor(simulated),
                }
            }
            other => stereo(path, other)?,
        };
        Ok(Self {
            source: path.to_path_buf(),
            rig: Rig {
                cameras,
                imu: file.imu,
            },
            orb: file.orb,
            close_depth_baselines: file.close_depth_baselines,
        })
    }

    /// A Kalibr camchain (and IMU yaml); its cameras run at the sequence's frame rate.
    fn from_kalibr(camchain: &Path, imu: Option<&Path>, sequence: &Sequence) -> Result<Self> {
        let KalibrRig { cameras, imu } = read_kalibr(camchain, imu, frame_rate_hz(sequence)?)?;
        Ok(Self {
            source: camchain.to_path_buf(),
            rig: Rig {
                cameras: stereo(camchain, cameras)?,
                imu,
            },
            orb: None,
            close_depth_baselines: None,
        })
    }

    /// A EuRoC calibration folder (`cam0/sensor.yaml`, ...) or a Kalibr one (one
    /// `camchain*.yaml`, at most one `imu*.yaml`).
    fn from_folder(dir: &Path, sequence: &Sequence) -> Result<Self> {
        let euroc = dir.join("cam0/sensor.yaml");
        if euroc.is_file() {
            let imu = dir.join("imu0/sensor.yaml");
            return Ok(Self {
                source: dir.to_path_buf(),
                rig: Rig {
                    cameras: Cameras::Stereo {
                        left: read_camera_yaml(euroc)?,
                        right: read_camera_yaml(dir.join("cam1/sensor.yaml"))?,
                    },
                    imu: imu.is_file().then(|| read_imu_yaml(imu)).transpose()?,
                },
                orb: None,
                close_depth_baselines: None,
            });
        }
        let camchain = only_file(dir, "camchain")?.ok_or_else(|| {
            Error::Usage(format!(
                "{}: neither cam0/sensor.yaml (EuRoC) nor a camchain*.yaml (Kalibr)",
                dir.display()
            ))
        })?;
        Self::from_kalibr(&camchain, only_file(dir, "imu")?.as_deref(), sequence)
    }
}

/// The stereo cameras of a settings file.
fn stereo(path: &Path, cameras: SettingsCameras) -> Result<Cameras> {
    match cameras {
        SettingsCameras::Stereo { left, right } => Ok(Cameras::Stereo { left, right }),
        SettingsCameras::RectifiedStereo { left, baseline } => {
            Ok(Cameras::RectifiedStereo { left, baseline })
        }
        SettingsCameras::Monocular(_) => Err(Error::Usage(format!(
            "{}: one camera only: the runners need a stereo pair or an RGB-D camera",
            path.display()
        ))),
        SettingsCameras::Rgbd { .. } => Err(Error::Usage(format!(
            "{}: an RGB-D camera where a stereo pair was expected",
            path.display()
        ))),
    }
}

/// Whether `path` is a Kalibr camchain: a line `cam0:` at its top level.
fn is_camchain(path: &Path) -> Result<bool> {
    let text = std::fs::read_to_string(path).map_err(|source| slam_dataset::Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(text.lines().any(|l| l.trim_end() == "cam0:"))
}

/// The one `{prefix}*.yaml` of `dir`, `None` without one; two are an error.
fn only_file(dir: &Path, prefix: &str) -> Result<Option<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|source| slam_dataset::Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(prefix) && n.ends_with(".yaml"))
        })
        .collect();
    found.sort();
    match found.len() {
        0 | 1 => Ok(found.pop()),
        _ => Err(Error::Usage(format!(
            "{}: more than one {prefix}*.yaml: {found:?}",
            dir.display()
        ))),
    }
}

/// The sequence's mean frame rate from its first and last stamps.
fn frame_rate_hz(sequence: &Sequence) -> Result<f64> {
    let last = sequence.len().saturating_sub(1);
    match (sequence.stamp_ns(0), sequence.stamp_ns(last)) {
        (Some(first), Some(end)) if end > first => Ok(last as f64 / ((end - first) as f64 * 1e-9)),
        _ => Err(Error::Rig(
            "a frame rate needs two frames of different stamps".into(),
        )),
    }
}
