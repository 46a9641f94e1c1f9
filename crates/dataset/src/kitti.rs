//! KITTI odometry sequences: `image_0/` + `image_1/` (or `image_l/` + `image_r/`) of rectified
//! gray stereo pairs, `calib.txt` with the projection matrices `P0`, `P1` of the rectified
//! cameras, optional `times.txt` (seconds, one per frame; 10 Hz when absent) and optional
//! `poses.txt` (the top 3x4 rows of `T_w_cam0` per frame, the ground truth).
//!
//! `calib.txt` is read with its `P0:` … `P3:` / `Tr:` labels, or as bare rows of 12 numbers in
//! the order P0, P1, P2, P3 (cut-down copies drop the labels). The pair is rectified already:
//! the left camera is an ideal pinhole from `P0`, and the baseline is `-P1[0][3] / P1[0][0]`.
//!
//! What a bad file does: `times.txt`, `calib.txt` and `poses.txt` describe the whole sequence,
//! and any bad row refuses it with the file, line and value. The images are read when loaded:
//! a missing right image, a corrupt or 16-bit one is that frame's error (a runner skips the
//! frame and goes on); the image size is the first left image's that has a readable header.

use std::path::{Path, PathBuf};

use slam_camera::{Camera, CameraCalibration, Pinhole};
use slam_optim::lie::{LieGroup, Se3};

use crate::error::{Error, Result};
use crate::euroc::StereoFrame;
use crate::text::{Monotonic, Separator, TextFile};
use crate::trajectory::{Trajectory, TrajectoryFormat};

/// KITTI's camera rate when a sequence has no `times.txt`, Hz.
pub const DEFAULT_RATE_HZ: f64 = 10.0;

/// The rectified stereo pair of a KITTI sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KittiCalibration {
    /// The left (reference) camera: the pinhole of `P0`, no distortion, image size of the
    /// first left image, `T_bc` identity (the left camera is the body).
    pub left: CameraCalibration,
    /// Distance between the camera centres, metres.
    pub baseline: f64,
}

impl KittiCalibration {
    /// `fx · baseline` (ORB-SLAM2's `bf`), pixel·metres.
    pub fn bf(&self) -> f64 {
        self.left.camera.pinhole().fx * self.baseline
    }

    /// The right camera in the left camera's frame, `T_left_right` (a shift along x).
    pub fn t_left_right(&self) -> Se3 {
        Se3::from_translation(nalgebra::Vector3::new(self.baseline, 0.0, 0.0))
    }
}

/// An opened KITTI odometry sequence.
#[derive(Debug, Clone)]
pub struct Kitti {
    /// The sequence folder.
    pub root: PathBuf,
    /// The stereo calibration.
    pub calibration: KittiCalibration,
    /// The stereo pairs in order; stamps from `times.txt` (or frame index / 10 Hz), in ns.
    pub stereo: Vec<StereoFrame>,
    /// `poses.txt` with the frames' stamps: left-camera poses `T_wc`, when the file exists.
    pub ground_truth: Option<Trajectory>,
}

impl Kitti {
    /// Opens a sequence folder: one frame per left image, its right image the one with the
    /// same file name (checked when loaded).
    pub fn open(root: impl AsRef<Path>) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        let (left_dir, right_dir) = [("image_0", "image_1"), ("image_l", "image_r")]
            .iter()
            .map(|(l, r)| (root.join(l), root.join(r)))
            .find(|(l, _)| l.is_dir())
            .ok_or_else(|| Error::Missing {
                path: root.join("image_0"),
                what: "KITTI left image folder (image_0 or image_l)",
            })?;
        let names = image_names(&left_dir)?;
        let (width, height) = first_size(&left_dir, &names)?;
        let stamps = read_times(&root.join("times.txt"), names.len())?;
        let rate_hz = mean_rate(&stamps).unwrap_or(DEFAULT_RATE_HZ);
        let calibration = read_calibration(&root.join("calib.txt"), (width, height), rate_hz)?;
        let mut stereo = Vec::with_capacity(names.len());
        for (name, &t) in names.iter().zip(&stamps) {
            stereo.push(StereoFrame {
                stamp_ns: (t * 1e9).round() as i64,
                left: left_dir.join(name),
                right: right_dir.join(name),
            });
        }
        let mut kitti = Self {
            root,
            calibration,
            stereo,
            ground_truth: None,
        };
        let poses = kitti.root.join("poses.txt");
        if poses.is_file() {
            let unstamped = Trajectory::read(&poses, TrajectoryFormat::Kitti)?;
            kitti.ground_truth = Some(kitti.stamped(unstamped)?);
        }
        Ok(kitti)
    }

    /// A trajectory with the sequence's stamps: a KITTI file's rows (no stamps) take the
    /// frames' stamps, one row per frame; a stamped trajectory is returned as it is.
    pub fn stamped(&self, trajectory: Trajectory) -> Result<Trajectory> {
        if trajectory.stamps.is_some() {
            return Ok(trajectory);
        }
        if trajectory.len() != self.stereo.len() {
            return Err(Error::FrameCount {
                path: self.root.clone(),
                what: "poses",
                found: trajectory.len(),
                frames: self.stereo.len(),
            });
        }
        let stamps = self
            .stereo
            .iter()
            .map(|f| f.stamp_ns as f64 * 1e-9)
            .collect();
        Ok(Trajectory {
            stamps: Some(stamps),
            poses: trajectory.poses,
        })
    }
}

