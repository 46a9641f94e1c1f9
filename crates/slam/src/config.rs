//! Sensor rigs: the calibrated cameras (and IMU) of a dataset or a simulation, and the
//! pipeline's front end built from them, so that no program writes this glue again.

use slam_camera::Camera;
use slam_camera::{CameraCalibration, StereoRectification};
use slam_dataset::{Euroc, ImuCalibration, Kitti};
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::OrbConfig;
use slam_sim::{Imaging, Simulation};
use slam_vio::{
    KINECT_DEPTH_NOISE, KINECT_REGISTRATION_PX, MonocularFrontEnd, RgbdFrontEnd, StereoFrontEnd,
};

use crate::error::{Error, Result};

/// The cameras of a rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cameras {
    /// Two raw cameras that need rectification (EuRoC).
    Stereo {
        /// The left camera (cam0).
        left: CameraCalibration,
        /// The right camera (cam1).
        right: CameraCalibration,
    },
    /// A rectified pair (KITTI): the left camera, an ideal pinhole, and the baseline.
    RectifiedStereo {
        /// The left camera.
        left: CameraCalibration,
        /// Distance between the camera centres, metres.
        baseline: f64,
    },
    /// A camera with a registered depth image (TUM RGB-D).
    Rgbd {
        /// The colour camera.
        camera: CameraCalibration,
        /// The virtual `fx · baseline` that turns depth into a right-image column (ORB-SLAM2's
        /// `bf`), pixel·metres.
        bf: f64,
        /// How its depth is read and weighed.
        depth: DepthSensor,
    },
}

/// How an RGB-D camera's depth is read and weighed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthSensor {
    /// The relative noise `σ_z / z²` (m⁻¹), or `None` to weigh the depth as ORB-SLAM2 does (see
    /// [`RgbdFrontEnd::with_depth_noise`]).
    pub noise: Option<f64>,
    /// How well the depth image is registered to the colour image, pixels (see
    /// [`RgbdFrontEnd::with_depth_registration`]).
    pub registration_px: usize,
}

/// What a user gives of the depth sensor; `None` takes the sequence's default
/// ([`DepthOverrides::sensor`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DepthOverrides {
    /// The relative noise `σ_z / z²` (m⁻¹); 0 weighs the depth as ORB-SLAM2 does.
    pub noise: Option<f64>,
    /// The registration to the colour image, pixels.
    pub registration_px: Option<usize>,
}

impl DepthOverrides {
    /// The depth sensor of a real (`simulated` false) or simulated sequence.
    ///
    /// By default a real sequence weighs its depth as ORB-SLAM2 does: a Kinect's registration
    /// to the colour image, its unsynchronised shutter and its depth warping are errors that a
    /// random-noise model does not describe (on TUM fr1/xyz, the Kinect's 1.5e-3 gives 7.2 mm
    /// ATE, ORB-SLAM2's weighting 5.4 mm); its registration is a Kinect's
    /// ([`KINECT_REGISTRATION_PX`]). A simulated sequence renders exact, exactly registered
    /// depth, which the Kinect's noise model ([`KINECT_DEPTH_NOISE`]) bounds.
    pub fn sensor(&self, simulated: bool) -> DepthSensor {
        DepthSensor {
            noise: match self.noise {
                Some(noise) => Some(noise).filter(|n| *n > 0.0),
                None => Some(KINECT_DEPTH_NOISE).filter(|_| simulated),
            },
            registration_px: self.registration_px.unwrap_or(if simulated {
                0
            } else {
                KINECT_REGISTRATION_PX
            }),
        }
    }
}

/// What is given of an RGB-D camera whose sequence carries no calibration (TUM).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RgbdCalibration {
    /// The colour camera's model.
    pub camera: Camera,
    /// ORB-SLAM2's virtual `fx · baseline`, pixel·metres (40 for the Kinect).
    pub bf: f64,
    /// The depth sensor, where it differs from the sequence's default.
    pub depth: DepthOverrides,
}

/// A sensor rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rig {
    /// The cameras.
    pub cameras: Cameras,
    /// The IMU, when the rig has one.
    pub imu: Option<ImuCalibration>,
}

/// A stereo front end and where its rectified left camera sits on the body.
#[derive(Debug)]
pub struct StereoSetup {
    /// Rectification (when needed), ORB extraction on both images, stereo matching.
    pub front_end: StereoFrontEnd,
    /// The rectified left camera in the body frame, `T_bc`.
    pub t_bc: Se3,
}

