//! Where a run's frames come from: a EuRoC, KITTI or TUM RGB-D folder, or a simulation, with
//! its own ground truth in the frame it was recorded in.

use std::path::Path;

use image::GrayImage;
use nalgebra::Vector3;
use slam_camera::CameraCalibration;
use slam_dataset::{Euroc, Kitti, Trajectory, TumRgbd};
use slam_gnss::{GnssFix, LocalFrame};
use slam_optim::lie::{LieGroup, Se3};
use slam_preint::{ImuBias, ImuSample, PreintegrationParams};
use slam_sim::Simulation;

use crate::config::{RgbdCalibration, Rig};
use crate::error::{Error, Result};
use crate::truth::{GroundTruth, TruthFrame};

/// The frame rate of TUM RGB-D's Kinect, Hz.
const TUM_RATE_HZ: f64 = 30.0;

/// The images of one frame.
#[derive(Debug, Clone)]
pub enum Images {
    /// A raw (or rectified) stereo pair.
    Stereo(GrayImage, GrayImage),
    /// A gray image, its registered depth (metres, 0 where unknown, row major) and the seconds
    /// from the colour image's stamp to the depth image's.
    Rgbd(GrayImage, Vec<f32>, f64),
}

/// A sequence of frames.
#[derive(Debug)]
pub enum Sequence {
    /// A EuRoC MAV sequence (stereo).
    Euroc(Box<Euroc>),
    /// A KITTI odometry sequence (rectified stereo).
    Kitti(Box<Kitti>),
    /// A TUM RGB-D sequence with its colour/depth pairs (indices into `rgb`, `depth`).
    Tum(Box<TumRgbd>, Vec<(usize, usize)>),
    /// A simulated sequence (stereo or RGB-D, as its scenario says).
    Simulated(Box<Simulation>),
}

impl Sequence {
    /// A TUM RGB-D sequence with colour and depth associated as `associate.py` (20 ms).
    pub fn tum(seq: TumRgbd) -> Self {
        let stamps = |list: &[slam_dataset::tum::StampedImage]| -> Vec<f64> {
            list.iter().map(|i| i.stamp).collect()
        };
        let pairs = slam_dataset::tum::associate_nearest(
            &stamps(&seq.rgb),
            &stamps(&seq.depth),
            slam_dataset::tum::DEFAULT_MAX_DIFFERENCE,
            0.0,
        );
        Self::Tum(Box::new(seq), pairs)
    }

    /// The number of frames.
    pub fn len(&self) -> usize {
        match self {
            Self::Euroc(s) => s.stereo.len(),
            Self::Kitti(s) => s.stereo.len(),
            Self::Tum(_, pairs) => pairs.len(),
            Self::Simulated(s) => s.camera_stamps.len(),
        }
    }

    /// True without frames.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The rig. A TUM folder has no calibration: `rgbd` gives its camera model, `bf`, depth
    /// noise and registration (the image size is the first colour image's whose header reads:
    /// a missing or corrupt first image is a skipped frame, not a failed run); a simulated RGB-D
    /// rig takes `bf` and the depth noise and registration from it too (ORB-SLAM2's 40 and the
    /// simulation's defaults without it).
    pub fn rig(&self, rgbd: Option<RgbdCalibration>) -> Result<Rig> {
        match self {
            Self::Euroc(s) => Rig::from_euroc(s),
            Self::Kitti(s) => Ok(Rig::from_kitti(s)),
            Self::Tum(s, pairs) => {
                let RgbdCalibration { camera, bf, depth } =
                    rgbd.ok_or_else(|| Error::Rig("a TUM RGB-D sequence needs its camera".into()))?;
                let mut sizes = pairs.iter().map(|&(c, _)| {
                    let path = &s.rgb[c].path;
                    image::image_dimensions(path).map_err(|source| slam_dataset::Error::Image {
                        path: path.clone(),
                        source,
                    })
                });
                let first = sizes
                    .next()
                    .ok_or_else(|| Error::Rig("no associated colour/depth pairs".into()))?;
                let size = match first {
                    Ok(size) => size,
                    Err(e) => sizes.find_map(|size| size.ok()).ok_or(e)?,
                };
                let calibration =
                    CameraCalibration::new(camera, size, Se3::identity(), TUM_RATE_HZ)?;
                Ok(Rig::rgbd(calibration, bf, depth.sensor(false)))
            }
            Self::Simulated(s) => {
                let bf = rgbd.map_or(40.0, |r| r.bf);
                let depth = rgbd.map(|r| r.depth).unwrap_or_default().sensor(true);
                Ok(Rig::from_simulation(s, bf, depth))
            }
        }
    }

