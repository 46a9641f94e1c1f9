//! The map: an arena of keyframes and map points addressed by ids (no reference cycles, no
//! `Rc`), with ORB-SLAM2's bookkeeping: observations in both directions, each point's medoid
//! descriptor, mean viewing direction and scale-invariance distances, and the covisibility
//! graph (weighted edges between keyframes sharing points, a spanning tree of parents) that
//! local mapping and loop closing will walk. Threads share it as a [`SharedMap`].

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, RwLock, RwLockReadGuard, RwLockWriteGuard};

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, KeyPoint, hamming};

use crate::frame::Frame;

/// Id of a keyframe (never reused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KeyFrameId(pub u64);

/// Id of a map point (never reused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MapPointId(pub u64);

/// Shared points that make a covisibility edge (ORB-SLAM2's threshold).
pub const COVISIBILITY_THRESHOLD: usize = 15;

/// A keyframe: a frame kept in the map.
#[derive(Debug, Clone)]
pub struct KeyFrame {
    /// Its id.
    pub id: KeyFrameId,
    /// The id of the frame it was made from.
    pub frame_id: u64,
    /// Timestamp, seconds.
    pub stamp: f64,
    /// `T_cw`.
    pub pose: Se3,
    /// The camera.
    pub camera: StereoPinhole,
    /// Undistorted keypoints.
    pub keypoints: Vec<KeyPoint>,
    /// Their descriptors.
    pub descriptors: Vec<Descriptor>,
    /// Right-image columns.
    pub u_right: Vec<Option<f32>>,
    /// Depths.
    pub depth: Vec<Option<f32>>,
    /// Scale of each pyramid level.
    pub scale_factors: Vec<f32>,
    /// The map point of each keypoint.
    pub map_points: Vec<Option<MapPointId>>,
    /// Covisibility weights: keyframe → number of shared points (≥ the threshold, or the best).
    pub covisibility: BTreeMap<KeyFrameId, usize>,
    /// Spanning-tree parent (the most covisible keyframe when first connected).
    pub parent: Option<KeyFrameId>,
    /// Spanning-tree children.
    pub children: BTreeSet<KeyFrameId>,
    /// Loop-closure edges (filled by loop closing).
    pub loop_edges: BTreeSet<KeyFrameId>,
}

impl KeyFrame {
    /// Camera centre in the world.
    pub fn centre(&self) -> Vector3<f64> {
        self.pose.inverse_act(&Vector3::zeros())
    }

    /// The covisible keyframes, most shared points first (ties by id), at most `n`.
    pub fn best_covisible(&self, n: usize) -> Vec<KeyFrameId> {
        let mut v: Vec<(usize, KeyFrameId)> =
            self.covisibility.iter().map(|(k, w)| (*w, *k)).collect();
        v.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        v.into_iter().take(n).map(|(_, k)| k).collect()
    }
}

/// A 3D point with the keyframes that observe it.
#[derive(Debug, Clone)]
pub struct MapPoint {
    /// Its id.
    pub id: MapPointId,
    /// Position in the world.
    pub position: Vector3<f64>,
    /// Observing keyframe → keypoint index.
    pub observations: BTreeMap<KeyFrameId, usize>,
    /// Observations counted as ORB-SLAM2 does: 2 for one with depth (stereo / RGB-D), 1 for a
    /// monocular one; the keyframe decision compares it with its minimum.
    pub n_obs: usize,
    /// The observation's descriptor with the least median distance to the others.
    pub descriptor: Descriptor,
    /// Mean unit vector from the observing camera centres to the point.
    pub normal: Vector3<f64>,
    /// Closest distance at which the point keeps its scale (`max_distance / scale^(levels−1)`).
    pub min_distance: f64,
    /// Farthest distance (distance in the reference keyframe times its level's scale).
    pub max_distance: f64,
    /// The keyframe that created it.
    pub reference: KeyFrameId,
    /// Frames in whose view it was predicted to be.
    pub visible: u32,
    /// Frames that matched it.
    pub found: u32,
}

