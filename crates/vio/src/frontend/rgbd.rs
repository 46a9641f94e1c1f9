//! The RGB-D front end.

use image::GrayImage;
use nalgebra::Vector2;
use slam_camera::{Camera, CameraModel};
use slam_optim::camera::StereoPinhole;
use slam_orb::{OrbConfig, OrbExtractor};

use super::check_size;
use crate::error::{Error, Result, check_positive};
use crate::frame::Frame;

/// Relative depth noise `σ_z / z²` (m⁻¹) of a structured-light sensor such as the Kinect:
/// Khoshelham and Elberink (2012) measure σ_z growing with the square of the depth, to about
/// 4 cm at 5 m.
pub const KINECT_DEPTH_NOISE: f64 = 1.5e-3;

/// Builds RGB-D frames: extracts ORB features, undistorts the keypoints, reads their depth from
/// the registered depth image and gives each a virtual right column `u − bf / z`.
///
/// The disparity `bf / z` is weighed by the depth sensor's noise ([`Self::with_depth_noise`],
/// the Kinect's by default), not, as ORB-SLAM2 does, as a keypoint match at the keypoint's
/// pyramid level: with `bf = 40` that would take a Kinect's depth at 2 m to be ±10 cm, where
/// it is good to about ±6 mm, and let bundle adjustment slide the points along their rays.
#[derive(Debug, Clone)]
pub struct RgbdFrontEnd {
    extractor: OrbExtractor,
    camera: Camera,
    stereo: StereoPinhole,
    size: (u32, u32),
    bounds: [f32; 4],
    /// `σ_z / z²` of the depth sensor; `None` weighs the disparity as the keypoint (ORB-SLAM2).
    depth_noise: Option<f64>,
}

impl RgbdFrontEnd {
    /// For images of `size` from `camera`, with ORB-SLAM2's virtual `bf` (`fx` times a virtual
    /// baseline, e.g. 40 for TUM's Kinect).
    pub fn new(camera: Camera, size: (u32, u32), bf: f64, orb: &OrbConfig) -> Result<Self> {
        check_positive("bf", bf)?;
        let k = *camera.pinhole();
        let (w, h) = (f64::from(size.0), f64::from(size.1));
        // The undistorted image's extent: the undistorted corners (as ORB-SLAM2).
        let corners = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)];
        let mut bounds = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for (u, v) in corners {
            let p = camera
                .undistort(&Vector2::new(u, v), &k)
                .ok_or(Error::Undistortion { u, v })?;
            bounds = [
                bounds[0].min(p.x as f32),
                bounds[1].max(p.x as f32),
                bounds[2].min(p.y as f32),
                bounds[3].max(p.y as f32),
            ];
        }
        Ok(Self {
            extractor: OrbExtractor::new(orb.clone())?,
            stereo: StereoPinhole {
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
                bf,
            },
            camera,
            size,
            bounds,
            depth_noise: Some(KINECT_DEPTH_NOISE),
        })
    }

    /// The depth sensor's relative noise `σ_z / z²` (m⁻¹; [`KINECT_DEPTH_NOISE`] by default),
    /// or `None` for ORB-SLAM2's weighting of the virtual right column as a keypoint match.
    pub fn with_depth_noise(mut self, depth_noise: Option<f64>) -> Result<Self> {
        if let Some(noise) = depth_noise {
            check_positive("depth noise", noise)?;
        }
        self.depth_noise = depth_noise;
        Ok(self)
    }

    /// The undistorted camera and virtual `bf`.
    pub fn camera(&self) -> &StereoPinhole {
        &self.stereo
    }

    /// The frame of a gray image and its depth image (metres, row major, 0 or non-finite
    /// where unknown). A depth image without any valid pixel is an error (a failed sensor).
    pub fn frame(&self, id: u64, stamp: f64, image: &GrayImage, depth: &[f32]) -> Result<Frame> {
        check_size("RGB-D image", image, self.size)?;
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        if depth.len() != w * h {
            return Err(Error::DepthSize {
                expected: w * h,
                got: depth.len(),
            });
        }
        if !depth.iter().any(|z| z.is_finite() && *z > 0.0) {
            return Err(Error::NoDepth);
        }
        let mut features = self.extractor.extract(image);
        let k = *self.camera.pinhole();
        let mut u_right = Vec::with_capacity(features.len());
        let mut depths = Vec::with_capacity(features.len());
        for kp in &mut features.keypoints {
            // Depth at the raw keypoint (the depth image is registered to the raw image).
            let (x, y) = (kp.x.round() as usize, kp.y.round() as usize);
            let z = depth
                .get(y.min(h - 1) * w + x.min(w - 1))
                .copied()
                .filter(|z| z.is_finite() && *z > 0.0);
            let und = self
                .camera
                .undistort(&Vector2::new(f64::from(kp.x), f64::from(kp.y)), &k);
            if let Some(p) = und {
                kp.x = p.x as f32;
                kp.y = p.y as f32;
            }
            let z = z.filter(|_| und.is_some());
            depths.push(z);
            u_right.push(z.map(|z| kp.x - (self.stereo.bf / f64::from(z)) as f32));
        }
        let mut frame = Frame::assemble(
            id,
            stamp,
            self.stereo,
            features,
            u_right,
            depths,
            self.bounds,
            self.extractor.scale_factors().to_vec(),
        );
        // σ(bf / z) = bf · σ_z / z²: the same for every depth when σ_z grows with z².
        frame.disparity_sigma = self.depth_noise.map(|noise| self.stereo.bf * noise);
        Ok(frame)
    }
}