    /// The stamp (ns) of frame `i`, known without reading its images.
    pub fn stamp_ns(&self, i: usize) -> Option<i64> {
        match self {
            Self::Euroc(s) => s.stereo.get(i).map(|f| f.stamp_ns),
            Self::Kitti(s) => s.stereo.get(i).map(|f| f.stamp_ns),
            Self::Tum(s, pairs) => pairs
                .get(i)
                .map(|&(c, _)| (s.rgb[c].stamp * 1e9).round() as i64),
            Self::Simulated(s) => s.camera_stamps.get(i).copied(),
        }
    }

    /// The image files of frame `i` (none for a simulation), to name in a message about it.
    pub fn image_files(&self, i: usize) -> Vec<&Path> {
        match self {
            Self::Euroc(s) => s
                .stereo
                .get(i)
                .map_or(Vec::new(), |f| vec![f.left.as_path(), f.right.as_path()]),
            Self::Kitti(s) => s
                .stereo
                .get(i)
                .map_or(Vec::new(), |f| vec![f.left.as_path(), f.right.as_path()]),
            Self::Tum(s, pairs) => pairs.get(i).map_or(Vec::new(), |&(c, d)| {
                vec![s.rgb[c].path.as_path(), s.depth[d].path.as_path()]
            }),
            Self::Simulated(_) => Vec::new(),
        }
    }

    /// Stamp (ns) and images of frame `i`. A missing, corrupt or 16-bit image is an error
    /// naming its file (the run skips that frame).
    pub fn images(&self, i: usize) -> Result<(i64, Images)> {
        let out_of_range = || Error::Rig(format!("frame {i} of {}", self.len()));
        match self {
            Self::Euroc(s) => {
                let f = s.stereo.get(i).ok_or_else(out_of_range)?;
                let (l, r) = f.load()?;
                Ok((f.stamp_ns, Images::Stereo(l, r)))
            }
            Self::Kitti(s) => {
                let f = s.stereo.get(i).ok_or_else(out_of_range)?;
                let (l, r) = f.load()?;
                Ok((f.stamp_ns, Images::Stereo(l, r)))
            }
            Self::Tum(s, pairs) => {
                let &(c, d) = pairs.get(i).ok_or_else(out_of_range)?;
                let rgb = &s.rgb[c];
                let gray = image::DynamicImage::ImageRgb8(rgb.load_rgb()?).into_luma8();
                let (_, _, depth) = s.depth[d].load_depth()?;
                let lag = s.depth[d].stamp - rgb.stamp;
                let stamp_ns = self.stamp_ns(i).ok_or_else(out_of_range)?;
                Ok((stamp_ns, Images::Rgbd(gray, depth, lag)))
            }
            Self::Simulated(s) => {
                let f = s.frame(i).ok_or_else(out_of_range)?;
                let cameras = s.scenario.imaging.cameras();
                let image = |k: usize| {
                    let (width, height) = cameras[k].resolution;
                    GrayImage::from_raw(width, height, f.images[k].clone())
                        .ok_or_else(|| Error::Rig("a simulated image of the wrong size".into()))
                };
                let images = match &s.scenario.imaging {
                    slam_sim::Imaging::Stereo(_) => Images::Stereo(image(0)?, image(1)?),
                    slam_sim::Imaging::Rgbd(_) => Images::Rgbd(image(0)?, f.depths[0].clone(), 0.0),
                };
                Ok((f.stamp, images))
            }
        }
    }

