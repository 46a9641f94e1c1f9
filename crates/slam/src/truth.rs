//! The ground truth a run is evaluated against: the sequence's own, or a file (`--gt`: TUM,
//! EuRoC csv or KITTI, the format guessed), in the frame it tracks (the body, or the first
//! camera as calibrated), with the IMU biases where it has them.

use std::path::Path;

use nalgebra::Vector3;
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_optim::lie::{LieGroup, Se3};
use slam_preint::{ImuBias, ImuSample};

use crate::config::Rig;
use crate::error::Result;
use crate::sequence::{Sequence, nearest_index};

/// Largest time (s) between a ground-truth pose and the instant it stands for: beyond it the
/// truth has no pose there (a file that starts after the sequence, as EuRoC V1_01's left-camera
/// ground truth does).
const MAX_GAP: f64 = 0.1;

/// Which frame a ground truth describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum TruthFrame {
    /// The body (IMU or motion-capture marker frame): EuRoC, simulated stereo.
    Body,
    /// The first camera as calibrated (the raw left camera of a stereo pair, before
    /// rectification): KITTI, TUM RGB-D, simulated RGB-D, EuRoC's left-camera exports.
    Camera,
}

/// How a ground-truth file's quaternions are meant. A file never says, so it is named
/// (`--gt-quaternion`), never guessed (DESIGN's rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum QuaternionConvention {
    /// Hamilton: the quaternion is the pose's rotation `R_w'x` (EuRoC, TUM, evo).
    #[default]
    Hamilton,
    /// JPL (as MSCKF-style exports write it): the same numbers give the transposed matrix,
    /// `R_xw'`; the position is still the frame's origin in the world. EuRoC V1_01's
    /// left-camera ground truth `V101_GT_leftcam.txt` is written so: the gyro's rotations
    /// between its poses agree with it only so (0.3° against up to 13° over 0.5 s).
    Jpl,
}

/// Most degrees the accelerometer's mean direction may stand from the truth's vertical under
/// the frame [`guess_frame`] picks: more, and neither frame fits (a wrong quaternion
/// convention, or a world that is not gravity-aligned), which must be named rather than
/// guessed. A bias of 0.55 m/s² (EuRoC V1_01's) tilts it by 3°.
const MAX_GUESSED_TILT_DEG: f64 = 5.0;

impl TruthFrame {
    /// The name `--gt-frame` takes.
    pub fn name(self) -> &'static str {
        match self {
            TruthFrame::Body => "body",
            TruthFrame::Camera => "camera",
        }
    }
}

/// A stamped ground-truth trajectory `T_w'x` (x the [`TruthFrame`]) and, where it has them,
/// the IMU biases at its stamps.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    /// The poses, stamps in seconds on the sequence's clock.
    pub trajectory: Trajectory,
    /// The frame the poses are of.
    pub frame: TruthFrame,
    /// The IMU bias at each pose (EuRoC's state estimate, the simulator's truth).
    pub biases: Option<Vec<ImuBias>>,
    /// The quaternion convention [`GroundTruth::read`] took without being told: JPL, when the
    /// file's quaternions read as Hamilton's fit neither frame and read as JPL's do (the
    /// runners warn, naming `--gt-quaternion`). `None` when named or Hamilton's.
    pub inferred_convention: Option<QuaternionConvention>,
}

impl GroundTruth {
    /// A ground truth without biases.
    pub fn new(trajectory: Trajectory, frame: TruthFrame) -> Self {
        Self {
            trajectory,
            frame,
            biases: None,
            inferred_convention: None,
        }
    }