impl MapPoint {
    /// The pyramid level at which a camera `distance` away should see the point.
    pub fn predict_level(&self, distance: f64, scale_factors: &[f32]) -> u32 {
        let levels = scale_factors.len().max(1);
        let log_scale = scale_factors
            .get(1)
            .map_or(1.2f64.ln(), |s| f64::from(*s).ln());
        let ratio = self.max_distance / distance.max(f64::MIN_POSITIVE);
        let level = (ratio.ln() / log_scale).ceil();
        level.clamp(0.0, (levels - 1) as f64) as u32
    }
}

/// The arena.
#[derive(Debug, Clone, Default)]
pub struct Map {
    keyframes: BTreeMap<KeyFrameId, KeyFrame>,
    points: BTreeMap<MapPointId, MapPoint>,
    next_keyframe: u64,
    next_point: u64,
}

/// ORB-SLAM2's weight of an observation: 2 with a right-image column, else 1.
fn observation_weight(kf: &KeyFrame, index: usize) -> usize {
    if kf.u_right.get(index).is_some_and(Option::is_some) {
        2
    } else {
        1
    }
}

/// The map shared between threads (tracking writes it now; local mapping and loop closing will).
pub type SharedMap = Arc<RwLock<Map>>;

/// Read access to a shared map (a panicked writer leaves the data usable: it is plain data).
pub fn read(map: &SharedMap) -> RwLockReadGuard<'_, Map> {
    map.read()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Write access to a shared map.
