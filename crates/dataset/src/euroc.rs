//! EuRoC MAV datasets in the ASL layout: `mav0/{cam0,cam1,imu0}` and the ground truth from
//! `state_groundtruth_estimate0` (or its short name `gt0`), `vicon0` or `leica0` (the first
//! that has a `data.csv`).
//!
//! Stamps stay the file's `i64` nanoseconds. Images are not read when the dataset is opened;
//! [`StereoFrame::load`] reads them, and a missing, corrupt or 16-bit image is that frame's
//! error (a runner skips the frame and goes on) rather than the whole sequence's.
//!
//! A stereo frame is a stamp listed by both cameras. Rows of one camera without a partner in
//! the other (EuRoC sequences have a few, and cut-down copies often list more rows in one
//! `data.csv` than they hold images) are reported in [`Euroc::unpaired`], not silently
//! dropped.
//!
//! What a bad file does: a camera's `data.csv` is an index, and any bad row in it (a wrong
//! field count, a stamp that is not an integer, a stamp not after the previous one, bytes that
//! are not UTF-8) refuses the sequence with the file, line and value, since a guess would pair
//! the wrong images. `imu0/data.csv` is a record of samples: a row whose fields do not parse
//! (a wrong field count, a value that is not a finite number, bytes that are not UTF-8) is one
//! bad sample, dropped and listed in [`SensorFolder::skipped`]; a stamp not after the previous one still refuses the
//! file (dropping every row after one corrupted stamp far ahead would lose the record's rest).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use slam_camera::CameraCalibration;
use slam_optim::lie::{Se3, So3};
use slam_preint::ImuSample;

use crate::error::{Error, Result, SkippedRow};
use crate::image_file;
use crate::sensor::{ImuCalibration, read_camera_yaml, read_imu_yaml};
use crate::text::{Monotonic, Row, Separator, TextFile};

/// One row of a camera's `data.csv`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageEntry {
    /// Stamp in nanoseconds.
    pub stamp_ns: i64,
    /// The image file (`camN/data/<filename as listed>`).
    pub path: PathBuf,
    /// The 1-based line of `data.csv` that lists it.
    pub line: usize,
}

impl ImageEntry {
    /// Decodes the image (8-bit gray or colour) as 8-bit gray.
    pub fn load(&self) -> Result<image::GrayImage> {
        image_file::gray(&self.path)
    }
}

/// A sensor folder of the ASL layout (`camN`, `imu0`): its calibration (when `sensor.yaml`
/// exists) and the records of its `data.csv`.
#[derive(Debug, Clone)]
pub struct SensorFolder<C, R> {
    /// `sensor.yaml`.
    pub calibration: Option<C>,
    /// Every row of `data.csv`, in time order.
    pub rows: Vec<R>,
    /// Rows of `data.csv` dropped as bad samples (IMU only: a camera's bad row is an error).
    pub skipped: Vec<SkippedRow>,
}

/// A camera folder: its calibration and its listed images.
pub type CameraFolder = SensorFolder<CameraCalibration, ImageEntry>;

/// A left/right pair with the same stamp.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StereoFrame {
    /// Stamp in nanoseconds.
    pub stamp_ns: i64,
    /// The cam0 image.
    pub left: PathBuf,
    /// The cam1 image.
    pub right: PathBuf,
}

impl StereoFrame {
    /// Decodes both images (8-bit gray or colour) as 8-bit gray.
    pub fn load(&self) -> Result<(image::GrayImage, image::GrayImage)> {
        Ok((
            image_file::gray(&self.left)?,
            image_file::gray(&self.right)?,
        ))
    }
}

/// A camera row without a partner in the other camera.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unpaired {
    /// 0 for cam0, 1 for cam1.
    pub camera: usize,
    /// Its stamp.
    pub stamp_ns: i64,
    /// Its line in that camera's `data.csv`.
    pub line: usize,
}

