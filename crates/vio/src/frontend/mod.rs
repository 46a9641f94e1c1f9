//! Front ends: they turn images into [`Frame`](crate::Frame)s. [`StereoFrontEnd`] rectifies a
//! raw pair by remap tables, extracts left and right ORB features at the same time and matches
//! them along rows ([`stereo_matching`]); [`RgbdFrontEnd`] undistorts the keypoints and reads
//! their depth from a registered depth image; [`MonocularFrontEnd`] undistorts the keypoints
//! of one camera.

mod mono;
mod rgbd;
mod stereo;
pub mod stereo_matching;

pub use mono::MonocularFrontEnd;
pub use rgbd::{KINECT_DEPTH_NOISE, KINECT_REGISTRATION_PX, RgbdFrontEnd};
pub use stereo::StereoFrontEnd;

use image::GrayImage;
use nalgebra::Vector2;
use slam_camera::{Camera, CameraModel};
use slam_orb::KeyPoint;

use crate::error::{Error, Result};

/// The undistortion of a camera's keypoints (ORB-SLAM2's `UndistortKeyPoints`) and the extent
/// of its undistorted image: the front ends of unrectified images extract on the raw image
/// and undistort only the keypoints.
#[derive(Debug, Clone)]
pub(crate) struct Undistortion {
    camera: Camera,
    /// `[min_x, max_x, min_y, max_y]` of the undistorted image: its undistorted corners (as
    /// ORB-SLAM2).
    pub(crate) bounds: [f32; 4],
}

impl Undistortion {
    /// For images of `size` from `camera`; an error when a corner does not undistort.
    pub(crate) fn new(camera: Camera, size: (u32, u32)) -> Result<Self> {
        let k = *camera.pinhole();
        let (w, h) = (f64::from(size.0), f64::from(size.1));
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
        Ok(Self { camera, bounds })
    }

    /// Moves `keypoint` to its undistorted position (pixels of the camera's pinhole); `false`
    /// (the keypoint left as it is) where the undistortion does not converge.
    pub(crate) fn undistort(&self, keypoint: &mut KeyPoint) -> bool {
        let k = self.camera.pinhole();
        let raw = Vector2::new(f64::from(keypoint.x), f64::from(keypoint.y));
        let Some(p) = self.camera.undistort(&raw, k) else {
            return false;
        };
        keypoint.x = p.x as f32;
        keypoint.y = p.y as f32;
        true
    }
}

/// Checks the size of an input image.
pub(crate) fn check_size(what: &'static str, image: &GrayImage, size: (u32, u32)) -> Result<()> {
    if image.dimensions() == size {
        Ok(())
    } else {
        Err(Error::ImageSize {
            what,
            expected: size,
            got: image.dimensions(),
        })
    }
}