    /// Reads a ground-truth file for `sequence` (its rig `rig`): TUM, EuRoC csv (a state
    /// estimate's bias columns are kept) or KITTI (its rows take the sequence's frame stamps),
    /// the format guessed from the first row. `frame` says which frame the poses are of;
    /// without it, the camera for a sequence without IMU that is not EuRoC, else the one the
    /// accelerometer agrees with ([`guess_frame`]).
    /// The quaternions are read as `convention` says; without one as Hamilton's, or as JPL's
    /// when only those fit a frame by the accelerometer ([`Self::inferred_convention`]). A
    /// guessed frame whose accelerometer check is off by more than 5° is refused, naming the
    /// file, both frames' figures and the convention that would fit, if one does.
    pub fn read(
        path: &Path,
        sequence: &Sequence,
        rig: &Rig,
        frame: Option<TruthFrame>,
        convention: Option<QuaternionConvention>,
    ) -> Result<Self> {
        let (trajectory, biases) = match TrajectoryFormat::guess(path)? {
            TrajectoryFormat::Euroc => {
                let truth = slam_dataset::euroc::GroundTruth::read(path)?;
                let trajectory = truth.trajectory().ok_or_else(|| {
                    crate::Error::Rig(format!(
                        "{}: positions only, a ground truth needs orientations",
                        path.display()
                    ))
                })?;
                let biases = truth
                    .states
                    .iter()
                    .map(|s| Some(ImuBias::new(s.gyro_bias?, s.accel_bias?)))
                    .collect();
                (trajectory, biases)
            }
            format => (Trajectory::read(path, format)?, None),
        };
        let trajectory = stamped(trajectory, sequence, path)?;
        let mut trajectory = match convention {
            Some(QuaternionConvention::Jpl) => transposed(&trajectory),
            _ => trajectory,
        };
        let mut inferred_convention = None;
        let (samples, _) = sequence.imu();
        let t_bi = rig.imu.map_or_else(Se3::identity, |imu| imu.t_bi);
        let guessed = guess_frame(&trajectory, &samples, &t_bi, &rig.t_b_camera());
        let frame = match (frame, guessed) {
            (Some(frame), _) => frame,
            (None, Some(([body, camera], frame))) => {
                let other =
                    guess_frame(&transposed(&trajectory), &samples, &t_bi, &rig.t_b_camera())
                        .filter(|(tilts, _)| tilts[0].min(tilts[1]) <= MAX_GUESSED_TILT_DEG);
                if body.min(camera) > MAX_GUESSED_TILT_DEG
                    && convention.is_none()
                    && let Some((_, other_frame)) = other
                {
                    // Not named, and only JPL's reading fits: taken, and said.
                    trajectory = transposed(&trajectory);
                    inferred_convention = Some(QuaternionConvention::Jpl);
                    other_frame
                } else if body.min(camera) > MAX_GUESSED_TILT_DEG {
                    // Named, and the other convention would fit: only named in the error.
                    let other = other.map_or(String::new(), |(tilts, frame)| {
                        let (name, flag) = match convention {
                            Some(QuaternionConvention::Jpl) => ("Hamilton", "hamilton"),
                            _ => ("JPL", "jpl"),
                        };
                        format!(
                            "; read as {name} quaternions they fit the {} frame ({:.1}°): \
                                 --gt-quaternion {flag}",
                            frame.name(),
                            tilts[0].min(tilts[1])
                        )
                    });
                    return Err(crate::Error::Rig(format!(
                        "{}: its orientations fit neither frame: the accelerometer's mean \
                         direction is {body:.1}° from its vertical as body poses, {camera:.1}° \
                         as camera poses (name the frame with --gt-frame, and the quaternion \
                         convention with --gt-quaternion){other}",
                        path.display()
                    )));
                } else {
                    frame
                }
            }
            (None, None) if matches!(sequence, Sequence::Euroc(_)) => TruthFrame::Body,
            (None, None) => TruthFrame::Camera,
        };
        Ok(Self {
            trajectory,
            frame,
            biases,
            inferred_convention,
        })
    }

    /// The pose nearest time `t` (s), if one is within 0.1 s (`MAX_GAP`).
    pub fn pose_at(&self, t: f64) -> Option<Se3> {
        self.index_at(t).map(|i| self.trajectory.poses[i])
    }

    /// The IMU bias nearest time `t` (s), if the truth has biases and a pose within
    /// 0.1 s (`MAX_GAP`).
    pub fn bias_at(&self, t: f64) -> Option<ImuBias> {
        self.biases.as_ref()?.get(self.index_at(t)?).copied()
    }

    fn index_at(&self, t: f64) -> Option<usize> {
        let stamps = self.trajectory.stamps.as_ref()?;
        nearest_index(stamps, t).filter(|&i| (stamps[i] - t).abs() <= MAX_GAP)
    }

    /// The camera of a run (`T_bc`, the camera in the body) in the truth's frame: what takes
    /// the run's camera poses to the poses the truth tracks, `T_w'x = T_w'c · T_xc⁻¹`.
    pub fn t_xc(&self, rig: &Rig, t_bc: &Se3) -> Se3 {
        match self.frame {
            TruthFrame::Body => *t_bc,
            TruthFrame::Camera => rig.t_b_camera().inverse().compose(t_bc),
        }
    }
}

/// The poses with their rotations transposed (the other quaternion convention), positions kept.
fn transposed(trajectory: &Trajectory) -> Trajectory {
    Trajectory {
        stamps: trajectory.stamps.clone(),
        poses: trajectory
            .poses
            .iter()
            .map(|p| Se3::new(p.rotation.inverse(), p.translation))
            .collect(),
    }
}

/// A KITTI trajectory (no stamps) stamped with the sequence's frames, one pose each.
fn stamped(trajectory: Trajectory, sequence: &Sequence, path: &Path) -> Result<Trajectory> {
    if trajectory.stamps.is_some() {
        return Ok(trajectory);
    }
    let frames = sequence.len();
    if trajectory.len() != frames {
        return Err(slam_dataset::Error::FrameCount {
            path: path.to_path_buf(),
            what: "poses",
            found: trajectory.len(),
            frames,
        }
        .into());
    }
    let stamps = (0..frames)
        .map(|i| sequence.stamp_ns(i).map(|ns| ns as f64 * 1e-9))
        .collect::<Option<Vec<_>>>();
    stamps
        .and_then(|stamps| Trajectory::stamped(stamps, trajectory.poses))
        .ok_or_else(|| crate::Error::Rig(format!("{}: frame stamps go backwards", path.display())))
}