/// One row of `imu0/data.csv`: the file's stamp and the sample (`w_RS_S`, `a_RS_S`, in the
/// IMU frame; its time `ns as f64 * 1e-9` seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedImuSample {
    /// Stamp in nanoseconds, as written.
    pub stamp_ns: i64,
    /// The reading.
    pub sample: ImuSample,
}

/// The IMU folder: its calibration and its samples.
pub type Imu = SensorFolder<ImuCalibration, StampedImuSample>;

/// One ground-truth row. `state_groundtruth_estimate0` has everything, `vicon0` a pose, and
/// `leica0` a position only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruthState {
    /// Stamp in nanoseconds.
    pub stamp_ns: i64,
    /// Position of the tracked frame in the world, m.
    pub position: Vector3<f64>,
    /// Its orientation (`q_RS`, from `w x y z`), when the source has one.
    pub rotation: Option<So3>,
    /// Velocity in the world, m/s.
    pub velocity: Option<Vector3<f64>>,
    /// Gyroscope bias, rad/s.
    pub gyro_bias: Option<Vector3<f64>>,
    /// Accelerometer bias, m/s².
    pub accel_bias: Option<Vector3<f64>>,
}

impl GroundTruthState {
    /// The pose `T_wb`, when the source has orientations.
    pub fn pose(&self) -> Option<Se3> {
        self.rotation.map(|r| Se3::new(r, self.position))
    }
}

/// Ground truth and where it came from.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    /// The folder it was read from (`state_groundtruth_estimate0`, `gt0`, `vicon0`, `leica0`).
    pub source: String,
    /// The rows, in time order.
    pub states: Vec<GroundTruthState>,
}

impl GroundTruth {
    /// Reads a ground-truth `data.csv` of the EuRoC layout: 4 (position), 8 (pose) or 17
    /// (state: pose, velocity, gyro and accel bias) columns, stamps in nanoseconds (a decimal
    /// fraction allowed) that never decrease. The source is the file's folder name.
    pub fn read(csv: impl AsRef<Path>) -> Result<Self> {
        read_ground_truth(csv.as_ref())
    }

    /// As a trajectory with stamps in seconds; `None` without orientations (leica0).
    pub fn trajectory(&self) -> Option<crate::Trajectory> {
        let poses = self
            .states
            .iter()
            .map(GroundTruthState::pose)
            .collect::<Option<Vec<_>>>()?;
        let stamps = self
            .states
            .iter()
            .map(|s| s.stamp_ns as f64 / 1e9)
            .collect();
        crate::Trajectory::stamped(stamps, poses)
    }
}

/// A sensor event for a tracker, in time order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event<'a> {
    /// A stereo pair.
    Stereo(&'a StereoFrame),
    /// An IMU sample.
    Imu(&'a StampedImuSample),
}

impl Event<'_> {
    /// The event's stamp in nanoseconds.
    pub fn stamp_ns(&self) -> i64 {
        match self {
            Event::Stereo(f) => f.stamp_ns,
            Event::Imu(s) => s.stamp_ns,
        }
    }
}

/// An opened EuRoC sequence.
#[derive(Debug, Clone)]
pub struct Euroc {
    /// The `mav0` folder.
    pub mav0: PathBuf,
    /// `cam0` (left), when present.
    pub cam0: Option<CameraFolder>,
    /// `cam1` (right), when present.
    pub cam1: Option<CameraFolder>,
    /// `imu0`, when present.
    pub imu: Option<Imu>,
    /// Ground truth, when one of the sources has a `data.csv`.
    pub ground_truth: Option<GroundTruth>,
    /// GNSS fixes of `gnss0/data.csv`, when present (slam-sim's outdoor sequences write it;
    /// their stamps are the file's nanoseconds as seconds).
    pub gnss: Option<Vec<slam_gnss::GnssFix>>,
    /// Stamps listed by both cameras (their images are checked when loaded).
    pub stereo: Vec<StereoFrame>,
    /// Camera rows without a partner in the other camera.
    pub unpaired: Vec<Unpaired>,
}

