//! Stereo / RGB-D tracking: ORB-SLAM2's tracking thread. The first frame with enough depth
//! starts the map; every later frame goes through three stages, each under one read guard of the map: the motion model (predicted by constant
//! velocity, matched to the previous frame's points by projection, rotation consistent,
//! pose-optimised; without a velocity, or when it fails, the reference keyframe matched by
//! descriptor, see `tracking/reference.rs`), the local map (matched to the points of the keyframes that
//! share its points and their covisible neighbours, optimised again, and accepted only when the
//! inliers pin the pose down, see `tracking/support.rs`) and the keyframe decision (ORB-SLAM2's, with
//! whether the other end accepts keyframes as an input). Tracking never changes the map: a
//! keyframe is a [`KeyFrameRequest`] sent on a channel, and the frame after it finds the
//! keyframe (and its new points) in the map.
//!
//! A stereo frame is first corrected for the rig's disparity offset, which tracking estimates
//! from its consecutive frames (`tracking/disparity_offset.rs`); a changed correction reaches
//! the map with the next keyframe. An RGB-D frame whose depth was taken at another instant
//! than its colour image has its depths moved to the colour instant by the motion model
//! (`tracking/depth_lag.rs`).
//!
//! With an IMU ([`Tracker::with_imu`]) and once the map's IMU is initialised, the IMU
//! preintegrated from the last tracked frame predicts the pose instead of constant velocity,
//! a tracked frame's pose is refined with the IMU factor to the last tracked frame, and a frame
//! vision cannot track takes the IMU's pose for up to [`TrackerConfig::imu_only_seconds`]
//! (`ImuOnly`; `tracking/inertial.rs`).
//!
//! When a frame cannot be tracked the state is `Lost` (or `ImuOnly`); the following frames are matched to the
//! reference keyframe by descriptor from the last tracked pose, then, failing that, searched
//! with wide windows against the local map of the last keyframe, and last (with a vocabulary,
//! [`Tracker::with_vocabulary`]) relocalised by place recognition in the map's keyframe
//! database (`tracking/relocalisation.rs`); tracking resumes when one succeeds. When vision
//! has failed for more than [`TrackerConfig::new_map_after_seconds`] (ORB-SLAM3's 3 s of
//! relocalisation), the first frame that can start a map starts a new one in the atlas: the
//! lost map is set aside as it is ([`Atlas::start_new_map`](crate::map::Atlas::start_new_map)),
//! as ORB-SLAM3's `CreateMapInAtlas`, and tracking goes on in the new map.

mod depth_lag;
mod disparity_offset;
mod inertial;
mod keyframe_request;
mod local_map;
mod reference;
mod relocalisation;
mod support;
#[cfg(test)]
mod tests;

use disparity_offset::DisparityOffset;
pub(crate) use disparity_offset::RECALIBRATION_PIXELS;
pub use keyframe_request::{
    KeyFrameQueue, KeyFrameRequest, KeyFrameSink, MonocularMapStart, Waited, keyframe_channel,
};

use std::sync::Arc;

use slam_optim::lie::{LieGroup, Se3};
use slam_optim::pose_only::{PoseObservation, PoseOnlyOptions, optimize_pose};

use slam_orb::bow::Vocabulary;
use slam_preint::{ImuSample, PreintegrationParams};

use crate::frame::Frame;
use crate::inertial::ImuState;
use crate::map::{KeyFrameId, Map, MapId, MapPointId, MapStore};
use crate::matcher::{search_from_last_frame, search_local_points};
use crate::monocular::{MonocularStartConfig, search_for_initialisation};
use inertial::TrackingImu;
pub(crate) use local_map::project;
use local_map::{keyframes_of, local_keyframes, points_of, viewing_keyframes};

/// Where tracking stands after a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TrackingState {
    /// No map yet (the frames so far lacked keypoints or depth).
    NotInitialized,
    /// The frame was tracked.
    Ok,
    /// The frame could not be tracked.
    Lost,
    /// Vision could not track the frame; its pose is the IMU's, predicted from the last tracked
    /// frame (at most [`TrackerConfig::imu_only_seconds`] before).
    ImuOnly,
    /// Vision could not track the frame; its pose is a GPS/IMU filter's, given by the system
    /// around the tracker (the `slam` crate's GPS fallback; the tracker never says it itself).
    Gps,
}