/// The `.png` file names of a folder, sorted.
fn image_names(dir: &Path) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(Error::io(dir))? {
        let entry = entry.map_err(Error::io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.to_ascii_lowercase().ends_with(".png") {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

/// The size of the first image of `names` in `dir` whose header reads; the first one's error
/// when none does.
fn first_size(dir: &Path, names: &[String]) -> Result<(u32, u32)> {
    let mut first_error = None;
    for name in names {
        let path = dir.join(name);
        match image::image_dimensions(&path) {
            Ok(size) => return Ok(size),
            Err(source) => {
                first_error.get_or_insert(Error::Image { path, source });
            }
        }
    }
    Err(first_error.unwrap_or_else(|| Error::Missing {
        path: dir.to_path_buf(),
        what: "KITTI left images (*.png)",
    }))
}

/// `n` stamps in seconds: `times.txt` when it exists (one strictly increasing number a row,
/// exactly one per frame), else frame index / 10 Hz.
fn read_times(path: &Path, n: usize) -> Result<Vec<f64>> {
    if !path.is_file() {
        return Ok((0..n).map(|i| i as f64 / DEFAULT_RATE_HZ).collect());
    }
    let stamps = TextFile::read(path)?.stamped_rows(
        Separator::Whitespace,
        (1, 1),
        Monotonic::strict(),
        |row| row.f64(0),
        |_, t| Ok(t),
    )?;
    if stamps.len() != n {
        return Err(Error::FrameCount {
            path: path.to_path_buf(),
            what: "stamps",
            found: stamps.len(),
            frames: n,
        });
    }
    Ok(stamps)
}

/// The mean frame rate of the stamps, when there are two or more.
fn mean_rate(stamps: &[f64]) -> Option<f64> {
    let (first, last) = (stamps.first()?, stamps.last()?);
    (stamps.len() > 1 && last > first).then(|| (stamps.len() - 1) as f64 / (last - first))
}

/// `P0` and `P1` of `calib.txt` into the left camera and the baseline.
fn read_calibration(path: &Path, resolution: (u32, u32), rate_hz: f64) -> Result<KittiCalibration> {
    let file = TextFile::read(path)?;
    let mut unlabelled = 0;
    let (mut p0, mut p1) = (None, None);
    for row in file.rows(Separator::Whitespace) {
        let label = row.fields[0].strip_suffix(':');
        let (name, first) = match label {
            Some(name) => (name.to_string(), 1),
            None => {
                unlabelled += 1;
                (format!("P{}", unlabelled - 1), 0)
            }
        };
        if name != "P0" && name != "P1" {
            continue;
        }
        row.expect_fields(first + 12, first + 12)?;
        let mut p = [0.0; 12];
        for (k, v) in p.iter_mut().enumerate() {
            *v = row.f64(first + k)?;
        }
        if name == "P0" {
            p0 = Some((p, row.line));
        } else {
            p1 = Some((p, row.line));
        }
    }
    let missing = |what| Error::Parse {
        path: path.to_path_buf(),
        line: 1,
        message: format!("no {what} row"),
    };
    let (p0, line0) = p0.ok_or_else(|| missing("P0"))?;
    let (p1, line1) = p1.ok_or_else(|| missing("P1"))?;
    let bad = |line, message: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let pinhole = Pinhole::new(p0[0], p0[5], p0[2], p0[6])
        .map_err(|e| bad(line0, format!("P0 is not a camera matrix: {e}")))?;
    let baseline = -p1[3] / p1[0];
    if !(baseline.is_finite() && baseline > 0.0) {
        return Err(bad(
            line1,
            format!("P1 gives no positive baseline: -P1[0][3] / P1[0][0] = {baseline}"),
        ));
    }
    let camera = Camera::from_kalibr(
        "pinhole",
        &[pinhole.fx, pinhole.fy, pinhole.cx, pinhole.cy],
        "radial-tangential",
        &[0.0; 4],
    )
    .map_err(|e| bad(line0, e.to_string()))?;
    let left = CameraCalibration::new(camera, resolution, Se3::identity(), rate_hz)
        .map_err(|e| bad(line0, e.to_string()))?;
    Ok(KittiCalibration { left, baseline })
}
