//! `KeyFrame`: a tracked frame kept in the map, with the map point of each keypoint. Read
//! through its accessors; the [`Map`](super::Map) changes it, so that a keyframe's points and
//! their observations always agree.

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, KeyPoint};
use slam_preint::ImuBias;

use super::ids::{KeyFrameId, MapPointId};
use crate::frame::Frame;

/// A keyframe: a frame kept in the map.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KeyFrame {
    id: KeyFrameId,
    t_cw: Se3,
    /// The frame it was made from: its keypoints, grid and depths as tracking saw them, its
    /// `map_points` the keyframe's, its `t_cw` always `Some(t_cw)`; never handed out mutably.
    frame: Frame,
    /// Its velocity and IMU bias, once the map's IMU is initialised.
    imu: Option<KeyFrameImu>,
}

/// The inertial state of a keyframe besides its pose.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KeyFrameImu {
    /// Velocity of the body in the world, m/s.
    pub velocity: Vector3<f64>,
    /// The IMU bias from this keyframe to the next.
    pub bias: ImuBias,
}

impl KeyFrame {
    /// The keyframe `id` of a tracked `frame` (pose `t_cw`), without map points yet.
    pub(super) fn new(id: KeyFrameId, frame: &Frame, t_cw: Se3) -> Self {
        let mut frame = frame.clone();
        frame.t_cw = Some(t_cw);
        frame.map_points.fill(None);
        frame.outliers.fill(false);
        Self {
            id,
            t_cw,
            frame,
            imu: None,
        }
    }

    /// Its velocity and IMU bias, once known.
    pub fn imu(&self) -> Option<&KeyFrameImu> {
        self.imu.as_ref()
    }

    /// Sets its velocity and IMU bias.
    pub(super) fn set_imu(&mut self, imu: KeyFrameImu) {
        self.imu = Some(imu);
    }

    /// Its id.
    pub fn id(&self) -> KeyFrameId {
        self.id
    }

    /// The frame it was made from (keypoints, grid for search by projection, depths), with
    /// the keyframe's pose and points.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The id of the frame it was made from.
    pub fn frame_id(&self) -> u64 {
        self.frame.id
    }

    /// Timestamp, seconds.
    pub fn stamp(&self) -> f64 {
        self.frame.stamp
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
        &self.frame.camera
    }

    /// Undistorted keypoints.
    pub fn keypoints(&self) -> &[KeyPoint] {
        &self.frame.keypoints
    }

    /// Their descriptors.
    pub fn descriptors(&self) -> &[Descriptor] {
        &self.frame.descriptors
    }

    /// Right-image columns (real or virtual).
    pub fn u_right(&self) -> &[Option<f32>] {
        &self.frame.u_right
    }

    /// Depths, metres.
    pub fn depth(&self) -> &[Option<f32>] {
        &self.frame.depth
    }

    /// Scale of each pyramid level.
    pub fn scale_factors(&self) -> &[f32] {
        &self.frame.scale_factors
    }

    /// The map point of each keypoint.
    pub fn map_points(&self) -> &[Option<MapPointId>] {
        &self.frame.map_points
    }

    /// The map point of keypoint `index`.
    pub fn map_point(&self, index: usize) -> Option<MapPointId> {
        self.frame.map_points.get(index).copied().flatten()
    }

    /// Sets the point of keypoint `index`; `false` when there is no such keypoint.
    pub(super) fn set_map_point(&mut self, index: usize, point: Option<MapPointId>) -> bool {
        match self.frame.map_points.get_mut(index) {
            Some(slot) => {
                *slot = point;
                true
            }
            None => false,
        }
    }

    /// Indexes its keypoints in its frame's grid again (after loading).
    pub(super) fn rebuild_grid(&mut self) {
        self.frame.rebuild_grid();
    }

    /// Moves the keyframe to `t_cw`.
    pub(super) fn set_t_cw(&mut self, t_cw: Se3) {
        self.t_cw = t_cw;
        self.frame.t_cw = Some(t_cw);
    }

    /// Corrects its stereo keypoints for the disparity offset `offset` (see
    /// [`Frame::set_disparity_offset`]).
    pub(super) fn set_disparity_offset(&mut self, offset: f32) {
        self.frame.set_disparity_offset(offset);
    }

    /// ORB-SLAM2's weight of the observation by keypoint `index`: 2 with a right-image column
    /// (stereo / RGB-D), else 1.
    pub(super) fn observation_weight(&self, index: usize) -> usize {
        if self.frame.u_right.get(index).is_some_and(Option::is_some) {
            2
        } else {
            1
        }
    }
}