/// Settings of the tracker (ORB-SLAM2's values by default).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TrackerConfig {
    /// Points closer than this many baselines are "close" (reliable depth; ORB-SLAM2's `ThDepth`).
    pub close_depth_baselines: f64,
    /// Keypoints a frame needs to start the map.
    pub min_init_keypoints: usize,
    /// Keypoints with depth a frame needs to start the map.
    pub min_init_depths: usize,
    /// Search radius (pixels at level 0) of the motion-model search.
    pub motion_window: f32,
    /// Search radius factor of the local-map search.
    pub local_window: f32,
    /// Search radius factor when recovering from a lost frame.
    pub recovery_window: f32,
    /// Matches the motion-model search needs before its pose optimisation.
    pub min_motion_matches: usize,
    /// Matches the reference-keyframe search needs before its pose optimisation.
    pub min_reference_matches: usize,
    /// Inliers a frame needs after the local-map optimisation to count as tracked.
    pub min_inliers: usize,
    /// Largest standard deviation of a tracked frame's position, baselines (see
    /// `tracking/support.rs`): a pose its inliers do not pin down to within the rig's own baseline is
    /// `Lost`. Measured on the real and simulated sequences: at most 0.08 baselines; only far
    /// points (no parallax) give tens of baselines.
    pub max_position_sigma_baselines: f64,
    /// Largest standard deviation of a tracked frame's orientation, radians (measured: at
    /// most 0.0017; points on one line leave the rotation about it free).
    pub max_rotation_sigma: f64,
    /// Whether a keyframe makes map points of all its keypoints with depth, not only the close
    /// ones (and at least the 100 nearest) as ORB-SLAM2's `CreateNewKeyFrame`, whose local
    /// mapping triangulates the far keypoints between keyframes instead. Off by default:
    /// measured with local mapping on the simulated 30 s sequences (seeds 0, 3, 7), on gives
    /// stereo 4.8 / 5.5 / 4.9 mm and RGB-D 13.3 / 13.5 / 13.2 mm, off 3.4 / 6.8 / 6.6 mm and
    /// 10.0 / 12.5 / 9.2 mm; the real KITTI clip 0.94 m and 0.93 m.
    pub far_points: bool,
    /// Whether stereo frames are corrected for the rig's disparity offset, estimated online
    /// from the tracked frames (`tracking/disparity_offset.rs`). Measured on the real KITTI
    /// clip: the images measure every disparity about 1 pixel short of what the ground-truth
    /// motion and the calibration imply; off, the trajectory is 6.4 % too long (ATE 0.94 m,
    /// deterministic), on 0.9 % (0.15 m, the estimate reaching 1.25 pixels).
    pub estimate_disparity_offset: bool,
    /// Keyframes at most this many frames apart (ORB-SLAM2: the frame rate).
    pub max_frames_between_keyframes: u64,
    /// With an IMU that is not initialised yet, a keyframe at least this often, seconds
    /// (ORB-SLAM3: 0.25 for stereo- and RGB-D-inertial), so that the initialisation has its
    /// keyframes even when the camera stands still; `None` without an IMU.
    pub imu_keyframe_interval: Option<f64>,
    /// Covisible neighbours taken per local keyframe.
    pub covisible_per_keyframe: usize,
    /// Largest local map, keyframes.
    pub max_local_keyframes: usize,
    /// Keyframes added to the local map because they look at the frame's place from nearby,
    /// though covisibility does not link them to it.
    pub viewing: ViewingKeyFrames,
    /// Schedule of each pose optimisation.
    pub pose: PoseOnlyOptions,
    /// With an initialised IMU, how long after the last tracked frame the IMU alone gives the
    /// frames vision cannot track their pose, s (ORB-SLAM3 keeps a recently lost map for 5 s;
    /// an accelerometer bias error of 0.02 m/s² alone is 9 cm after 3 s).
    #[cfg_attr(feature = "serde", serde(default = "default_imu_only_seconds"))]
    pub imu_only_seconds: f64,
    /// Track against the map as it is: no keyframe is ever requested (nor a map started), so
    /// nothing changes the map (a loaded one, [`Map::load`](crate::Map)).
    #[cfg_attr(feature = "serde", serde(default))]
    pub localization_only: bool,
    /// How long vision may fail to place the frames (relocalisation failing since the first
    /// frame it lost), seconds, before a frame that can start a map starts a new one and the
    /// lost map is set aside (ORB-SLAM3's 3 s for stereo / RGB-D); `None`: never, the lost map
    /// stays active. Never in localisation-only mode.
    #[cfg_attr(feature = "serde", serde(default = "default_new_map_after_seconds"))]
    pub new_map_after_seconds: Option<f64>,
    /// The two-view start of a monocular map.
    #[cfg_attr(feature = "serde", serde(default))]
    pub monocular_start: MonocularStartConfig,
}

/// Which keyframes outside the covisible local map look at a frame's place: a camera that
/// comes back to a place it mapped before (a room it turns around in) finds the old points
/// through them instead of mapping the place anew and drifting.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ViewingKeyFrames {
    /// At most this many (0: ORB-SLAM2's covisibility-only local map).
    pub count: usize,
    /// Largest angle between their optical axis and the frame's, radians.
    pub max_angle: f64,
    /// Largest distance of their centre from the frame's, in the frame's median depths.
    pub max_distance_depths: f64,
}

impl Default for ViewingKeyFrames {
    /// Measured on the simulated 30 s sequences (`--deterministic`, docs/BENCHMARKS.md): the
    /// `indoor-difficult` ATE goes from 40 to 19 mm, `indoor-easy` and `rgbd-easy` stay or
    /// improve; wider limits (35°, one depth) helped `indoor-difficult` as much but cost
    /// `rgbd-easy` seeds 0 and 7 0.3–0.5 mm.
    fn default() -> Self {
        Self {
            count: 10,
            max_angle: 20f64.to_radians(),
            max_distance_depths: 0.3,
        }
    }
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            close_depth_baselines: 35.0,
            min_init_keypoints: 500,
            min_init_depths: 100,
            motion_window: 7.0,
            local_window: 1.0,
            recovery_window: 5.0,
            min_motion_matches: 20,
            min_reference_matches: 15,
            min_inliers: 30,
            max_position_sigma_baselines: 1.0,
            max_rotation_sigma: 0.01,
            far_points: false,
            estimate_disparity_offset: true,
            max_frames_between_keyframes: 20,
            imu_keyframe_interval: None,
            covisible_per_keyframe: 10,
            max_local_keyframes: 80,
            viewing: ViewingKeyFrames::default(),
            pose: PoseOnlyOptions::default(),
            imu_only_seconds: default_imu_only_seconds(),
            localization_only: false,
            new_map_after_seconds: default_new_map_after_seconds(),
            monocular_start: MonocularStartConfig::default(),
        }
    }
}