/// The ground-truth folders, in order of preference (`gt0` is the state estimate's folder in
/// cut-down copies such as the shared `V1_02_medium_imu_gt`).
const GROUND_TRUTH: [&str; 4] = ["state_groundtruth_estimate0", "gt0", "vicon0", "leica0"];

impl Euroc {
    /// Opens a sequence: `path` is the `mav0` folder or the folder that contains it. Reads every
    /// listing, calibration and the IMU and ground-truth records (see the module docs for what a
    /// bad row does); the images are read by [`StereoFrame::load`].
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let mav0 = if path.join("mav0").is_dir() {
            path.join("mav0")
        } else {
            path.to_path_buf()
        };
        if !mav0.is_dir() {
            return Err(Error::Missing {
                path: mav0,
                what: "EuRoC mav0 folder",
            });
        }
        let cam0 = read_camera(&mav0.join("cam0"))?;
        let cam1 = read_camera(&mav0.join("cam1"))?;
        let imu = read_imu(&mav0.join("imu0"))?;
        let ground_truth = GROUND_TRUTH
            .iter()
            .map(|name| mav0.join(name))
            .find(|dir| dir.join("data.csv").is_file())
            .map(|dir| read_ground_truth(&dir.join("data.csv")))
            .transpose()?;
        let gnss_csv = mav0.join("gnss0").join("data.csv");
        let gnss = gnss_csv
            .is_file()
            .then(|| crate::gnss::read_fix_csv(&gnss_csv))
            .transpose()?;
        let (stereo, unpaired) = match (&cam0, &cam1) {
            (Some(left), Some(right)) => pair(left, right),
            _ => (Vec::new(), Vec::new()),
        };
        Ok(Self {
            mav0,
            cam0,
            cam1,
            imu,
            ground_truth,
            gnss,
            stereo,
            unpaired,
        })
    }

    /// Stereo frames and IMU samples merged in time order; at equal stamps the IMU sample
    /// comes first, so a tracker has the inertial data up to the frame when it sees the frame.
    pub fn events(&self) -> impl Iterator<Item = Event<'_>> {
        let imu: &[StampedImuSample] = self.imu.as_ref().map_or(&[], |i| &i.rows);
        let mut frames = self.stereo.iter().peekable();
        let mut samples = imu.iter().peekable();
        std::iter::from_fn(move || match (frames.peek(), samples.peek()) {
            (Some(f), Some(s)) if s.stamp_ns <= f.stamp_ns => samples.next().map(Event::Imu),
            (Some(_), _) => frames.next().map(Event::Stereo),
            (None, Some(_)) => samples.next().map(Event::Imu),
            (None, None) => None,
        })
    }
}

/// Merge-joins two stamp-ordered listings.
fn pair(left: &CameraFolder, right: &CameraFolder) -> (Vec<StereoFrame>, Vec<Unpaired>) {
    let (l, r) = (&left.rows, &right.rows);
    let (mut i, mut j) = (0, 0);
    let (mut stereo, mut unpaired) = (Vec::new(), Vec::new());
    let alone = |camera, e: &ImageEntry| Unpaired {
        camera,
        stamp_ns: e.stamp_ns,
        line: e.line,
    };
    loop {
        match (l.get(i), r.get(j)) {
            (Some(a), Some(b)) if a.stamp_ns == b.stamp_ns => {
                stereo.push(StereoFrame {
                    stamp_ns: a.stamp_ns,
                    left: a.path.clone(),
                    right: b.path.clone(),
                });
                (i, j) = (i + 1, j + 1);
            }
            (Some(a), Some(b)) if a.stamp_ns < b.stamp_ns => {
                unpaired.push(alone(0, a));
                i += 1;
            }
            (Some(a), None) => {
                unpaired.push(alone(0, a));
                i += 1;
            }
            (_, Some(b)) => {
                unpaired.push(alone(1, b));
                j += 1;
            }
            (None, None) => return (stereo, unpaired),
        }
    }
}