impl Rig {
    /// The stereo rig of a EuRoC sequence: cam0 and cam1 with their `sensor.yaml`, and imu0's.
    pub fn from_euroc(seq: &Euroc) -> Result<Self> {
        let calibration = |folder: &Option<slam_dataset::euroc::CameraFolder>, name: &str| {
            folder
                .as_ref()
                .and_then(|c| c.calibration)
                .ok_or_else(|| Error::Rig(format!("{}: no {name}/sensor.yaml", seq.mav0.display())))
        };
        Ok(Self {
            cameras: Cameras::Stereo {
                left: calibration(&seq.cam0, "cam0")?,
                right: calibration(&seq.cam1, "cam1")?,
            },
            imu: seq.imu.as_ref().and_then(|imu| imu.calibration),
        })
    }

    /// The rectified stereo rig of a KITTI sequence (no IMU).
    pub fn from_kitti(seq: &Kitti) -> Self {
        Self {
            cameras: Cameras::RectifiedStereo {
                left: seq.calibration.left,
                baseline: seq.calibration.baseline,
            },
            imu: None,
        }
    }

    /// An RGB-D camera without IMU (TUM RGB-D folders carry no calibration: it is given).
    pub fn rgbd(camera: CameraCalibration, bf: f64, depth: DepthSensor) -> Self {
        Self {
            cameras: Cameras::Rgbd { camera, bf, depth },
            imu: None,
        }
    }

    /// The rig a simulation renders: its stereo pair or RGB-D camera (with `bf` and `depth`),
    /// and its IMU.
    pub fn from_simulation(sim: &Simulation, bf: f64, depth: DepthSensor) -> Self {
        let cameras = match &sim.scenario.imaging {
            Imaging::Stereo(rig) => Cameras::Stereo {
                left: rig.left,
                right: rig.right,
            },
            Imaging::Rgbd(camera) => Cameras::Rgbd {
                camera: *camera,
                bf,
                depth,
            },
        };
        let imu = &sim.scenario.imu;
        Self {
            cameras,
            imu: Some(ImuCalibration {
                t_bi: Se3::identity(),
                rate_hz: imu.rate_hz,
                noise: imu.noise,
            }),
        }
    }

    /// The first camera (the left one, or the RGB-D camera) in the body as calibrated, before
    /// any rectification: the camera a ground truth of camera poses tracks.
    pub fn t_b_camera(&self) -> Se3 {
        match self.cameras {
            Cameras::Stereo { left, .. } | Cameras::RectifiedStereo { left, .. } => left.t_bc,
            Cameras::Rgbd { camera, .. } => camera.t_bc,
        }
    }

    /// The stereo front end: Bouguet rectification of a raw pair (as OpenCV's `stereoRectify`
    /// with zero disparity), or none for a rectified one.
    pub fn stereo_front_end(&self, orb: &OrbConfig) -> Result<StereoSetup> {
        match self.cameras {
            Cameras::Stereo { left, right } => {
                let rectification = StereoRectification::from_calibrations(&left, &right, 0.0)?;
                Ok(StereoSetup {
                    front_end: StereoFrontEnd::new(
                        &rectification,
                        &left.camera,
                        &right.camera,
                        orb,
                    )?,
                    t_bc: rectification.rectified_left_pose(&left.t_bc),
                })
            }
            Cameras::RectifiedStereo { left, baseline } => {
                let k = *left.camera.pinhole();
                let camera = StereoPinhole {
                    fx: k.fx,
                    fy: k.fy,
                    cx: k.cx,
                    cy: k.cy,
                    bf: k.fx * baseline,
                };
                Ok(StereoSetup {
                    front_end: StereoFrontEnd::rectified(camera, left.resolution, orb)?,
                    t_bc: left.t_bc,
                })
            }
            Cameras::Rgbd { .. } => Err(Error::Rig("an RGB-D rig has no stereo pair".into())),
        }
    }

    /// The monocular front end of the rig's first camera (the left one, raw with its
    /// distortion or rectified, or the RGB-D camera's colour image) and that camera in the
    /// body.
    pub fn mono_front_end(&self, orb: &OrbConfig) -> Result<(MonocularFrontEnd, Se3)> {
        let camera = match self.cameras {
            Cameras::Stereo { left, .. } | Cameras::RectifiedStereo { left, .. } => left,
            Cameras::Rgbd { camera, .. } => camera,
        };
        let front_end = MonocularFrontEnd::new(camera.camera, camera.resolution, orb)?;
        Ok((front_end, camera.t_bc))
    }

    /// The RGB-D front end (keypoints undistorted, depth from the registered image).
    pub fn rgbd_front_end(&self, orb: &OrbConfig) -> Result<RgbdFrontEnd> {
        match self.cameras {
            Cameras::Rgbd { camera, bf, depth } => {
                Ok(
                    RgbdFrontEnd::new(camera.camera, camera.resolution, bf, orb)?
                        .with_depth_noise(depth.noise)?
                        .with_depth_registration(depth.registration_px),
                )
            }
            _ => Err(Error::Rig("a stereo rig has no depth camera".into())),
        }
    }
}