/// [`TrackerConfig::imu_only_seconds`]'s default.
fn default_imu_only_seconds() -> f64 {
    3.0
}

/// [`TrackerConfig::new_map_after_seconds`]'s default (ORB-SLAM3's `Tracking::Track`: a
/// visual map stays `RECENTLY_LOST`, relocalising, for 3 s).
fn default_new_map_after_seconds() -> Option<f64> {
    Some(3.0)
}

/// What happened to one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingResult {
    /// The state after the frame.
    pub state: TrackingState,
    /// `T_cw` of the frame when tracked (or the first frame's).
    pub t_cw: Option<Se3>,
    /// Map points matched after the local-map search (the first frame: the points it makes).
    pub matches: usize,
    /// Of those, inliers of the final pose optimisation.
    pub inliers: usize,
    /// Whether a keyframe of this frame was requested.
    pub keyframe_requested: bool,
    /// The reference keyframe and `T_cr`, the frame's pose relative to it when tracked: the
    /// frame's place in the map, which follows when local mapping moves the keyframe.
    pub reference: Option<(KeyFrameId, Se3)>,
    /// Where the map's IMU initialisation stands (local mapping makes it; tracking uses the
    /// IMU once it is initialised).
    pub imu: ImuState,
    /// Keyframes in the atlas (every map) after the frame, as tracking sees it (local mapping
    /// may still hold requests): what a caller watches to see that the map is kept.
    pub keyframes: usize,
    /// Map points in the atlas after the frame, likewise.
    pub points: usize,
    /// The active map after the frame: the one the frame's pose is in when it has one.
    pub map: MapId,
}

impl TrackingResult {
    fn untracked(state: TrackingState) -> Self {
        Self {
            state,
            t_cw: None,
            matches: 0,
            inliers: 0,
            keyframe_requested: false,
            reference: None,
            imu: ImuState::NotInitialised,
            keyframes: 0,
            points: 0,
            map: MapId::default(),
        }
    }
}

/// The tracker: owns the previous frame and motion model, reads the shared map, requests
/// keyframes.
#[derive(Debug)]
pub struct Tracker {
    config: TrackerConfig,
    map: Arc<MapStore>,
    keyframes: KeyFrameSink,
    state: TrackingState,
    last: Option<Frame>,
    /// The motion model `T_cl = T_cw(k) · T_cw(k−1)⁻¹` of the last two tracked frames.
    t_cl: Option<Se3>,
    /// Seconds between the two frames of `t_cl`.
    t_cl_interval: f64,
    reference: Option<KeyFrameId>,
    last_keyframe_frame: u64,
    /// The stamp of the frame of the keyframe requested last, s.
    last_keyframe_stamp: f64,
    /// The frame id of the keyframe requested last, until it is found in the map.
    requested: Option<u64>,
    initial_t_cw: Se3,
    disparity_offset: DisparityOffset,
    /// The disparity offset of the keyframe requested last (what the map has taken).
    keyframe_disparity_offset: Option<f32>,
    /// IMU samples received since the last keyframe request, which takes them.
    imu: Vec<ImuSample>,
    /// The last tracked frame's reference keyframe and `T_cr` to it.
    last_reference: Option<(KeyFrameId, Se3)>,
    /// The map's loop corrections the last frame's pose follows.
    corrections: u64,
    /// The vocabulary of the map's keyframe database, for relocalisation.
    vocabulary: Option<Arc<Vocabulary>>,
    /// The IMU, when the rig has one.
    inertial: Option<TrackingImu>,
    /// The stamp of the first frame vision lost since the last tracked one.
    lost_since: Option<f64>,
    /// A monocular map's first view, until a later frame starts the map with it.
    monocular_reference: Option<Frame>,
    /// The pose of the next frame from outside while vision is lost
    /// ([`Tracker::set_pose_prior`]).
    pose_prior: Option<Se3>,
}

impl Tracker {
    /// A tracker that reads `map` and sends its keyframe requests to `keyframes`; the first
    /// frame gets pose `T_cw` = identity. On a map that has keyframes already (a loaded one)
    /// it starts lost: the first frame is placed in that map by relocalisation.
    pub fn new(config: TrackerConfig, map: Arc<MapStore>, keyframes: KeyFrameSink) -> Self {
        let state = if map.read().keyframe_count() > 0 {
            TrackingState::Lost
        } else {
            TrackingState::NotInitialized
        };
        Self {
            config,
            map,
            keyframes,
            state,
            last: None,
            t_cl: None,
            t_cl_interval: 0.0,
            reference: None,
            last_keyframe_frame: 0,
            last_keyframe_stamp: f64::NEG_INFINITY,
            requested: None,
            initial_t_cw: Se3::identity(),
            disparity_offset: DisparityOffset::default(),
            keyframe_disparity_offset: None,
            imu: Vec::new(),
            last_reference: None,
            corrections: 0,
            vocabulary: None,
            inertial: None,
            lost_since: None,
            monocular_reference: None,
            pose_prior: None,
        }
    }