/// Which frame a ground truth's orientations are of, told by the accelerometer: the specific
/// force `f` (in the IMU frame i, `T_bi`) points up in a gravity-aligned world on average, so
/// `R_w'x · R_xi · f` should be near `+z`, with `R_xi` from the body (`x` = b) or from the
/// first camera (`x` = c, `T_bc` = `t_b_camera`). The two differ by the camera's mounting
/// (90° on EuRoC), far more than motion or a bias tilts the average. Returns the angle
/// (degrees) of the mean direction from `+z` as body poses and as camera poses, and the
/// frame with the smaller; `None` when no pose has a sample within 10 ms.
pub fn guess_frame(
    trajectory: &Trajectory,
    samples: &[ImuSample],
    t_bi: &Se3,
    t_b_camera: &Se3,
) -> Option<([f64; 2], TruthFrame)> {
    let stamps = trajectory.stamps.as_ref()?;
    let sample_times: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let r_ci = t_b_camera.inverse().compose(t_bi).rotation;
    let (mut body, mut camera) = (Vector3::zeros(), Vector3::zeros());
    for (&t, t_wx) in stamps.iter().zip(&trajectory.poses) {
        let Some(k) =
            nearest_index(&sample_times, t).filter(|&k| (sample_times[k] - t).abs() < 0.01)
        else {
            continue;
        };
        let f = samples[k].accel.normalize();
        if !f.iter().all(|x| x.is_finite()) {
            continue;
        }
        body += t_wx.rotation.act(&t_bi.rotation.act(&f));
        camera += t_wx.rotation.act(&r_ci.act(&f));
    }
    if body == Vector3::zeros() {
        return None;
    }
    let tilts = [body, camera].map(|v| v.angle(&Vector3::z()).to_degrees());
    let frame = if tilts[1] < tilts[0] {
        TruthFrame::Camera
    } else {
        TruthFrame::Body
    };
    Some((tilts, frame))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A body turning at rest-like accelerations with a bias, its camera looking forward
    /// (90° about the body's x, z up).
    #[test]
    fn the_accelerometer_tells_body_poses_from_camera_poses() {
        let t_bc = Se3::new(
            slam_optim::lie::So3::exp(&Vector3::new(-1.56, 0.02, -0.03)),
            Vector3::new(-0.02, -0.06, 0.01),
        );
        let r_wb = |t: f64| slam_optim::lie::So3::exp(&Vector3::new(0.3 * t.sin(), 0.2, t));
        let bias = Vector3::new(0.0, 0.2, 0.05);
        let samples: Vec<ImuSample> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.005;
                let f = r_wb(t).inverse_act(&Vector3::new(0.0, 0.0, 9.81)) + bias;
                ImuSample::new(t, Vector3::zeros(), f)
            })
            .collect();
        let stamps: Vec<f64> = (0..40).map(|k| k as f64 * 0.05).collect();
        let body: Vec<Se3> = stamps
            .iter()
            .map(|&t| Se3::new(r_wb(t), Vector3::new(t, 0.0, 1.0)))
            .collect();
        let camera: Vec<Se3> = body.iter().map(|t_wb| t_wb.compose(&t_bc)).collect();
        let jpl: Vec<Se3> = camera
            .iter()
            .map(|t_wc| Se3::new(t_wc.rotation.inverse(), t_wc.translation))
            .collect();
        let guess = |poses: Vec<Se3>| {
            let trajectory = Trajectory::stamped(stamps.clone(), poses).unwrap();
            guess_frame(&trajectory, &samples, &Se3::identity(), &t_bc).unwrap()
        };
        let (tilts, frame) = guess(body);
        assert_eq!(frame, TruthFrame::Body);
        assert!(tilts[0] < 1.5 && tilts[1] > 45.0, "{tilts:?}");
        let (tilts, frame) = guess(camera);
        assert_eq!(frame, TruthFrame::Camera);
        assert!(tilts[1] < 1.5 && tilts[0] > 45.0, "{tilts:?}");
        // Transposed rotations fit neither: the reader refuses to guess them.
        let (tilts, _) = guess(jpl);
        assert!(tilts[0].min(tilts[1]) > MAX_GUESSED_TILT_DEG, "{tilts:?}");
        // No sample near any pose: no guess.
        let late = Trajectory::stamped(vec![10.0], vec![Se3::identity()]).unwrap();
        assert!(guess_frame(&late, &samples, &Se3::identity(), &t_bc).is_none());
    }
}