fn read_camera(dir: &Path) -> Result<Option<CameraFolder>> {
    read_sensor_folder(
        dir,
        (2, BadRow::Refuse),
        |row, stamp_ns| {
            let name = row.field(1)?;
            if name.is_empty() {
                return Err(row.error("empty file name"));
            }
            Ok(ImageEntry {
                stamp_ns,
                path: dir.join("data").join(name),
                line: row.line,
            })
        },
        |yaml: &Path| read_camera_yaml(yaml),
    )
}

fn read_imu(dir: &Path) -> Result<Option<Imu>> {
    read_sensor_folder(
        dir,
        (7, BadRow::Skip),
        |row, stamp_ns| {
            Ok(StampedImuSample {
                stamp_ns,
                sample: ImuSample::new(stamp_ns as f64 * 1e-9, row.vector3(1)?, row.vector3(4)?),
            })
        },
        |yaml: &Path| read_imu_yaml(yaml),
    )
}

/// What a row of `data.csv` that does not parse does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BadRow {
    /// Refuses the file (an index of images).
    Refuse,
    /// Is dropped and listed (a record of samples).
    Skip,
}

/// A sensor folder's `data.csv` (`fields` columns, strictly increasing nanosecond stamps,
/// rows made into records by `record`, a row that does not parse handled as `bad`) and its
/// `sensor.yaml` when present; `None` without `data.csv`.
fn read_sensor_folder<C, T>(
    dir: &Path,
    (fields, bad): (usize, BadRow),
    record: impl FnMut(&Row<'_>, i64) -> Result<T>,
    read_yaml: impl Fn(&Path) -> Result<C>,
) -> Result<Option<SensorFolder<C, T>>> {
    let csv = dir.join("data.csv");
    if !csv.is_file() {
        return Ok(None);
    }
    let file = match bad {
        BadRow::Refuse => TextFile::read(&csv)?,
        BadRow::Skip => TextFile::read_lossy(&csv)?,
    };
    let (separator, order, stamp) = (Separator::Comma, Monotonic::strict(), |row: &Row<'_>| {
        row.i64(0)
    });
    let (records, skipped) = match bad {
        BadRow::Refuse => (
            file.stamped_rows(separator, (fields, fields), order, stamp, record)?,
            Vec::new(),
        ),
        BadRow::Skip => file.sample_rows(separator, (fields, fields), order, stamp, record)?,
    };
    let yaml = dir.join("sensor.yaml");
    let calibration = yaml.is_file().then(|| read_yaml(&yaml)).transpose()?;
    Ok(Some(SensorFolder {
        calibration,
        rows: records,
        skipped,
    }))
}

fn read_ground_truth(csv: &Path) -> Result<GroundTruth> {
    let file = TextFile::read(csv)?;
    let mut states = Vec::new();
    let mut order = Monotonic::non_decreasing();
    for row in file.rows(Separator::Comma) {
        // leica0: position; vicon0: + quaternion; state estimate: + velocity and biases.
        let n = row.fields.len();
        if !matches!(n, 4 | 8 | 17) {
            return Err(row.error(format!(
                "expected 4 (position), 8 (pose) or 17 (state) fields, found {n}"
            )));
        }
        let stamp_ns = row.nanoseconds(0)?;
        order.check(&row, stamp_ns)?;
        let rotation = if n >= 8 {
            let q = [row.f64(4)?, row.f64(5)?, row.f64(6)?, row.f64(7)?];
            Some(
                So3::from_wxyz(q[0], q[1], q[2], q[3])
                    .ok_or_else(|| row.error("zero quaternion"))?,
            )
        } else {
            None
        };
        let extra = |i| (n == 17).then(|| row.vector3(i)).transpose();
        states.push(GroundTruthState {
            stamp_ns,
            position: row.vector3(1)?,
            rotation,
            velocity: extra(8)?,
            gyro_bias: extra(11)?,
            accel_bias: extra(14)?,
        });
    }
    let source = csv
        .parent()
        .and_then(Path::file_name)
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(GroundTruth { source, states })
}