    /// The same with the rig's IMU (`params` its noise and gravity magnitude, `t_bc` the camera
    /// in its frame): once local mapping initialises the map's IMU, tracking uses it (module
    /// docs).
    pub fn with_imu(mut self, params: PreintegrationParams, t_bc: Se3) -> Self {
        self.inertial = Some(TrackingImu::new(params, t_bc));
        self
    }

    /// The same, relocalising a lost frame by place recognition in the map's keyframe database
    /// (which local mapping fills with the same `vocabulary`).
    pub fn with_vocabulary(mut self, vocabulary: Arc<Vocabulary>) -> Self {
        self.vocabulary = Some(vocabulary);
        self
    }

    /// Takes an IMU sample (give them in time order, those up to a frame's stamp before the
    /// frame); the next keyframe request carries it to local mapping.
    pub fn push_imu(&mut self, sample: ImuSample) {
        if let Some(inertial) = self.inertial.as_mut() {
            inertial.push(sample);
        }
        // Without keyframes no request would ever take them.
        if !self.config.localization_only {
            self.imu.push(sample);
        }
    }

    /// Sets the pose `T_cw` given to the first frame (e.g. from ground truth, to compare).
    pub fn set_initial_pose(&mut self, t_cw: Se3) {
        self.initial_t_cw = t_cw;
    }

    /// Gives the next frame, if vision has lost its place, the pose `T_cw` an outside source
    /// knows (a GPS/IMU filter through the map's alignment to ENU): the recovery searches start
    /// around it, and when none finds the frame's place in the map (a place not mapped
    /// before) a frame that can start a map continues the same map at that pose instead of
    /// starting a new one, so that the keyframes before the loss stay with the new ones in one
    /// world. Used by one frame; ignored while tracking.
    pub fn set_pose_prior(&mut self, t_cw: Se3) {
        self.pose_prior = Some(t_cw);
    }

    /// The map.
    pub fn map(&self) -> &Arc<MapStore> {
        &self.map
    }

    /// The current state.
    pub fn state(&self) -> TrackingState {
        self.state
    }

