//! Stereo / RGB-D visual odometry: ORB-SLAM2's tracking thread without relocalisation by bag of
//! words. The first frame with enough depth starts the map; every later frame is predicted by
//! the constant-velocity model, matched to the previous frame's points by projection (rotation
//! consistent), pose-optimised, then matched to the local map (the keyframes that share its
//! points and their covisible neighbours) and optimised again. A keyframe decision as ORB-SLAM2's
//! (with local mapping always idle) inserts keyframes with new points from depth.
//!
//! When a frame cannot be tracked the state is `Lost`; the following frames are searched from
//! the last tracked pose with wide windows against the local map of the last keyframe (a
//! stand-in for ORB-SLAM2's relocalisation, which needs a vocabulary), and tracking resumes when
//! that succeeds.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use nalgebra::{Vector2, Vector3};
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::pose_only::{Measurement, PoseObservation, PoseOnlyOptions, optimize_pose};

use crate::frame::Frame;
use crate::map::{self, KeyFrameId, Map, MapPointId, SharedMap};
use crate::search::{Projection, in_frustum, search_from_last_frame, search_local_points};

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
    /// Inliers a frame needs after the local-map optimisation to count as tracked.
    pub min_inliers: usize,
    /// Whether a keyframe makes map points of all its keypoints with depth, not only the close
    /// ones (and at least the 100 nearest) as ORB-SLAM2's `CreateNewKeyFrame`. ORB-SLAM2's local
    /// mapping later triangulates the far keypoints between keyframes; without local mapping the
    /// far points are missing, and in a room seen across (walls beyond the close depth) the
    /// tracked points then thin out to a strip of the image and the pose drifts. On by default.
    pub far_points: bool,
    /// Keyframes at most this many frames apart (ORB-SLAM2: the frame rate).
    pub max_frames_between_keyframes: u64,
    /// Covisible neighbours taken per local keyframe.
    pub covisible_per_keyframe: usize,
    /// Largest local map, keyframes.
    pub max_local_keyframes: usize,
    /// Schedule of each pose optimisation.
    pub pose: PoseOnlyOptions,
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
            min_inliers: 30,
            far_points: true,
            max_frames_between_keyframes: 20,
            covisible_per_keyframe: 10,
            max_local_keyframes: 80,
            pose: PoseOnlyOptions::default(),
        }
    }
}

/// What happened to one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingResult {
    /// The state after the frame.
    pub state: TrackingState,
    /// `T_cw` of the frame when tracked (or the first frame's).
    pub pose: Option<Se3>,
    /// Map points matched after the local-map search.
    pub matches: usize,
    /// Of those, inliers of the final pose optimisation.
    pub inliers: usize,
    /// The keyframe made from this frame, if one was.
    pub keyframe: Option<KeyFrameId>,
}

/// The tracker: owns the previous frame and motion model, shares the map.
#[derive(Debug)]
pub struct Tracker {
    config: TrackerConfig,
    map: SharedMap,
    state: TrackingState,
    last: Option<Frame>,
    /// `T_cw(k) · T_cw(k−1)⁻¹` of the last two tracked frames.
    velocity: Option<Se3>,
    reference: Option<KeyFrameId>,
    last_keyframe_frame: u64,
    initial_pose: Se3,
}

impl Tracker {
    /// A tracker on a new empty map; the first frame gets pose `T_cw` = identity.
    pub fn new(config: TrackerConfig) -> Self {
        Self::with_map(config, SharedMap::default())
    }

    /// A tracker that builds into `map` (shared with other threads).
    pub fn with_map(config: TrackerConfig, map: SharedMap) -> Self {
        Self {
            config,
            map,
            state: TrackingState::NotInitialized,
            last: None,
            velocity: None,
            reference: None,
            last_keyframe_frame: 0,
            initial_pose: Se3::identity(),
        }
    }

    /// Sets the pose `T_cw` given to the first frame (e.g. from ground truth, to compare).
    pub fn set_initial_pose(&mut self, t_cw: Se3) {
        self.initial_pose = t_cw;
    }

