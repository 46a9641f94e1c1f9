//! `KeyFrame`: a tracked frame kept in the map, with the map point of each keypoint. Read
//! through its accessors; the [`Map`](super::Map) changes it, so that a keyframe's points and
//! their observations always agree.

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, KeyPoint};

use super::ids::{KeyFrameId, MapPointId};
use crate::frame::Frame;

/// A keyframe: a frame kept in the map.
#[derive(Debug, Clone)]
pub struct KeyFrame {
    id: KeyFrameId,
    frame_id: u64,
    stamp: f64,
    t_cw: Se3,
    camera: StereoPinhole,
    keypoints: Vec<KeyPoint>,
    descriptors: Vec<Descriptor>,
    u_right: Vec<Option<f32>>,
    depth: Vec<Option<f32>>,
    scale_factors: Vec<f32>,
    map_points: Vec<Option<MapPointId>>,
}

impl KeyFrame {
    /// The keyframe `id` of a tracked `frame` (pose `t_cw`), without map points yet.
    pub(super) fn new(id: KeyFrameId, frame: &Frame, t_cw: Se3) -> Self {
        Self {
            id,
            frame_id: frame.id,
            stamp: frame.stamp,
            t_cw,
            camera: frame.camera,
            keypoints: frame.keypoints.clone(),
            descriptors: frame.descriptors.clone(),
            u_right: frame.u_right.clone(),
            depth: frame.depth.clone(),
            scale_factors: frame.scale_factors.clone(),
            map_points: vec![None; frame.len()],
        }
    }

    /// Its id.
    pub fn id(&self) -> KeyFrameId {
        self.id
    }

    /// The id of the frame it was made from.
    pub fn frame_id(&self) -> u64 {
        self.frame_id
    }

    /// Timestamp, seconds.
    pub fn stamp(&self) -> f64 {
        self.stamp
    }

    /// `T_cw`: world to this camera.
    pub fn t_cw(&self) -> &Se3 {
        &self.t_cw
    }

    /// Camera centre in the world.
    pub fn centre(&self) -> Vector3<f64> {
        self.t_cw.inverse_act(&Vector3::zeros())
    }

    /// The rectified (or undistorted) pinhole and `fx · baseline`.
    pub fn camera(&self) -> &StereoPinhole {
        &self.camera
    }

    /// Undistorted keypoints.
    pub fn keypoints(&self) -> &[KeyPoint] {
        &self.keypoints
    }

    /// Their descriptors.
    pub fn descriptors(&self) -> &[Descriptor] {
        &self.descriptors
    }

    /// Right-image columns (real or virtual).
    pub fn u_right(&self) -> &[Option<f32>] {
        &self.u_right
    }

    /// Depths, metres.
    pub fn depth(&self) -> &[Option<f32>] {
        &self.depth
    }

    /// Scale of each pyramid level.
    pub fn scale_factors(&self) -> &[f32] {
        &self.scale_factors
    }

    /// The map point of each keypoint.
    pub fn map_points(&self) -> &[Option<MapPointId>] {
        &self.map_points
    }

    /// The map point of keypoint `index`.
    pub fn map_point(&self, index: usize) -> Option<MapPointId> {
        self.map_points.get(index).copied().flatten()
    }

    /// Sets the point of keypoint `index`; `false` when there is no such keypoint.
    pub(super) fn set_map_point(&mut self, index: usize, point: Option<MapPointId>) -> bool {
        match self.map_points.get_mut(index) {
            Some(slot) => {
                *slot = point;
                true
            }
            None => false,
        }
    }

    /// ORB-SLAM2's weight of the observation by keypoint `index`: 2 with a right-image column
    /// (stereo / RGB-D), else 1.
    pub(super) fn observation_weight(&self, index: usize) -> usize {
        if self.u_right.get(index).is_some_and(Option::is_some) {
            2
        } else {
            1
        }
    }
}