    /// Whether its frames are RGB-D (else stereo).
    pub fn is_rgbd(&self) -> bool {
        match self {
            Self::Tum(..) => true,
            Self::Simulated(s) => matches!(s.scenario.imaging, slam_sim::Imaging::Rgbd(_)),
            Self::Euroc(_) | Self::Kitti(_) => false,
        }
    }

    /// Whether it has IMU samples.
    pub fn has_imu(&self) -> bool {
        match self {
            Self::Euroc(s) => s.imu.as_ref().is_some_and(|imu| !imu.rows.is_empty()),
            Self::Simulated(s) => !s.imu.is_empty(),
            Self::Kitti(_) | Self::Tum(..) => false,
        }
    }

    /// The IMU samples in time order, their times in seconds on the frames' clock (empty
    /// without an IMU), and gravity in the ground truth's world frame.
    pub fn imu(&self) -> (Vec<ImuSample>, Vector3<f64>) {
        match self {
            Self::Euroc(s) => {
                let rows = s.imu.as_ref().map_or(&[][..], |imu| &imu.rows[..]);
                let samples = rows
                    .iter()
                    .map(|r| ImuSample {
                        t: r.stamp_ns as f64 * 1e-9,
                        ..r.sample
                    })
                    .collect();
                (samples, PreintegrationParams::GRAVITY)
            }
            Self::Simulated(sim) => {
                let samples = sim
                    .imu_stamps
                    .iter()
                    .zip(&sim.imu)
                    .map(|(&ns, sample)| ImuSample {
                        t: ns as f64 * 1e-9,
                        ..*sample
                    })
                    .collect();
                (samples, sim.scenario.imu.gravity)
            }
            Self::Kitti(_) | Self::Tum(..) => (Vec::new(), PreintegrationParams::GRAVITY),
        }
    }

    /// Its GPS fixes in time order, their stamps in seconds on the frames' clock, and the
    /// antenna in the body frame, when it has fixes: a simulation's with its antenna; a EuRoC
    /// folder's `gnss0/data.csv` with the antenna taken at the body origin (its
    /// `sensor.yaml`'s lever arm is not read yet: slam-sim writes 0.1 m up).
    pub fn gps(&self) -> Option<(Vec<GnssFix>, Vector3<f64>)> {
        match self {
            Self::Euroc(s) => {
                let fixes = s.gnss.clone().filter(|f| !f.is_empty())?;
                Some((fixes, Vector3::zeros()))
            }
            Self::Simulated(sim) => {
                let config = sim.scenario.gps.as_ref()?;
                let fixes = sim
                    .gps
                    .iter()
                    .map(|&(ns, fix)| GnssFix {
                        t: ns as f64 * 1e-9,
                        ..fix
                    })
                    .collect();
                Some((fixes, config.antenna))
            }
            Self::Kitti(_) | Self::Tum(..) => None,
        }
    }

    /// Its ground truth's world W in a WGS84 ENU frame O, `T_ow` with O: a simulation's GPS
    /// reference (what georeferenced output is checked against); `None` for a folder.
    pub fn enu_truth(&self) -> Option<(LocalFrame, Se3)> {
        match self {
            Self::Simulated(sim) => {
                let config = sim.scenario.gps.as_ref()?;
                Some((config.local_frame().ok()?, Se3::from_isometry(&config.t_ow)))
            }
            Self::Euroc(_) | Self::Kitti(_) | Self::Tum(..) => None,
        }
    }

