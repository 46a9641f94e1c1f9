//! The RGB-D front end.
//!
//! A keypoint on an object's outline is a corner of the occluding surface: the background
//! behind it changes with the viewpoint, the foreground corner does not. Where the depth image
//! is registered to the colour image only to a pixel or two (a Kinect's factory registration),
//! the keypoint's depth pixel may read either side of the edge, so where a depth edge passes
//! within that distance of the keypoint it takes the nearest depth there
//! ([`RgbdFrontEnd::with_depth_registration`]). Measured on TUM fr1/xyz (32 frames, 2 pixels):
//! the pixel's depth gives 5.2 mm ATE, the nearest surface at edges 4.9 mm. An exactly
//! registered depth image (the simulator's) reads the keypoint's own pixel: there the nearest
//! surface is wrong for the background corners next to an edge (rgbd-easy seeds 3, 7: 2.4,
//! 3.6 mm become 3.3, 4.1 mm with 2 pixels).

use image::GrayImage;
use slam_camera::Camera;
use slam_optim::camera::StereoPinhole;
use slam_orb::{OrbConfig, OrbExtractor};

use super::{Undistortion, check_size};
use crate::error::{Error, Result, check_positive};
use crate::frame::Frame;

/// Relative depth noise `σ_z / z²` (m⁻¹) of a structured-light sensor such as the Kinect:
/// Khoshelham and Elberink (2012) measure σ_z growing with the square of the depth, to about
/// 4 cm at 5 m.
pub const KINECT_DEPTH_NOISE: f64 = 1.5e-3;

/// Registration error (pixels) of a Kinect's depth image to its colour image (factory
/// registration, a pixel or two).
pub const KINECT_REGISTRATION_PX: usize = 2;
/// Ratio of the farthest to the nearest depth in a keypoint's window above which the window
/// holds a depth edge: well above a Kinect's noise (0.3 % at 2 m), well below the step from
/// an object to what lies behind it.
const DEPTH_EDGE_RATIO: f32 = 1.05;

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
    undistortion: Undistortion,
    stereo: StereoPinhole,
    size: (u32, u32),
    /// `σ_z / z²` of the depth sensor; `None` weighs the disparity as the keypoint (ORB-SLAM2).
    depth_noise: Option<f64>,
    /// How far (pixels) a depth edge may be from a keypoint for it to take the nearest
    /// surface; 0 reads the keypoint's pixel.
    registration_px: usize,
}