pub fn write(map: &SharedMap) -> RwLockWriteGuard<'_, Map> {
    map.write()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Map {
    /// An empty map.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of keyframes.
    pub fn keyframe_count(&self) -> usize {
        self.keyframes.len()
    }

    /// Number of map points.
    pub fn point_count(&self) -> usize {
        self.points.len()
    }

    /// A keyframe.
    pub fn keyframe(&self, id: KeyFrameId) -> Option<&KeyFrame> {
        self.keyframes.get(&id)
    }

    /// A map point.
    pub fn point(&self, id: MapPointId) -> Option<&MapPoint> {
        self.points.get(&id)
    }

    /// A map point, mutably (e.g. for its `visible` / `found` counters).
    pub fn point_mut(&mut self, id: MapPointId) -> Option<&mut MapPoint> {
        self.points.get_mut(&id)
    }

    /// All keyframes in id order.
    pub fn keyframes(&self) -> impl Iterator<Item = &KeyFrame> {
        self.keyframes.values()
    }

    /// All map points in id order.
    pub fn points(&self) -> impl Iterator<Item = &MapPoint> {
        self.points.values()
    }

    /// Adds a keyframe made from a tracked `frame` (its pose must be set); the frame's map
    /// points become observations of the keyframe. `None` without a pose.
    pub fn add_keyframe(&mut self, frame: &Frame) -> Option<KeyFrameId> {
        let pose = frame.pose?;
        let id = KeyFrameId(self.next_keyframe);
        self.next_keyframe += 1;
        let kf = KeyFrame {
            id,
            frame_id: frame.id,
            stamp: frame.stamp,
            pose,
            camera: frame.camera,
            keypoints: frame.keypoints.clone(),
            descriptors: frame.descriptors.clone(),
            u_right: frame.u_right.clone(),
            depth: frame.depth.clone(),
            scale_factors: frame.scale_factors.clone(),
            map_points: vec![None; frame.len()],
            covisibility: BTreeMap::new(),
            parent: None,
            children: BTreeSet::new(),
            loop_edges: BTreeSet::new(),
        };
        self.keyframes.insert(id, kf);
        for (i, mp) in frame.map_points.iter().enumerate() {
            if let Some(mp) = mp
                && !frame.outliers[i]
                && self.add_observation(*mp, id, i)
            {
                self.update_normal_and_depth(*mp);
            }
        }
        Some(id)
    }

    /// Creates a map point at `position` observed by keypoint `index` of keyframe `reference`,
    /// with its descriptor, normal and distances. `None` if the keyframe or keypoint is missing.
    pub fn add_point(
        &mut self,
        position: Vector3<f64>,
        reference: KeyFrameId,
        index: usize,
    ) -> Option<MapPointId> {
        let kf = self.keyframes.get(&reference)?;
        let descriptor = *kf.descriptors.get(index)?;
        let id = MapPointId(self.next_point);
        self.next_point += 1;
        self.points.insert(
            id,
            MapPoint {
                id,
                position,
                observations: BTreeMap::new(),
                n_obs: 0,
                descriptor,
                normal: Vector3::zeros(),
                min_distance: 0.0,
                max_distance: 0.0,
                reference,
                visible: 1,
                found: 1,
            },
        );
        self.add_observation(id, reference, index);
        self.update_normal_and_depth(id);
        Some(id)
    }

    /// Records that keypoint `index` of keyframe `kf` sees point `mp` (both directions), and
    /// refreshes the point's descriptor. Returns whether both exist.
    pub fn add_observation(&mut self, mp: MapPointId, kf: KeyFrameId, index: usize) -> bool {
        let (Some(point), Some(frame)) = (self.points.get_mut(&mp), self.keyframes.get_mut(&kf))
        else {
            return false;
        };
        let Some(slot) = frame.map_points.get_mut(index) else {
            return false;
        };
        *slot = Some(mp);
        if point.observations.insert(kf, index).is_none() {
            point.n_obs += observation_weight(frame, index);
        }
        self.compute_distinctive_descriptor(mp);
        true
    }

    /// Removes the observation of `mp` by `kf`; a point left without observations is erased.
    pub fn erase_observation(&mut self, mp: MapPointId, kf: KeyFrameId) {
        let Some(point) = self.points.get_mut(&mp) else {
            return;
        };
        if let Some(index) = point.observations.remove(&kf)
            && let Some(frame) = self.keyframes.get_mut(&kf)
        {
            point.n_obs = point.n_obs.saturating_sub(observation_weight(frame, index));
            frame.map_points[index] = None;
        }
        if point.observations.is_empty() {
            self.points.remove(&mp);
        } else {
            self.compute_distinctive_descriptor(mp);
            self.update_normal_and_depth(mp);
        }
    }

    /// Erases a point and all its observations.
    pub fn erase_point(&mut self, mp: MapPointId) {
        if let Some(point) = self.points.remove(&mp) {
            for (kf, index) in point.observations {
                if let Some(frame) = self.keyframes.get_mut(&kf) {
                    frame.map_points[index] = None;
                }
            }
        }
    }

    /// Sets the point's descriptor to the medoid of its observations' descriptors (the one with
    /// the least median Hamming distance to the others), as ORB-SLAM2.
    pub fn compute_distinctive_descriptor(&mut self, mp: MapPointId) {
        let Some(point) = self.points.get(&mp) else {
            return;
        };
        let descriptors: Vec<&Descriptor> = point
            .observations
            .iter()
            .filter_map(|(kf, i)| self.keyframes.get(kf)?.descriptors.get(*i))
            .collect();
        if descriptors.is_empty() {
            return;
        }
        let n = descriptors.len();
        let mut best = (u32::MAX, 0);
        for i in 0..n {
            let mut d: Vec<u32> = (0..n)
                .map(|j| hamming(descriptors[i], descriptors[j]))
                .collect();
            d.sort_unstable();
            let median = d[(n - 1) / 2];
            if median < best.0 {
                best = (median, i);
            }
        }
        let descriptor = *descriptors[best.1];
        if let Some(p) = self.points.get_mut(&mp) {
            p.descriptor = descriptor;
        }
    }

    /// Recomputes the point's mean viewing direction and its scale-invariance distances from
    /// the reference keyframe (as ORB-SLAM2's `UpdateNormalAndDepth`).
    pub fn update_normal_and_depth(&mut self, mp: MapPointId) {
        let Some(point) = self.points.get(&mp) else {
            return;
        };
        let mut normal = Vector3::zeros();
        for kf in point.observations.keys() {
            if let Some(k) = self.keyframes.get(kf) {
                let v = point.position - k.centre();
                if v.norm() > 0.0 {
                    normal += v.normalize();
                }
            }
        }
        let reference = point
            .observations
            .get(&point.reference)
            .map(|i| (point.reference, *i))
            .or_else(|| point.observations.iter().next().map(|(k, i)| (*k, *i)));
        let Some((kf, index)) = reference else {
            return;
        };
        let Some(k) = self.keyframes.get(&kf) else {
            return;
        };
        let distance = (point.position - k.centre()).norm();
        let level = k.keypoints[index].octave as usize;
        let scale = |l: usize| f64::from(k.scale_factors.get(l).copied().unwrap_or(1.0));
        let max_distance = distance * scale(level);
        let min_distance = max_distance / scale(k.scale_factors.len().saturating_sub(1));
        if let Some(p) = self.points.get_mut(&mp) {
            p.normal = if normal.norm() > 0.0 {
                normal.normalize()
            } else {
                normal
            };
            p.max_distance = max_distance;
            p.min_distance = min_distance;
        }
    }

    /// Recomputes the covisibility edges of `kf` (and the reverse edges of its neighbours) from
    /// the points they share: edges of at least [`COVISIBILITY_THRESHOLD`] shared points, or the
    /// single best neighbour when none reaches it. The first time, the best neighbour becomes the
    /// spanning-tree parent.
    pub fn update_connections(&mut self, kf: KeyFrameId) {
        let Some(frame) = self.keyframes.get(&kf) else {
            return;
        };
        let mut counts: BTreeMap<KeyFrameId, usize> = BTreeMap::new();
        for mp in frame.map_points.iter().flatten() {
            if let Some(p) = self.points.get(mp) {
                for other in p.observations.keys().filter(|o| **o != kf) {
                    *counts.entry(*other).or_default() += 1;
                }
            }
        }
        if counts.is_empty() {
            return;
        }
        let best = counts
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            .map(|(k, w)| (*k, *w));
        let mut edges: BTreeMap<KeyFrameId, usize> = counts
            .into_iter()
            .filter(|(_, w)| *w >= COVISIBILITY_THRESHOLD)
            .collect();
        if edges.is_empty()
            && let Some((k, w)) = best
        {
            edges.insert(k, w);
        }
        for (other, w) in &edges {
            if let Some(o) = self.keyframes.get_mut(other) {
                o.covisibility.insert(kf, *w);
            }
        }
        let first_time = self.keyframes.get(&kf).is_some_and(|f| f.parent.is_none());
        if let Some(frame) = self.keyframes.get_mut(&kf) {
            frame.covisibility = edges;
        }
        if first_time
            && let Some((parent, _)) = best
            && parent != kf
        {
            if let Some(frame) = self.keyframes.get_mut(&kf) {
                frame.parent = Some(parent);
            }
            if let Some(p) = self.keyframes.get_mut(&parent) {
                p.children.insert(kf);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(n: usize, x: f64) -> Frame {
        let kps: Vec<KeyPoint> = (0..n)
            .map(|i| KeyPoint {
                x: 10.0 + i as f32,
                y: 20.0,
                size: 31.0,
                angle: 0.0,
                response: 1.0,
                octave: (i % 3) as u32,
            })
            .collect();
        Frame {
            id: 0,
            stamp: 0.0,
            camera: StereoPinhole {
                fx: 400.0,
                fy: 400.0,
                cx: 320.0,
                cy: 240.0,
                bf: 40.0,
            },
            descriptors: (0..n).map(|i| [i as u8; 32]).collect(),
            u_right: vec![None; n],
            depth: vec![None; n],
            grid: slam_orb::FeatureGrid::new(&kps, (0.0, 640.0), (0.0, 480.0), 64, 48),
            keypoints: kps,
            bounds: [0.0, 640.0, 0.0, 480.0],
            scale_factors: (0..8).map(|l| 1.2f32.powi(l)).collect(),
            pose: Some(Se3::from_translation(Vector3::new(-x, 0.0, 0.0))),
            map_points: vec![None; n],
            outliers: vec![false; n],
        }
    }

    #[test]
    fn observations_covisibility_and_medoid() {
        let mut map = Map::new();
        let a = map.add_keyframe(&frame(40, 0.0)).unwrap();
        let points: Vec<MapPointId> = (0..40)
            .map(|i| {
                map.add_point(Vector3::new(i as f64 * 0.1, 0.0, 3.0), a, i)
                    .unwrap()
            })
            .collect();
        // Keyframe b sees the first 20 points, c the first 10 only.
        let mut fb = frame(40, 0.5);
        for (i, p) in points.iter().take(20).enumerate() {
            fb.map_points[i] = Some(*p);
        }
        let b = map.add_keyframe(&fb).unwrap();
        let mut fc = frame(40, 1.0);
        for (i, p) in points.iter().take(10).enumerate() {
            fc.map_points[i] = Some(*p);
        }
        let c = map.add_keyframe(&fc).unwrap();
        map.update_connections(b);
        map.update_connections(c);
        let kb = map.keyframe(b).unwrap();
        assert_eq!(kb.covisibility.get(&a), Some(&20));
        assert_eq!(kb.parent, Some(a));
        // c shares 10 with a and b: below the threshold, so only the best edge (a, lower id).
        let kc = map.keyframe(c).unwrap();
        assert_eq!(kc.covisibility.len(), 1);
        assert_eq!(kc.parent, Some(a));
        assert!(map.keyframe(a).unwrap().children.contains(&b));
        assert_eq!(map.keyframe(a).unwrap().best_covisible(1), vec![b]);
        let p0 = map.point(points[0]).unwrap();
        assert_eq!(p0.observations.len(), 3);
        assert_eq!(p0.n_obs, 3); // monocular observations weigh 1
        // The normal points from the centres (x = 0, 0.5, 1) towards (0, 0, 3).
        assert!(p0.normal.z > 0.9 && p0.normal.x < 0.0);
        assert!(p0.max_distance > p0.min_distance && p0.min_distance > 0.0);
        // Erasing observations keeps both sides consistent; the last one erases the point.
        map.erase_observation(points[0], c);
        assert_eq!(map.keyframe(c).unwrap().map_points[0], None);
        map.erase_observation(points[0], b);
        map.erase_observation(points[0], a);
        assert!(map.point(points[0]).is_none());
        map.erase_point(points[1]);
        assert_eq!(map.keyframe(b).unwrap().map_points[1], None);
        assert_eq!(map.point_count(), 38);
    }

    #[test]
    fn medoid_is_the_central_descriptor() {
        let mut map = Map::new();
        // Two equal descriptors next to a third one bit away and a far one: the medoid is the
        // pair's.
        let mut descs = [[0u8; 32]; 4];
        descs[1][0] = 0b1;
        descs[2][0] = 0b1;
        descs[3] = [0xF0; 32];
        let mut ids = Vec::new();
        for (k, d) in descs.iter().enumerate() {
            let mut f = frame(1, k as f64);
            f.descriptors[0] = *d;
            ids.push(map.add_keyframe(&f).unwrap());
        }
        let p = map
            .add_point(Vector3::new(0.0, 0.0, 2.0), ids[0], 0)
            .unwrap();
        for id in &ids[1..] {
            map.add_observation(p, *id, 0);
        }
        assert_eq!(map.point(p).unwrap().descriptor, descs[1]);
        assert!(!map.add_observation(p, KeyFrameId(99), 0));
        assert!(map.add_point(Vector3::zeros(), KeyFrameId(99), 0).is_none());
    }

    #[test]
    fn shared_map_is_usable_from_threads() {
        let map: SharedMap = Arc::new(RwLock::new(Map::new()));
        let m2 = Arc::clone(&map);
        std::thread::spawn(move || {
            write(&m2).add_keyframe(&frame(3, 0.0));
        })
        .join()
        .unwrap();
        assert_eq!(read(&map).keyframe_count(), 1);
    }
}