    /// The rows of its IMU record dropped as bad samples when it was read (EuRoC's
    /// `imu0/data.csv`, see `slam_dataset::euroc`), each with its file, line and value.
    pub fn skipped_imu_rows(&self) -> &[slam_dataset::SkippedRow] {
        match self {
            Self::Euroc(s) => s.imu.as_ref().map_or(&[], |imu| &imu.skipped),
            Self::Simulated(_) | Self::Kitti(_) | Self::Tum(..) => &[],
        }
    }

    /// The sequence's own ground truth (stamps in seconds), the frame it describes and the IMU
    /// biases where it has them, when there is one.
    pub fn ground_truth(&self) -> Option<GroundTruth> {
        match self {
            Self::Euroc(s) => {
                let truth = s.ground_truth.as_ref()?;
                let biases = truth
                    .states
                    .iter()
                    .map(|s| Some(ImuBias::new(s.gyro_bias?, s.accel_bias?)))
                    .collect();
                Some(GroundTruth {
                    biases,
                    ..GroundTruth::new(truth.trajectory()?, TruthFrame::Body)
                })
            }
            Self::Kitti(s) => Some(GroundTruth::new(
                s.ground_truth.clone()?,
                TruthFrame::Camera,
            )),
            Self::Tum(s, _) => Some(GroundTruth::new(
                s.ground_truth.clone()?,
                TruthFrame::Camera,
            )),
            Self::Simulated(sim) => {
                let (stamps_ns, frame) = match sim.scenario.imaging {
                    slam_sim::Imaging::Stereo(_) => (&sim.imu_stamps, TruthFrame::Body),
                    slam_sim::Imaging::Rgbd(_) => (&sim.camera_stamps, TruthFrame::Camera),
                };
                let poses = stamps_ns
                    .iter()
                    .map(|&ns| match frame {
                        TruthFrame::Body => Some(Se3::from_isometry(&sim.state(ns).t_wb())),
                        TruthFrame::Camera => {
                            sim.camera_pose(0, ns).map(|p| Se3::from_isometry(&p))
                        }
                    })
                    .collect::<Option<Vec<_>>>()?;
                let biases = stamps_ns
                    .iter()
                    .map(|&ns| {
                        let i = nearest_index(&sim.imu_stamps, ns)?;
                        sim.imu_biases.get(i).copied()
                    })
                    .collect();
                let stamps = stamps_ns.iter().map(|&ns| ns as f64 * 1e-9).collect();
                Some(GroundTruth {
                    biases,
                    ..GroundTruth::new(Trajectory::stamped(stamps, poses)?, frame)
                })
            }
        }
    }
}

/// The index of the stamp of the sorted `stamps` nearest `t` (the earlier one on a tie); `None`
/// when there is none.
pub(crate) fn nearest_index<T>(stamps: &[T], t: T) -> Option<usize>
where
    T: Copy + PartialOrd + std::ops::Sub<Output = T>,
{
    let i = stamps.partition_point(|&s| s < t);
    match (i.checked_sub(1), (i < stamps.len()).then_some(i)) {
        (Some(before), Some(after)) => Some(if t - stamps[before] <= stamps[after] - t {
            before
        } else {
            after
        }),
        (before, after) => before.or(after),
    }
}

#[cfg(test)]
mod tests {
    use super::nearest_index;

    #[test]
    fn the_nearest_stamp_takes_the_earlier_one_on_a_tie() {
        let stamps = [10_i64, 20, 30];
        assert_eq!(nearest_index(&stamps, 24), Some(1));
        assert_eq!(nearest_index(&stamps, 26), Some(2));
        assert_eq!(nearest_index(&stamps, 25), Some(1));
        assert_eq!(nearest_index(&stamps, -5), Some(0));
        assert_eq!(nearest_index(&stamps, 99), Some(2));
        assert_eq!(nearest_index(&[0.5_f64], 0.0), Some(0));
        assert_eq!(nearest_index::<f64>(&[], 1.0), None);
    }
}
