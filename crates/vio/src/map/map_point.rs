//! `MapPoint`: a 3D point with the keyframes that observe it, and what search by projection
//! needs of it: the medoid descriptor of its observations, its mean viewing direction and the
//! distances within which its scale holds. Read through its accessors; the
//! [`Map`](super::Map) keeps these in step with the observations.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU32, Ordering};

use nalgebra::Vector3;
use slam_orb::{Descriptor, hamming};

use super::ids::{KeyFrameId, MapPointId};
use super::keyframe::KeyFrame;

/// A 3D point with the keyframes that observe it.
#[derive(Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MapPoint {
    id: MapPointId,
    position: Vector3<f64>,
    observations: BTreeMap<KeyFrameId, usize>,
    observation_weight: usize,
    descriptor: Descriptor,
    normal: Vector3<f64>,
    min_distance: f64,
    max_distance: f64,
    reference: KeyFrameId,
    // Tracking counts these under a read guard of the map (ORB-SLAM2 guards them by the point's
    // own mutex): statistics of tracking, not a change of the map.
    visible: AtomicU32,
    found: AtomicU32,
}

impl Clone for MapPoint {
    fn clone(&self) -> Self {
        Self {
            observations: self.observations.clone(),
            visible: AtomicU32::new(self.visible()),
            found: AtomicU32::new(self.found()),
            ..*self
        }
    }
}

impl MapPoint {
    /// A point at `position` made by keyframe `reference`, with the descriptor of the keypoint
    /// that made it and no observations yet (the map adds the first one at once).
    pub(super) fn new(
        id: MapPointId,
        position: Vector3<f64>,
        reference: KeyFrameId,
        descriptor: Descriptor,
    ) -> Self {
        Self {
            id,
            position,
            observations: BTreeMap::new(),
            observation_weight: 0,
            descriptor,
            normal: Vector3::zeros(),
            min_distance: 0.0,
            max_distance: 0.0,
            reference,
            visible: AtomicU32::new(1),
            found: AtomicU32::new(1),
        }
    }

    /// Its id.
    pub fn id(&self) -> MapPointId {
        self.id
    }

    /// Position in the world.
    pub fn position(&self) -> &Vector3<f64> {
        &self.position
    }

    /// Observing keyframe → keypoint index.
    pub fn observations(&self) -> &BTreeMap<KeyFrameId, usize> {
        &self.observations
    }

    /// Observations counted as ORB-SLAM2 does (`nObs`): 2 for one with depth (stereo / RGB-D),
    /// 1 for a monocular one.
    pub fn observation_weight(&self) -> usize {
        self.observation_weight
    }

    /// The observation's descriptor with the least median distance to the others.
    pub fn descriptor(&self) -> &Descriptor {
        &self.descriptor
    }

    /// Mean unit vector from the observing camera centres to the point.
    pub fn normal(&self) -> &Vector3<f64> {
        &self.normal
    }

    /// Closest distance at which the point keeps its scale (`max_distance / scale^(levels−1)`).
    pub fn min_distance(&self) -> f64 {
        self.min_distance
    }

    /// Farthest distance (distance in the reference keyframe times its level's scale).
    pub fn max_distance(&self) -> f64 {
        self.max_distance
    }

    /// The keyframe that created it.
    pub fn reference(&self) -> KeyFrameId {
        self.reference
    }

    /// Frames in whose view it was predicted to be.
    pub fn visible(&self) -> u32 {
        self.visible.load(Ordering::Relaxed)
    }

    /// Frames that matched it.
    pub fn found(&self) -> u32 {
        self.found.load(Ordering::Relaxed)
    }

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

    /// Adds `n` to the frames that predicted it in view.
    pub(super) fn add_visible(&self, n: u32) {
        self.visible.fetch_add(n, Ordering::Relaxed);
    }

    /// Adds `n` to the frames that matched it.
    pub(super) fn add_found(&self, n: u32) {
        self.found.fetch_add(n, Ordering::Relaxed);
    }