    /// The map.
    pub fn map(&self) -> &SharedMap {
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

    /// Tracks one frame.
    pub fn track(&mut self, mut frame: Frame) -> TrackingResult {
        if self.state == TrackingState::NotInitialized {
            return self.initialize(frame);
        }
        let tracked = self.track_frame(&mut frame);
        let mut result = TrackingResult {
            state: TrackingState::Lost,
            pose: None,
            matches: 0,
            inliers: 0,
            keyframe: None,
        };
        if let Some((matches, inliers)) = tracked {
            result.matches = matches;
            result.inliers = inliers;
            result.state = TrackingState::Ok;
            result.pose = frame.pose;
            let last = self.last.as_ref().and_then(|l| l.pose);
            // After a lost stretch the last tracked frame is older: no velocity from it.
            self.velocity = match (frame.pose, last, self.state) {
                (Some(pose), Some(last), TrackingState::Ok) => Some(pose.compose(&last.inverse())),
                _ => None,
            };
            if self.need_keyframe(&frame, inliers) {
                result.keyframe = self.create_keyframe(&mut frame);
            }
        } else {
            self.velocity = None;
            // Keep the last tracked frame as the anchor of the recovery search.
            self.state = TrackingState::Lost;
            return result;
        }
        self.state = result.state;
        self.last = Some(frame);
        result
    }

    /// Starts the map from the first frame with enough keypoints and depth.
    fn initialize(&mut self, mut frame: Frame) -> TrackingResult {
        let not_yet = TrackingResult {
            state: TrackingState::NotInitialized,
            pose: None,
            matches: 0,
            inliers: 0,
            keyframe: None,
        };
        if frame.len() < self.config.min_init_keypoints
            || frame.stereo_count() < self.config.min_init_depths
        {
            return not_yet;
        }
        frame.pose = Some(self.initial_pose);
        let mut map = map::write(&self.map);
        let Some(kf) = map.add_keyframe(&frame) else {
            return not_yet;
        };
        let mut created = 0;
        for i in 0..frame.len() {
            if let Some(p) = frame.point_in_world(i)
                && let Some(mp) = map.add_point(p, kf, i)
            {
                frame.map_points[i] = Some(mp);
                created += 1;
            }
        }
        drop(map);
        self.reference = Some(kf);
        self.last_keyframe_frame = frame.id;
        self.state = TrackingState::Ok;
        let pose = frame.pose;
        self.last = Some(frame);
        TrackingResult {
            state: TrackingState::Ok,
            pose,
            matches: created,
            inliers: created,
            keyframe: Some(kf),
        }
    }

    /// Motion model (or recovery) then local map; `(matches, inliers)` when tracked.
    fn track_frame(&mut self, frame: &mut Frame) -> Option<(usize, usize)> {
        let shared = std::sync::Arc::clone(&self.map);
        let map = map::read(&shared);
        let last = self.last.as_ref()?;
        let last_pose = last.pose?;
        let lost = self.state == TrackingState::Lost;
        frame.pose = Some(match (&self.velocity, lost) {
            (Some(v), false) => v.compose(&last_pose),
            _ => last_pose,
        });
        let mut matched = 0;
        if !lost {
            matched = search_from_last_frame(frame, last, &map, self.config.motion_window);
            if matched < self.config.min_motion_matches {
                frame.map_points.fill(None);
                matched =
                    search_from_last_frame(frame, last, &map, 2.0 * self.config.motion_window);
            }
        }
        if matched < self.config.min_motion_matches {
            // The motion model failed (or tracking was lost): search the last keyframe's local
            // map around the last pose with wide windows.
            frame.map_points.fill(None);
            frame.pose = Some(last_pose);
            let local = self.local_points(&map, &self.reference.into_iter().collect::<Vec<_>>());
            let projections = self.project(&map, frame, &local);
            matched = search_local_points(frame, &projections, &map, self.config.recovery_window);
        }
        if matched < self.config.min_motion_matches {
            return None;
        }
        let inliers = self.optimize(frame, &map);
        if inliers < self.config.pose.min_inliers {
            return None;
        }
        // Track the local map.
        let seeds = self.keyframes_of(frame, &map);
        let local_points = self.local_points(&map, &seeds);
        // The reference keyframe: the one sharing most points with the frame.
        if let Some(best) = seeds.first() {
            self.reference = Some(*best);
        }
        let projections = self.project(&map, frame, &local_points);
        search_local_points(frame, &projections, &map, self.config.local_window);
        let matches = frame.map_points.iter().flatten().count();
        let inliers = self.optimize(frame, &map);
        drop(map);
        // Visible/found statistics of the points (for future culling by local mapping).
        let mut map = map::write(&shared);
        for p in &projections {
            if let Some(mp) = map.point_mut(p.point) {
                mp.visible += 1;
            }
        }
        for (i, mp) in frame.map_points.iter().enumerate() {
            if let Some(id) = mp
                && !frame.outliers[i]
                && let Some(point) = map.point_mut(*id)
            {
                point.found += 1;
            }
        }
        (inliers >= self.config.min_inliers).then_some((matches, inliers))
    }

    /// Pose optimisation of `frame` on its matches; the outliers' matches are dropped (as
    /// ORB-SLAM2 does after the motion-model and, for stereo, the local-map optimisation).
    /// Returns the inliers.
    fn optimize(&self, frame: &mut Frame, map: &Map) -> usize {
        let mut index = Vec::new();
        let mut observations = Vec::new();
        for (i, mp) in frame.map_points.iter().enumerate() {
            let Some(point) = mp.and_then(|id| map.point(id)) else {
                continue;
            };
            let k = &frame.keypoints[i];
            let measurement = match frame.u_right[i] {
                Some(ur) => {
                    Measurement::Stereo(Vector3::new(f64::from(k.x), f64::from(k.y), f64::from(ur)))
                }
                None => Measurement::Mono(Vector2::new(f64::from(k.x), f64::from(k.y))),
            };
            let s = f64::from(frame.scale_factors[k.octave as usize]);
            index.push(i);
            observations.push(PoseObservation {
                point: point.position,
                measurement,
                information: 1.0 / (s * s),
            });
        }
        let Some(initial) = frame.pose else { return 0 };
        let result = optimize_pose(&frame.camera, &initial, &observations, &self.config.pose);
        frame.pose = Some(result.pose);
        for (&i, &inlier) in index.iter().zip(&result.inliers) {
            if !inlier {
                frame.map_points[i] = None;
            }
            frame.outliers[i] = false;
        }
        result.num_inliers
    }

    /// Keyframes observing the frame's matched points, most shared points first.
    fn keyframes_of(&self, frame: &Frame, map: &Map) -> Vec<KeyFrameId> {
        let mut votes: BTreeMap<KeyFrameId, usize> = BTreeMap::new();
        for id in frame.map_points.iter().flatten() {
            if let Some(p) = map.point(*id) {
                for kf in p.observations.keys() {
                    *votes.entry(*kf).or_default() += 1;
                }
            }
        }
        let mut v: Vec<(usize, KeyFrameId)> = votes.into_iter().map(|(k, n)| (n, k)).collect();
        v.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        v.into_iter().map(|(_, k)| k).collect()
    }

    /// The points of the local keyframes: the seeds, their best covisible neighbours, parents
    /// and children, at most `max_local_keyframes`.
    fn local_points(&self, map: &Map, seeds: &[KeyFrameId]) -> Vec<MapPointId> {
        let max = self.config.max_local_keyframes;
        let mut chosen: BTreeSet<KeyFrameId> = BTreeSet::new();
        let mut order = Vec::new();
        let mut push = |k: KeyFrameId, order: &mut Vec<KeyFrameId>| {
            if order.len() < max && chosen.insert(k) {
                order.push(k);
            }
        };
        for &k in seeds {
            push(k, &mut order);
        }
        let first: Vec<KeyFrameId> = order.clone();
        for k in first {
            let Some(kf) = map.keyframe(k) else { continue };
            for n in kf.best_covisible(self.config.covisible_per_keyframe) {
                push(n, &mut order);
            }
            for c in &kf.children {
                push(*c, &mut order);
            }
            if let Some(p) = kf.parent {
                push(p, &mut order);
            }
        }
        let mut seen = HashSet::new();
        let mut points = Vec::new();
        for k in &order {
            if let Some(kf) = map.keyframe(*k) {
                for mp in kf.map_points.iter().flatten() {
                    if seen.insert(*mp) {
                        points.push(*mp);
                    }
                }
            }
        }
        points
    }

    /// Projections of the local points not yet matched in the frame.
    fn project(&self, map: &Map, frame: &Frame, points: &[MapPointId]) -> Vec<Projection> {
        let Some(pose) = frame.pose else {
            return Vec::new();
        };
        let matched: HashSet<MapPointId> = frame.map_points.iter().flatten().copied().collect();
        points
            .iter()
            .filter(|id| !matched.contains(id))
            .filter_map(|id| in_frustum(frame, &pose, map.point(*id)?))
            .collect()
    }

    /// ORB-SLAM2's `NeedNewKeyFrame` for stereo / RGB-D with local mapping idle. The reference
    /// keyframe's established points are those with ORB-SLAM2's minimum of observations or
    /// matched by a later frame: without local mapping (which fuses a new keyframe's points into
    /// its neighbours at once) a point made by the latest keyframe would have one observation
    /// until the next keyframe, the reference count would hold only the points it re-observed,
    /// and the frame could track its new points until they covered a thin strip of the image
    /// before a keyframe came.
    fn need_keyframe(&self, frame: &Frame, inliers: usize) -> bool {
        let map = map::read(&self.map);
        let keyframes = map.keyframe_count();
        let min_obs = if keyframes <= 2 { 2 } else { 3 };
        let reference_matches = self
            .reference
            .and_then(|r| map.keyframe(r))
            .map_or(0, |kf| {
                kf.map_points
                    .iter()
                    .flatten()
                    .filter(|id| {
                        map.point(**id)
                            .is_some_and(|p| p.n_obs >= min_obs || p.found >= 2)
                    })
                    .count()
            });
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
        let ratio = if keyframes < 2 { 0.4 } else { 0.75 };
        let timeout =
            frame.id >= self.last_keyframe_frame + self.config.max_frames_between_keyframes;
        let weak = (inliers as f64) < reference_matches as f64 * 0.25 || need_close;
        let idle = true; // no local mapping thread yet: it is always ready for a keyframe
        let c2 =
            ((inliers as f64) < reference_matches as f64 * ratio || need_close) && inliers > 15;
        (timeout || idle || weak) && c2
    }

    /// Inserts the frame as a keyframe and creates map points from its depths: all of them with
    /// `far_points`, else the close ones and at least the 100 nearest (ORB-SLAM2's
    /// `CreateNewKeyFrame`).
    fn create_keyframe(&mut self, frame: &mut Frame) -> Option<KeyFrameId> {
        let mut map = map::write(&self.map);
        let kf = map.add_keyframe(frame)?;
        let close = self.config.close_depth_baselines * frame.baseline();
        let mut by_depth: Vec<(f32, usize)> = frame
            .depth
            .iter()
            .enumerate()
            .filter_map(|(i, z)| z.map(|z| (z, i)))
            .collect();
        by_depth.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut points = 0;
        for (z, i) in by_depth {
            if frame.map_points[i].is_none() {
                if let Some(p) = frame.point_in_world(i)
                    && let Some(mp) = map.add_point(p, kf, i)
                {
                    frame.map_points[i] = Some(mp);
                }
            } else if let Some(id) = frame.map_points[i] {
                map.update_normal_and_depth(id);
            }
            points += 1;
            if !self.config.far_points && f64::from(z) > close && points > 100 {
                break;
            }
        }
        map.update_connections(kf);
        drop(map);
        self.reference = Some(kf);
        self.last_keyframe_frame = frame.id;
        Some(kf)
    }
}