    /// The last tracked frame (with its matches), if any.
    pub fn last_frame(&self) -> Option<&Frame> {
        self.last.as_ref()
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The stereo rig's disparity offset estimated so far, pixels (see
    /// [`TrackerConfig::estimate_disparity_offset`]).
    pub fn disparity_offset(&self) -> f64 {
        self.disparity_offset.offset()
    }

    /// Tracks one frame.
    pub fn track(&mut self, frame: Frame) -> TrackingResult {
        let mut result = self.track_frame(frame);
        let map = self.map.read();
        result.imu = map.imu_state();
        result.map = map.id();
        let atlas = map.atlas();
        (result.keyframes, result.points) = (atlas.keyframe_count(), atlas.point_count());
        result
    }

    /// [`Self::track`] but for the IMU state.
    fn track_frame(&mut self, mut frame: Frame) -> TrackingResult {
        if self.config.estimate_disparity_offset {
            frame.set_disparity_offset(self.disparity_offset.offset() as f32);
        }
        if self.state == TrackingState::NotInitialized {
            return if frame.is_monocular() {
                self.initialize_monocular(frame)
            } else {
                self.initialize(frame, self.initial_t_cw)
            };
        }
        if let (Some(t_cl), TrackingState::Ok) = (&self.t_cl, self.state) {
            depth_lag::move_depth_to_colour_instant(&mut frame, t_cl, self.t_cl_interval);
        }
        self.await_monocular_start();
        let prior = self
            .pose_prior
            .take()
            .filter(|_| matches!(self.state, TrackingState::Lost | TrackingState::ImuOnly));
        let tracked = if self.track_motion_model(&mut frame, prior) {
            let (matches, inliers) = self.track_local_map(&mut frame);
            (inliers >= self.config.min_inliers && self.pose_supported(&frame))
                .then_some((matches, inliers))
        } else {
            None
        };
        let Some((matches, inliers)) = tracked else {
            self.t_cl = None;
            if let Some(t_cw) = prior
                && !self.config.localization_only
                && self.can_start_map(&frame)
            {
                return self.restart(frame, t_cw, false);
            }
            let lost_since = *self.lost_since.get_or_insert(frame.stamp);
            let given_up = self
                .config
                .new_map_after_seconds
                .is_some_and(|s| frame.stamp - lost_since > s);
            if given_up && !self.config.localization_only && self.can_start_map(&frame) {
                return self.restart(frame, self.initial_t_cw, true);
            }
            // Keep the last tracked frame as the anchor of the recovery search.
            return self.carry_on_imu(&frame).unwrap_or_else(|| {
                self.state = TrackingState::Lost;
                TrackingResult::untracked(TrackingState::Lost)
            });
        };
        if let Some(inertial) = self.inertial.as_mut() {
            let previous = (self.state == TrackingState::Ok)
                .then(|| self.last.as_ref().and_then(|l| Some((l.stamp, l.t_cw?))))
                .flatten();
            inertial.refine(&mut frame, &self.map.read(), previous);
        }
        let last = self.last.as_ref().and_then(|l| l.t_cw);
        self.t_cl_interval = self.last.as_ref().map_or(0.0, |l| frame.stamp - l.stamp);
        // After a lost stretch the last tracked frame is older: no motion model from it.
        self.t_cl = match (frame.t_cw, last, self.state) {
            (Some(t_cw), Some(t_lw), TrackingState::Ok) => Some(t_cw.compose(&t_lw.inverse())),
            _ => None,
        };
        let keyframe_requested =
            self.need_keyframe(&frame, inliers) && self.request_keyframe(&frame, false);
        let reference = self.reference.zip(frame.t_cw).and_then(|(r, t_cw)| {
            let t_rw = self.map.read().keyframe(r).map(|k| *k.t_cw())?;
            Some((r, t_cw.compose(&t_rw.inverse())))
        });
        let result = TrackingResult {
            state: TrackingState::Ok,
            t_cw: frame.t_cw,
            matches,
            inliers,
            keyframe_requested,
            reference,
            imu: ImuState::NotInitialised,
            keyframes: 0,
            points: 0,
            map: MapId::default(),
        };
        if self.config.estimate_disparity_offset
            && self.state == TrackingState::Ok
            && let Some(last) = &self.last
        {
            self.disparity_offset.observe(last, &frame);
        }
        self.state = TrackingState::Ok;
        self.lost_since = None;
        self.last = Some(frame);
        self.last_reference = reference;
        result
    }

    /// Starts tracking anew from `frame` at pose `t_cw`: with `new_map`, the lost map is set
    /// aside in the atlas and a new one started (module docs); without, the map goes on with
    /// `frame`'s keyframe placed at `t_cw` (a pose prior's, [`Self::set_pose_prior`]). What the
    /// tracker knew of the lost place goes, the rig's estimates (disparity offset, IMU samples)
    /// stay.
    fn restart(&mut self, frame: Frame, t_cw: Se3, new_map: bool) -> TrackingResult {
        if new_map {
            self.map.write().atlas_mut().start_new_map();
        }
        self.last = None;
        self.t_cl = None;
        self.reference = None;
        self.requested = None;
        self.last_reference = None;
        self.corrections = 0;
        self.lost_since = None;
        if let Some(inertial) = self.inertial.as_mut() {
            inertial.reset();
        }
        self.state = TrackingState::NotInitialized;
        self.initialize(frame, t_cw)
    }

    /// Whether `frame` has the keypoints and depths to start a map.
    fn can_start_map(&self, frame: &Frame) -> bool {
        frame.len() >= self.config.min_init_keypoints
            && frame.stereo_count() >= self.config.min_init_depths
    }

    /// A frame vision could not track takes the pose the IMU predicts from the last tracked
    /// frame, if that is recent enough (`ImuOnly`); `None` otherwise.
    fn carry_on_imu(&mut self, frame: &Frame) -> Option<TrackingResult> {
        let inertial = self.inertial.as_mut()?;
        let map = self.map.read();
        let Some(t_cw) = inertial.predict(&map, frame.stamp, self.config.imu_only_seconds) else {
            inertial.reset();
            return None;
        };
        let reference = self.last_reference.and_then(|(r, _)| {
            let t_rw = map.keyframe_pose(r)?;
            Some((r, t_cw.compose(&t_rw.inverse())))
        });
        self.state = TrackingState::ImuOnly;
        Some(TrackingResult {
            state: TrackingState::ImuOnly,
            t_cw: Some(t_cw),
            matches: 0,
            inliers: 0,
            keyframe_requested: false,
            reference,
            imu: ImuState::NotInitialised,
            keyframes: 0,
            points: 0,
            map: MapId::default(),
        })
    }

    /// Starts the map from the first frame with enough keypoints and depth, at pose `t_cw`:
    /// its keyframe makes a point of every keypoint with depth.
    fn initialize(&mut self, mut frame: Frame, t_cw: Se3) -> TrackingResult {
        if self.config.localization_only || !self.can_start_map(&frame) {
            return TrackingResult::untracked(TrackingState::NotInitialized);
        }
        frame.t_cw = Some(t_cw);
        let points = (0..frame.len())
            .filter(|&i| frame.point_in_world(i).is_some())
            .count();
        let keyframe_requested = self.request_keyframe(&frame, true);
        self.started(frame, points, keyframe_requested)
    }

    /// Tracking from `frame`, which started the map with `points` points (its keyframe
    /// requested or not): no motion model yet, no reference until the keyframe is in the map.
    fn started(&mut self, frame: Frame, points: usize, keyframe_requested: bool) -> TrackingResult {
        self.state = TrackingState::Ok;
        self.t_cl = None;
        let t_cw = frame.t_cw;
        self.last = Some(frame);
        self.last_reference = None;
        TrackingResult {
            state: TrackingState::Ok,
            t_cw,
            matches: points,
            inliers: points,
            keyframe_requested,
            reference: None,
            imu: ImuState::NotInitialised,
            keyframes: 0,
            points: 0,
            map: MapId::default(),
        }
    }

    /// Starts a monocular map (ORB-SLAM2's `MonocularInitialization`): the first frame with
    /// enough keypoints is the reference; each later one is matched to it and, when
    /// [`crate::monocular::initialise`] accepts the two views, the two become the map's first
    /// keyframes with the points they triangulate (the reference at the initial pose). Too few
    /// matches make the frame the new reference; any other refusal keeps the reference.
    fn initialize_monocular(&mut self, mut frame: Frame) -> TrackingResult {
        let not_yet = TrackingResult::untracked(TrackingState::NotInitialized);
        let required = self.config.monocular_start.min_matches;
        if self.config.localization_only || frame.len() <= required {
            self.monocular_reference = None;
            return not_yet;
        }
        let Some(mut reference) = self.monocular_reference.take() else {
            self.monocular_reference = Some(frame);
            return not_yet;
        };
        let matches = search_for_initialisation(&reference, &frame, MONOCULAR_START_WINDOW);
        if matches.len() < required {
            self.monocular_reference = Some(frame);
            return not_yet;
        }
        let config = &self.config.monocular_start;
        let Ok(start) = crate::monocular::initialise(&reference, &frame, &matches, config) else {
            self.monocular_reference = Some(reference);
            return not_yet;
        };
        let t_rw = self.initial_t_cw;
        reference.t_cw = Some(t_rw);
        frame.t_cw = Some(start.t_cr.compose(&t_rw));
        let points: Vec<_> = start
            .points
            .iter()
            .map(|p| (p.reference, p.current, t_rw.inverse_act(&p.p_r)))
            .collect();
        let made = points.len();
        let start = MonocularMapStart { reference, points };
        let keyframe_requested = self.send_keyframe_request(&frame, true, Some(Box::new(start)));
        self.started(frame, made, keyframe_requested)
    }

    /// Right after a monocular start, waits (up to [`MONOCULAR_START_WAIT`]) for local mapping
    /// to insert it: the start's points are all the map has, and the frame has nothing to
    /// match until they exist. (A stereo / RGB-D frame has its own depth meanwhile.)
    fn await_monocular_start(&self) {
        let started = self.reference.is_none() && self.requested.is_some();
        if !started || !self.last.as_ref().is_some_and(Frame::is_monocular) {
            return;
        }
        let deadline = std::time::Instant::now() + MONOCULAR_START_WAIT;
        while self.map.read().keyframe_count() < 2 && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    /// Sends a keyframe request for `frame`; whether it went.
    fn request_keyframe(&mut self, frame: &Frame, first: bool) -> bool {
        self.send_keyframe_request(frame, first, None)
    }

    /// [`Self::request_keyframe`], for a monocular start too.
    fn send_keyframe_request(
        &mut self,
        frame: &Frame,
        first: bool,
        monocular_start: Option<Box<MonocularMapStart>>,
    ) -> bool {
        let request = KeyFrameRequest {
            frame: frame.clone(),
            first,
            imu: std::mem::take(&mut self.imu),
            map: self.map.read().id(),
            monocular_start,
        };
        let sent = self.keyframes.send(request);
        if sent {
            self.requested = Some(frame.id);
            self.last_keyframe_frame = frame.id;
            self.last_keyframe_stamp = frame.stamp;
            self.keyframe_disparity_offset = frame.disparity_offset;
        }
        sent
    }

    /// Once the keyframe requested last is in the map, it becomes the reference keyframe and
    /// the last frame takes its points (those it matched and those the keyframe made).
    fn adopt_requested_keyframe(&mut self, map: &Map) {
        let Some(frame_id) = self.requested else {
            return;
        };
        let Some(kf) = map.latest_keyframe().filter(|k| k.frame_id() == frame_id) else {
            return;
        };
        self.reference = Some(kf.id());
        if let Some(last) = self.last.as_mut().filter(|l| l.id == frame_id) {
            last.map_points.copy_from_slice(kf.map_points());
        }
        self.requested = None;
    }

    /// After a loop correction moved the map, the last frame takes its place again from its
    /// reference keyframe (ORB-SLAM2's `UpdateLastFrame`), so that the motion model predicts
    /// in the corrected map.
    fn follow_corrections(&mut self, map: &Map) {
        if map.corrections() == self.corrections {
            return;
        }
        self.corrections = map.corrections();
        if let (Some(last), Some((r, t_lr))) = (self.last.as_mut(), self.last_reference)
            && let Some(t_rw) = map.keyframe_pose(r)
        {
            let t_lw = t_lr.compose(&t_rw);
            if let (Some(inertial), Some(before)) = (self.inertial.as_mut(), last.t_cw) {
                // T_w'w = T_w'l · T_lw.
                inertial.follow(&t_lw.inverse().compose(&before));
            }
            last.t_cw = Some(t_lw);
        }
    }

    /// Stage 1: the motion model; without one (the second frame, after a loss) or when it
    /// fails, the reference keyframe by descriptor (`tracking/reference.rs`); when that fails too, a wide
    /// search of the reference keyframe's local map around the last pose (around `prior`, an
    /// outside pose of a lost frame, when given). Each ends in a pose optimisation. Whether
    /// enough matches and inliers remain.
    fn track_motion_model(&mut self, frame: &mut Frame, prior: Option<Se3>) -> bool {
        let store = Arc::clone(&self.map);
        let map = store.read();
        self.adopt_requested_keyframe(&map);
        self.follow_corrections(&map);
        let Some((last, t_lw)) = self.last.as_ref().and_then(|l| Some((l, l.t_cw?))) else {
            // Started on a loaded map: around its first keyframe (where a run over the same
            // path starts), then place recognition over the whole map.
            let first = map.keyframes().next().map(|k| (k.id(), *k.t_cw()));
            return self.state == TrackingState::Lost
                && (first.is_some_and(|(kf, t_kw)| self.search_around(frame, &map, &[kf], t_kw))
                    || self.relocalise(frame, &map));
        };
        // The IMU's prediction once it is initialised, else constant velocity (not after a
        // loss).
        let imu_t_cw = self
            .inertial
            .as_ref()
            .and_then(|inertial| inertial.predict(&map, frame.stamp, self.config.imu_only_seconds));
        let predicted = match (&self.t_cl, self.state) {
            (_, TrackingState::Ok | TrackingState::ImuOnly) if imu_t_cw.is_some() => imu_t_cw,
            (Some(t_cl), TrackingState::Ok) => {
                motion_over(t_cl, self.t_cl_interval, frame.stamp - last.stamp)
                    .map(|t_cl| t_cl.compose(&t_lw))
            }
            _ => None,
        };
        if let Some(t_cw) = predicted {
            frame.t_cw = Some(t_cw);
            let window = self.config.motion_window;
            let mut matched = search_from_last_frame(frame, last, &map, window);
            if matched < self.config.min_motion_matches {
                frame.map_points.fill(None);
                matched = search_from_last_frame(frame, last, &map, 2.0 * window);
            }
            if matched >= self.config.min_motion_matches
                && optimize(frame, &map, &self.config.pose) >= self.config.pose.min_inliers
            {
                return true;
            }
        }
        // From the outside pose, else the IMU's when it has one.
        let t_cw = prior.or(imu_t_cw).unwrap_or(t_lw);
        if self.track_reference_keyframe(frame, &map, t_cw) {
            return true;
        }
        // The reference keyframe failed too: search its local map around the last pose with
        // wide windows.
        let seeds: Vec<KeyFrameId> = self.reference.into_iter().collect();
        if self.search_around(frame, &map, &seeds, t_cw) {
            return true;
        }
        // Lost, and nothing near the last pose: place recognition over the whole map.
        matches!(self.state, TrackingState::Lost | TrackingState::ImuOnly)
            && self.relocalise(frame, &map)
    }

    /// Searches the local map of keyframes `seeds` (and those viewing the place) with wide
    /// windows from pose `t_cw`, then optimises the pose; whether enough matches and inliers
    /// remain.
    fn search_around(&self, frame: &mut Frame, map: &Map, seeds: &[KeyFrameId], t_cw: Se3) -> bool {
        frame.map_points.fill(None);
        frame.t_cw = Some(t_cw);
        let points = self.local_map_points(map, frame, seeds);
        let projections = project(map, frame, &points);
        let matched = search_local_points(frame, &projections, map, self.config.recovery_window);
        matched >= self.config.min_motion_matches
            && optimize(frame, map, &self.config.pose) >= self.config.pose.min_inliers
    }

    /// Stage 2: matches the local map's points and optimises the pose again; counts the
    /// points' visible / found statistics. `(matches, inliers)`.
    fn track_local_map(&mut self, frame: &mut Frame) -> (usize, usize) {
        let store = Arc::clone(&self.map);
        let map = store.read();
        let seeds = keyframes_of(frame, &map);
        let points = self.local_map_points(&map, frame, &seeds);
        // The reference keyframe: the one sharing most points with the frame.
        if let Some(best) = seeds.first() {
            self.reference = Some(*best);
        }
        let projections = project(&map, frame, &points);
        search_local_points(frame, &projections, &map, self.config.local_window);
        let matches = frame.map_points.iter().flatten().count();
        let inliers = optimize(frame, &map, &self.config.pose);
        for p in &projections {
            map.mark_visible(p.point);
        }
        for (i, mp) in frame.map_points.iter().enumerate() {
            if let Some(id) = mp
                && !frame.outliers[i]
            {
                map.mark_found(*id);
            }
        }
        (matches, inliers)
    }

    /// The points of the local map around `seeds` and of the keyframes viewing the frame's
    /// place.
    fn local_map_points(&self, map: &Map, frame: &Frame, seeds: &[KeyFrameId]) -> Vec<MapPointId> {
        let mut keyframes = local_keyframes(
            map,
            seeds,
            self.config.covisible_per_keyframe,
            self.config.max_local_keyframes,
        );
        let viewing = viewing_keyframes(map, frame, &keyframes, &self.config.viewing);
        keyframes.extend(viewing);
        points_of(map, &keyframes)
    }

    /// Stage 3: ORB-SLAM2's `NeedNewKeyFrame` for stereo / RGB-D. The reference keyframe's
    /// established points are those with ORB-SLAM2's minimum of observations (3, counting one
    /// with depth twice; 2 while the map has at most two keyframes) *or* matched by a later
    /// frame. ORB-SLAM2 counts only the first; measured on the simulated 30 s sequences with
    /// local mapping, its rule gives a keyframe every 11–25 frames and an ATE of 5.6–59 mm
    /// (stereo seeds 0, 3, 7), ours one every 5–6 frames and 3.8–6.2 mm. Besides, a frame
    /// whose disparity-offset correction moved more than `RECALIBRATION_PIXELS` from the last
    /// keyframe's is a keyframe when local mapping accepts one; with an IMU not initialised
    /// yet, so is a frame `imu_keyframe_interval` after the last keyframe (ORB-SLAM3).
    fn need_keyframe(&self, frame: &Frame, inliers: usize) -> bool {
        if self.config.localization_only {
            return false;
        }
        let map = self.map.read();
        if let Some(interval) = self.config.imu_keyframe_interval
            && map.imu_state() == ImuState::NotInitialised
            && frame.stamp - self.last_keyframe_stamp >= interval
        {
            return true;
        }
        let keyframes = map.keyframe_count();
        let min_obs = if keyframes <= 2 { 2 } else { 3 };
        let reference_matches = self
            .reference
            .and_then(|r| map.keyframe(r))
            .map_or(0, |kf| {
                kf.map_points()
                    .iter()
                    .flatten()
                    .filter(|id| {
                        map.point(**id)
                            .is_some_and(|p| p.observation_weight() >= min_obs || p.found() >= 2)
                    })
                    .count()
            });
        drop(map);
        let close = self.config.close_depth_baselines * frame.baseline();
        let (mut tracked_close, mut untracked_close) = (0, 0);
        for i in 0..frame.len() {
            if let Some(z) = frame.depth[i]
                && f64::from(z) < close
            {
                if frame.map_points[i].is_some() && !frame.outliers[i] {
                    tracked_close += 1;
                } else {
                    untracked_close += 1;
                }
            }
        }
        let need_close = tracked_close < 100 && untracked_close > 70;
        // A monocular frame has no close points, and ORB-SLAM2 asks more of its tracking.
        let ratio = match (frame.is_monocular(), keyframes < 2) {
            (true, _) => 0.9,
            (false, true) => 0.4,
            (false, false) => 0.75,
        };
        let timeout =
            frame.id >= self.last_keyframe_frame + self.config.max_frames_between_keyframes;
        let weak = !frame.is_monocular()
            && ((inliers as f64) < reference_matches as f64 * 0.25 || need_close);
        let c2 =
            ((inliers as f64) < reference_matches as f64 * ratio || need_close) && inliers > 15;
        // A monocular map has no depth to make points of: tracking waits for local mapping to
        // take the keyframe it needs rather than run ahead of the points it will need.
        let idle = self.keyframes.accepts()
            || (c2
                && frame.is_monocular()
                && self.keyframes.await_accepting(MONOCULAR_KEYFRAME_WAIT));
        // A keyframe carries a changed disparity-offset correction into the map.
        let recalibrated = frame
            .disparity_offset
            .zip(self.keyframe_disparity_offset)
            .is_some_and(|(now, then)| (now - then).abs() > RECALIBRATION_PIXELS);
        ((timeout || idle || weak) && c2) || (recalibrated && idle)
    }
}

/// How long monocular tracking waits for local mapping to accept a keyframe it needs: about
/// a frame interval of the slower datasets (KITTI's 10 Hz).
const MONOCULAR_KEYFRAME_WAIT: std::time::Duration = std::time::Duration::from_millis(100);

/// How long tracking waits for local mapping to insert a monocular start.
const MONOCULAR_START_WAIT: std::time::Duration = std::time::Duration::from_secs(1);

/// Pixels around a reference keypoint searched for its match in a monocular start
/// (ORB-SLAM2's 100).
const MONOCULAR_START_WINDOW: f32 = 100.0;

/// Shortest and longest gap between frames, relative to the motion model's interval, for which
/// the model is taken as it is: a frame rate's jitter (TUM's stamps step 32–36 ms at 30 Hz).
const MOTION_GAP_RATIOS: (f64, f64) = (0.75, 1.33);

/// The longest gap, relative to the model's interval, over which constant velocity still
/// predicts (a few dropped frames). Beyond it the extrapolated pose is far enough off that its
/// wide-window matches converged to a wrong pose (0.4 m off after a 1 s gap at 20 Hz, the
/// hostile-sequence test): no prediction, the reference keyframe instead.
const MAX_MOTION_GAP_RATIO: f64 = 4.0;

/// The constant-velocity motion `T_cl` (over `interval` seconds) carried over a gap of `gap`
/// seconds: as it is at the frame rate, scaled on the manifold when frames were dropped or
/// skipped between (twice the gap, twice the motion), none over a longer gap.
fn motion_over(t_cl: &Se3, interval: f64, gap: f64) -> Option<Se3> {
    let ratio = gap / interval;
    if !ratio.is_finite() || (MOTION_GAP_RATIOS.0..=MOTION_GAP_RATIOS.1).contains(&ratio) {
        return Some(*t_cl);
    }
    (ratio <= MAX_MOTION_GAP_RATIO).then(|| Se3::exp(&(t_cl.log() * ratio.max(0.0))))
}

/// Pose optimisation of `frame` on its matches; the outliers' matches are dropped (as ORB-SLAM2
/// does after the motion-model and, for stereo, the local-map optimisation). Returns the
/// inliers.
pub(crate) fn optimize(frame: &mut Frame, map: &Map, options: &PoseOnlyOptions) -> usize {
    let mut index = Vec::new();
    let mut observations = Vec::new();
    for (i, mp) in frame.map_points.iter().enumerate() {
        let Some(point) = mp.and_then(|id| map.point(id)) else {
            continue;
        };
        let (measurement, information) = frame.measurement(i);
        index.push(i);
        observations.push(PoseObservation {
            point: *point.position(),
            measurement,
            information,
        });
    }
    let Some(initial) = frame.t_cw else { return 0 };
    let result = optimize_pose(&frame.camera, &initial, &observations, options);
    frame.t_cw = Some(result.pose);
    for (&i, &inlier) in index.iter().zip(&result.inliers) {
        if !inlier {
            frame.map_points[i] = None;
        }
        frame.outliers[i] = false;
    }
    result.num_inliers
}