    /// Records the observation by keypoint `index` of `kf` (weighing `weight`); `false` if `kf`
    /// already observes the point.
    pub(super) fn attach(&mut self, kf: KeyFrameId, index: usize, weight: usize) -> bool {
        if self.observations.contains_key(&kf) {
            return false;
        }
        self.observations.insert(kf, index);
        self.observation_weight += weight;
        true
    }

    /// Forgets the observation by `kf`, returning its keypoint index.
    pub(super) fn detach(
        &mut self,
        kf: KeyFrameId,
        weight: impl Fn(usize) -> usize,
    ) -> Option<usize> {
        let index = self.observations.remove(&kf)?;
        self.observation_weight = self.observation_weight.saturating_sub(weight(index));
        Some(index)
    }

    /// One of its observations lost its depth (weight 2 to 1).
    pub(super) fn lose_depth(&mut self) {
        self.observation_weight = self.observation_weight.saturating_sub(1);
    }

    /// Moves the point and recomputes its viewing direction and distances.
    pub(super) fn set_position(
        &mut self,
        position: Vector3<f64>,
        keyframes: &BTreeMap<KeyFrameId, KeyFrame>,
    ) {
        self.position = position;
        self.update_normal_and_depth(keyframes);
    }

    /// Recomputes the descriptor, the mean viewing direction and the scale-invariance distances
    /// from the observations (ORB-SLAM2's `ComputeDistinctiveDescriptors` and
    /// `UpdateNormalAndDepth`).
    pub(super) fn refresh(&mut self, keyframes: &BTreeMap<KeyFrameId, KeyFrame>) {
        let descriptors: Vec<&Descriptor> = self
            .observations
            .iter()
            .filter_map(|(kf, i)| keyframes.get(kf)?.descriptors().get(*i))
            .collect();
        if let Some(d) = medoid(&descriptors) {
            self.descriptor = d;
        }
        self.update_normal_and_depth(keyframes);
    }

    fn update_normal_and_depth(&mut self, keyframes: &BTreeMap<KeyFrameId, KeyFrame>) {
        let mut normal = Vector3::zeros();
        for kf in self.observations.keys() {
            if let Some(k) = keyframes.get(kf) {
                let v = self.position - k.centre();
                if v.norm() > 0.0 {
                    normal += v.normalize();
                }
            }
        }
        let reference = self
            .observations
            .get(&self.reference)
            .map(|i| (self.reference, *i))
            .or_else(|| self.observations.iter().next().map(|(k, i)| (*k, *i)));
        let Some((kf, index)) = reference else {
            return;
        };
        let Some(k) = keyframes.get(&kf) else {
            return;
        };
        let distance = (self.position - k.centre()).norm();
        let level = k.keypoints()[index].octave as usize;
        let scale = |l: usize| f64::from(k.scale_factors().get(l).copied().unwrap_or(1.0));
        self.max_distance = distance * scale(level);
        self.min_distance = self.max_distance / scale(k.scale_factors().len().saturating_sub(1));
        self.normal = if normal.norm() > 0.0 {
            normal.normalize()
        } else {
            normal
        };
    }
}

/// The descriptor with the least median Hamming distance to the others (ORB-SLAM2's choice of
/// a point's descriptor); `None` for none.
fn medoid(descriptors: &[&Descriptor]) -> Option<Descriptor> {
    let n = descriptors.len();
    let mut best: Option<(u32, usize)> = None;
    for i in 0..n {
        let mut d: Vec<u32> = (0..n)
            .map(|j| hamming(descriptors[i], descriptors[j]))
            .collect();
        d.sort_unstable();
        let median = d[(n - 1) / 2];
        if best.is_none_or(|(m, _)| median < m) {
            best = Some((median, i));
        }
    }
    best.map(|(_, i)| *descriptors[i])
}