impl RgbdFrontEnd {
    /// For images of `size` from `camera`, with ORB-SLAM2's virtual `bf` (`fx` times a virtual
    /// baseline, e.g. 40 for TUM's Kinect).
    pub fn new(camera: Camera, size: (u32, u32), bf: f64, orb: &OrbConfig) -> Result<Self> {
        check_positive("bf", bf)?;
        let undistortion = Undistortion::new(camera, size)?;
        let k = *camera.pinhole();
        Ok(Self {
            extractor: OrbExtractor::new(orb.clone())?,
            stereo: StereoPinhole {
                fx: k.fx,
                fy: k.fy,
                cx: k.cx,
                cy: k.cy,
                bf,
            },
            undistortion,
            size,
            depth_noise: Some(KINECT_DEPTH_NOISE),
            registration_px: 0,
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

    /// How well (pixels) the depth image is registered to the colour image: a keypoint with a
    /// depth edge that close takes the nearest depth there, the occluding surface (0, the
    /// default: an exactly registered image, each keypoint reads its own pixel;
    /// [`KINECT_REGISTRATION_PX`] for a Kinect).
    pub fn with_depth_registration(mut self, pixels: usize) -> Self {
        self.registration_px = pixels;
        self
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
        let mut u_right = Vec::with_capacity(features.len());
        let mut depths = Vec::with_capacity(features.len());
        for kp in &mut features.keypoints {
            // Depth at the raw keypoint (the depth image is registered to the raw image).
            let (x, y) = (kp.x.round() as usize, kp.y.round() as usize);
            let pixel = (x.min(w - 1), y.min(h - 1));
            let z = keypoint_depth(depth, (w, h), pixel, self.registration_px);
            let z = z.filter(|_| self.undistortion.undistort(kp));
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
            self.undistortion.bounds,
            self.extractor.scale_factors().to_vec(),
        );
        // σ(bf / z) = bf · σ_z / z²: the same for every depth when σ_z grows with z².
        frame.disparity_sigma = self.depth_noise.map(|noise| self.stereo.bf * noise);
        Ok(frame)
    }
}

/// The depth (metres) for the keypoint at pixel `(x, y)` of the row-major `depth` image of
/// `size`: the pixel's, or, where the window of half-width `radius` around it spans a depth
/// edge ([`DEPTH_EDGE_RATIO`]), the nearest in the window (the occluding surface). `None`
/// where the pixel has no depth and no edge passes.
fn keypoint_depth(
    depth: &[f32],
    size: (usize, usize),
    (x, y): (usize, usize),
    radius: usize,
) -> Option<f32> {
    let valid = |z: f32| z.is_finite() && z > 0.0;
    let (w, h) = size;
    let mut range: Option<(f32, f32)> = None;
    for row in y.saturating_sub(radius)..(y + radius + 1).min(h) {
        let columns = x.saturating_sub(radius)..(x + radius + 1).min(w);
        for &z in depth[row * w..(row + 1) * w][columns]
            .iter()
            .filter(|z| valid(**z))
        {
            range = Some(range.map_or((z, z), |(near, far)| (near.min(z), far.max(z))));
        }
    }
    match range {
        Some((near, far)) if far > near * DEPTH_EDGE_RATIO => Some(near),
        _ => depth.get(y * w + x).copied().filter(|z| valid(*z)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20x20 depth image: a wall at 2 m, a box at 1 m over the columns from 10 on, a hole
    /// at (3, 3).
    fn scene() -> Vec<f32> {
        let mut depth: Vec<f32> = (0..400)
            .map(|i| if i % 20 >= 10 { 1.0 } else { 2.0 })
            .collect();
        depth[3 * 20 + 3] = 0.0;
        depth
    }

    #[test]
    fn a_keypoint_next_to_a_depth_edge_takes_the_occluding_surface() {
        // The box's outline at column 10, the keypoint found a pixel off it, on the wall side.
        let depth = scene();
        assert_eq!(depth[5 * 20 + 9], 2.0);
        assert_eq!(keypoint_depth(&depth, (20, 20), (9, 5), 2), Some(1.0));
        assert_eq!(keypoint_depth(&depth, (20, 20), (11, 5), 2), Some(1.0));
        // An exactly registered image: the pixel's own depth.
        assert_eq!(keypoint_depth(&depth, (20, 20), (9, 5), 0), Some(2.0));
    }

    #[test]
    fn away_from_edges_the_keypoint_keeps_its_pixel() {
        // A wall slanting from 2 m to 2.02 m over the window: no edge, the pixel's own depth.
        let slanted: Vec<f32> = (0..400).map(|i| 2.0 + 0.002 * (i % 20) as f32).collect();
        assert_eq!(
            keypoint_depth(&slanted, (20, 20), (5, 5), 2),
            Some(slanted[105])
        );
        let depth = scene();
        assert_eq!(keypoint_depth(&depth, (20, 20), (4, 15), 2), Some(2.0));
        // A hole without an edge around it stays a hole; a corner of the image is no edge.
        assert_eq!(keypoint_depth(&depth, (20, 20), (3, 3), 2), None);
        assert_eq!(keypoint_depth(&depth, (20, 20), (0, 0), 2), Some(2.0));
        assert_eq!(keypoint_depth(&depth, (20, 20), (19, 19), 2), Some(1.0));
    }
}
