//! `Frame`: what tracking knows of one image (pair): ORB keypoints (undistorted), descriptors,
//! the grid for search by projection, per-keypoint depth and right-image column, and the
//! map points matched so far. Built by the [front ends](crate::frontend).

use nalgebra::{Vector2, Vector3};
use slam_camera::{CameraModel, Pinhole};
use slam_optim::camera::{Information, Measurement, StereoPinhole};
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, FeatureGrid, Features, KeyPoint};

use crate::map::ids::MapPointId;

/// One tracked image (pair).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Frame {
    /// Sequence number given by the caller.
    pub id: u64,
    /// Timestamp, seconds.
    pub stamp: f64,
    /// The rectified (or undistorted) pinhole and `fx · baseline`.
    pub camera: StereoPinhole,
    /// Undistorted keypoints (ORB-SLAM2's `mvKeysUn`), level-0 pixels of `camera`.
    pub keypoints: Vec<KeyPoint>,
    /// `descriptors[i]` describes `keypoints[i]`.
    pub descriptors: Vec<Descriptor>,
    /// Column of the keypoint in the right image (real or virtual for RGB-D).
    pub u_right: Vec<Option<f32>>,
    /// Depth of the keypoint, metres.
    pub depth: Vec<Option<f32>>,
    /// σ (pixels) of an RGB-D frame's disparity `bf / z`, from its depth sensor's noise
    /// (`bf · σ_z / z²`); `None` for a stereo frame, whose right column is a keypoint match as
    /// accurate as the keypoint.
    pub disparity_sigma: Option<f64>,
    /// For a stereo frame, the disparity offset at the principal point (pixels) its `u_right`
    /// and `depth` were corrected by (see [`Frame::disparity_correction`]); `None` for RGB-D,
    /// whose disparity comes from the depth sensor.
    pub disparity_offset: Option<f32>,
    /// Seconds from the colour exposure to the depth image's (depth stamp − colour stamp) of an
    /// RGB-D frame whose depth sensor is not synchronised with its camera; 0 for stereo and
    /// synchronised depth. Tracking moves the depths to the colour instant
    /// (`tracking/depth_lag.rs`).
    pub depth_lag: f64,
    /// Keypoints binned for search by projection. Not serialised: an index of `keypoints`
    /// and `bounds`, rebuilt after loading ([`Frame::rebuild_grid`]).
    #[cfg_attr(feature = "serde", serde(skip, default = "empty_grid"))]
    pub grid: FeatureGrid,
    /// `[min_x, max_x, min_y, max_y]` of the undistorted image.
    pub bounds: [f32; 4],
    /// Scale of each pyramid level.
    pub scale_factors: Vec<f32>,
    /// `T_cw` once tracked.
    pub t_cw: Option<Se3>,
    /// The map point matched to each keypoint.
    pub map_points: Vec<Option<MapPointId>>,
    /// Keypoints whose match the last pose optimisation rejected.
    pub outliers: Vec<bool>,
}

