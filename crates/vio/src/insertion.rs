//! Keyframe insertion: the [`KeyFrameInserter`] takes tracking's [`KeyFrameRequest`]s, adds
//! their keyframes to the map and makes their points from depth (ORB-SLAM2's
//! `CreateNewKeyFrame`). It stands where local mapping will: run after each frame
//! ([`sequential`]), the results are those of tracking that inserted keyframes itself.

use std::sync::Arc;

use crate::map::{KeyFrameId, MapStore};
use crate::tracking::{KeyFrameQueue, KeyFrameRequest, Tracker, TrackerConfig, keyframe_channel};

/// Inserts the keyframes tracking requests.
#[derive(Debug)]
pub struct KeyFrameInserter {
    map: Arc<MapStore>,
    requests: KeyFrameQueue,
    /// Points closer than this many baselines are "close" (`TrackerConfig::close_depth_baselines`).
    close_depth_baselines: f64,
    /// `TrackerConfig::far_points`.
    far_points: bool,
}

/// A tracker and an inserter on a new map, to run one after the other: call
/// [`KeyFrameInserter::run`] after each [`Tracker::track`].
pub fn sequential(config: TrackerConfig) -> (Tracker, KeyFrameInserter) {
    let map = Arc::new(MapStore::new());
    let (sink, queue) = keyframe_channel();
    let inserter = KeyFrameInserter::new(Arc::clone(&map), queue, &config);
    (Tracker::new(config, map, sink), inserter)
}

impl KeyFrameInserter {
    /// An inserter into `map` of the requests from `requests`, making points as `config`
    /// says.
    pub fn new(map: Arc<MapStore>, requests: KeyFrameQueue, config: &TrackerConfig) -> Self {
        Self {
            map,
            requests,
            close_depth_baselines: config.close_depth_baselines,
            far_points: config.far_points,
        }
    }

    /// Inserts every waiting request (not accepting new ones meanwhile); the keyframes made.
    pub fn run(&mut self) -> Vec<KeyFrameId> {
        self.requests.set_accepting(false);
        let mut inserted = Vec::new();
        while let Some(request) = self.requests.pop() {
            inserted.extend(self.insert(&request));
        }
        self.requests.set_accepting(true);
        inserted
    }

    /// Adds the request's keyframe and its new points: for the map's first keyframe a point
    /// of every keypoint with depth; later, of the unmatched keypoints with depth, all of them
    /// with `far_points`, else the close ones and at least the 100 nearest (ORB-SLAM2's
    /// `CreateNewKeyFrame`). `None` when the frame has no pose.
    pub fn insert(&mut self, request: &KeyFrameRequest) -> Option<KeyFrameId> {
        let frame = &request.frame;
        let mut map = self.map.write();
        let kf = map.add_keyframe(frame)?;
        if request.first {
            for i in 0..frame.len() {
                if let Some(p) = frame.point_in_world(i) {
                    map.add_point(p, kf, i);
                }
            }
            return Some(kf);
        }
        let close = self.close_depth_baselines * frame.baseline();
        let mut by_depth: Vec<(f32, usize)> = frame
            .depth
            .iter()
            .enumerate()
            .filter_map(|(i, z)| z.map(|z| (z, i)))
            .collect();
        by_depth.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (rank, (z, i)) in by_depth.into_iter().enumerate() {
            if frame.map_points[i].is_none()
                && let Some(p) = frame.point_in_world(i)
            {
                map.add_point(p, kf, i);
            }
            if !self.far_points && f64::from(z) > close && rank >= 100 {
                break;
            }
        }
        Some(kf)
    }
}
