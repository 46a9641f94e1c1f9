//! The monocular front end.

use image::GrayImage;
use slam_camera::Camera;
use slam_optim::camera::StereoPinhole;
use slam_orb::{OrbConfig, OrbExtractor};

use super::{Undistortion, check_size};
use crate::error::Result;
use crate::frame::Frame;

/// Builds monocular frames: extracts ORB features on the raw image and undistorts the
/// keypoints. The frames have no depth and `bf = 0` ([`Frame::is_monocular`]): their points
/// come from the two-view start and from triangulation between keyframes.
#[derive(Debug, Clone)]
pub struct MonocularFrontEnd {
    extractor: OrbExtractor,
    undistortion: Undistortion,
    pinhole: StereoPinhole,
    size: (u32, u32),
}

impl MonocularFrontEnd {
    /// For images of `size` from `camera` (a rectified camera is one without distortion).
    pub fn new(camera: Camera, size: (u32, u32), orb: &OrbConfig) -> Result<Self> {
        let undistortion = Undistortion::new(camera, size)?;
        let k = *camera.pinhole();
        Ok(Self {
            extractor: OrbExtractor::new(orb.clone())?,
            pinhole: StereoPinhole {
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
                bf: 0.0,
            },
            undistortion,
            size,
        })
    }

    /// The undistorted pinhole (`bf = 0`).
    pub fn camera(&self) -> &StereoPinhole {
        &self.pinhole
    }

    /// The frame of a gray image. A keypoint whose undistortion does not converge is dropped.
    pub fn frame(&self, id: u64, stamp: f64, image: &GrayImage) -> Result<Frame> {
        check_size("image", image, self.size)?;
        let features = self.extractor.extract(image);
        let mut kept = slam_orb::Features {
            keypoints: Vec::with_capacity(features.len()),
            descriptors: Vec::with_capacity(features.len()),
        };
        for (mut kp, d) in features.keypoints.into_iter().zip(features.descriptors) {
            if self.undistortion.undistort(&mut kp) {
                kept.keypoints.push(kp);
                kept.descriptors.push(d);
            }
        }
        let n = kept.keypoints.len();
        Ok(Frame::assemble(
            id,
            stamp,
            self.pinhole,
            kept,
            vec![None; n],
            vec![None; n],
            self.undistortion.bounds,
            self.extractor.scale_factors().to_vec(),
        ))
    }
}