impl Frame {
    /// Assembles a frame from undistorted keypoints and their depth information.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn assemble(
        id: u64,
        stamp: f64,
        camera: StereoPinhole,
        features: Features,
        u_right: Vec<Option<f32>>,
        depth: Vec<Option<f32>>,
        bounds: [f32; 4],
        scale_factors: Vec<f32>,
    ) -> Self {
        let n = features.keypoints.len();
        let grid = grid_of(&features.keypoints, bounds);
        Self {
            id,
            stamp,
            camera,
            keypoints: features.keypoints,
            descriptors: features.descriptors,
            u_right,
            depth,
            disparity_sigma: None,
            disparity_offset: None,
            depth_lag: 0.0,
            grid,
            bounds,
            scale_factors,
            t_cw: None,
            map_points: vec![None; n],
            outliers: vec![false; n],
        }
    }

    /// Number of keypoints.
    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    /// Whether there are no keypoints.
    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }

    /// Keypoints with a depth.
    pub fn stereo_count(&self) -> usize {
        self.depth.iter().flatten().count()
    }

    /// Baseline (real or virtual), metres; 0 for a monocular frame.
    pub fn baseline(&self) -> f64 {
        self.camera.bf / self.camera.fx
    }

    /// Whether the frame is of one camera (`bf = 0`): no keypoint has depth, and its map's
    /// scale is the monocular start's (median depth 1), not metres.
    pub fn is_monocular(&self) -> bool {
        self.camera.bf == 0.0
    }

    /// The pinhole of the undistorted keypoints.
    pub fn pinhole(&self) -> Pinhole {
        Pinhole {
            fx: self.camera.fx,
            fy: self.camera.fy,
            cx: self.camera.cx,
            cy: self.camera.cy,
        }
    }

    /// Keypoint `i` as the optimisers measure it: its pixel, with the right column where it has
    /// one, and `1/σ²` of its pyramid level (σ = the level's scale, in pixels); an RGB-D
    /// keypoint's disparity has its depth sensor's σ instead.
    pub fn measurement(&self, i: usize) -> (Measurement, Information) {
        let k = &self.keypoints[i];
        let (x, y) = (f64::from(k.x), f64::from(k.y));
        let measurement = match self.u_right[i] {
            Some(ur) => Measurement::Stereo(Vector3::new(x, y, f64::from(ur))),
            None => Measurement::Mono(Vector2::new(x, y)),
        };
        let s = f64::from(self.scale_factors[k.octave as usize]);
        let pixel = 1.0 / (s * s);
        let information = match (&measurement, self.disparity_sigma) {
            (Measurement::Stereo(_), Some(sigma)) => Information::Depth {
                pixel,
                disparity: 1.0 / (sigma * sigma),
            },
            _ => Information::Isotropic(pixel),
        };
        (measurement, information)
    }

    /// What a disparity offset `offset` at the principal point adds to the disparity of
    /// keypoint `i`: `offset · (1 + x²)`, `x = (u − cx) / fx`, as a yaw `ψ = offset / fx` of
    /// the right camera does (to first order in `ψ`).
    pub fn disparity_correction(&self, i: usize, offset: f32) -> f32 {
        let x = (self.keypoints[i].x - self.camera.cx as f32) / self.camera.fx as f32;
        offset * (1.0 + x * x)
    }

    /// The disparity `u − u_right` of stereo keypoint `i` as the images measured it, before the
    /// [offset correction](Self::set_disparity_offset); `None` without one or for RGB-D.
    pub fn raw_disparity(&self, i: usize) -> Option<f32> {
        let offset = self.disparity_offset?;
        let ur = (*self.u_right.get(i)?)?;
        Some(self.keypoints[i].x - ur - self.disparity_correction(i, offset))
    }

    /// Corrects a stereo frame's right columns and depths for the disparity offset `offset` at
    /// the principal point (the true disparity is the measured one plus
    /// [`disparity_correction`](Self::disparity_correction)), replacing the correction made
    /// before; a keypoint whose corrected disparity is not positive loses its depth. Nothing
    /// happens to an RGB-D frame.
    pub fn set_disparity_offset(&mut self, offset: f32) {
        let Some(applied) = self.disparity_offset.filter(|a| *a != offset) else {
            return;
        };
        for i in 0..self.len() {
            let Some(ur) = self.u_right[i] else { continue };
            let x = self.keypoints[i].x;
            let disparity = x - ur - self.disparity_correction(i, applied)
                + self.disparity_correction(i, offset);
            if disparity > 0.0 {
                self.u_right[i] = Some(x - disparity);
                self.depth[i] = Some(self.camera.bf as f32 / disparity);
            } else {
                self.u_right[i] = None;
                self.depth[i] = None;
            }
        }
        self.disparity_offset = Some(offset);
    }

    /// Keypoint `i` in camera coordinates from its depth.
    pub fn point_in_camera(&self, i: usize) -> Option<Vector3<f64>> {
        let z = f64::from((*self.depth.get(i)?)?);
        let k = &self.keypoints[i];
        let ray = self
            .pinhole()
            .unproject(&Vector2::new(f64::from(k.x), f64::from(k.y)))?;
        Some(ray * z)
    }

    /// Keypoint `i` in world coordinates from its depth and the frame's pose.
    pub fn point_in_world(&self, i: usize) -> Option<Vector3<f64>> {
        let t_cw = self.t_cw?;
        Some(t_cw.inverse_act(&self.point_in_camera(i)?))
    }

    /// Camera centre in the world, once tracked.
    pub fn centre(&self) -> Option<Vector3<f64>> {
        self.t_cw.map(|t_cw| t_cw.inverse_act(&Vector3::zeros()))
    }

    /// Whether level-0 pixel `(u, v)` is inside the undistorted image.
    pub fn in_bounds(&self, u: f64, v: f64) -> bool {
        let b = self.bounds.map(f64::from);
        u >= b[0] && u < b[1] && v >= b[2] && v < b[3]
    }

    /// Indexes the keypoints in the grid again (a frame read back from a file has none).
    pub fn rebuild_grid(&mut self) {
        self.grid = grid_of(&self.keypoints, self.bounds);
    }
}

/// ORB-SLAM2's grid of `keypoints` over `bounds`.
fn grid_of(keypoints: &[KeyPoint], bounds: [f32; 4]) -> FeatureGrid {
    FeatureGrid::new(
        keypoints,
        (bounds[0], bounds[1]),
        (bounds[2], bounds[3]),
        FeatureGrid::DEFAULT_COLS,
        FeatureGrid::DEFAULT_ROWS,
    )
}

/// The grid of a frame just deserialised, until [`Frame::rebuild_grid`].
#[cfg(feature = "serde")]
fn empty_grid() -> FeatureGrid {
    grid_of(&[], [0.0; 4])
}
