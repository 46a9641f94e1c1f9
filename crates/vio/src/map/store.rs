//! [`Map`], the arena of keyframes and points with the methods that change it, and
//! [`MapStore`], the one owner of the maps (the [`Atlas`]) that the pipeline's threads share.
//!
//! Every change goes through a method of [`Map`] that leaves it consistent: a keyframe's
//! keypoint refers to a point exactly when the point lists that keyframe and keypoint among its
//! observations; each point's descriptor, viewing direction and distances are those of its
//! observations; the covisibility graph keeps the properties its module states.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::{Deref, DerefMut};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::bow::{BowVector, FeatureVector, Scoring};

use super::atlas::Atlas;
use super::covisibility::CovisibilityGraph;
use super::database::KeyFrameDatabase;
use super::ids::{KeyFrameId, MapId, MapPointId};
use super::keyframe::{KeyFrame, KeyFrameImu};
use super::map_point::MapPoint;
use crate::frame::Frame;
use crate::inertial::{ImuInitialisation, ImuState, TimeOffsetEstimate};

/// The map: keyframes and map points addressed by ids, and their covisibility graph.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Map {
    /// Which map of the atlas it is (not written to files: a loaded map is its run's first).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub(super) id: MapId,
    // Visible to the map's modules: its tests recompute the points' statistics from them, its
    // file checks a loaded map with them.
    pub(super) keyframes: BTreeMap<KeyFrameId, KeyFrame>,
    pub(super) points: BTreeMap<MapPointId, MapPoint>,
    pub(super) covisibility: CovisibilityGraph,
    /// Each erased keyframe's spanning-tree parent at its erasure and `T_cp` to it, so that a
    /// frame tracked against it still finds its place ([`Map::keyframe_pose`]).
    pub(super) erased: BTreeMap<KeyFrameId, (KeyFrameId, Se3)>,
    pub(super) next_keyframe: u64,
    pub(super) next_point: u64,
    /// The IMU initialisation, once accepted.
    pub(super) imu: Option<ImuInitialisation>,
    /// The keyframes' bag-of-words vectors, once loop closing gives them.
    pub(super) database: Option<KeyFrameDatabase>,
    /// The pairs of keyframes a closed loop joined (lower id first).
    pub(super) loop_edges: BTreeSet<(KeyFrameId, KeyFrameId)>,
    /// Loop corrections so far: poses moved at once, which a tracker holding the pose of its
    /// last frame must follow.
    pub(super) corrections: u64,
}

impl Map {
    /// An empty map.
    pub fn new() -> Self {
        Self::default()
    }

    /// Which map of the atlas it is.
    pub fn id(&self) -> MapId {
        self.id
    }

    /// The IMU initialisation, once local mapping has one.
    pub fn imu_initialisation(&self) -> Option<&ImuInitialisation> {
        self.imu.as_ref()
    }

    /// Where the IMU initialisation stands.
    pub fn imu_state(&self) -> ImuState {
        if self.imu.is_some() {
            ImuState::Initialised
        } else {
            ImuState::NotInitialised
        }
    }

    /// Sets the velocity and IMU bias of keyframe `kf`; `false` if it is missing.
    pub fn set_keyframe_imu(&mut self, kf: KeyFrameId, imu: KeyFrameImu) -> bool {
        match self.keyframes.get_mut(&kf) {
            Some(k) => {
                k.set_imu(imu);
                true
            }
            None => false,
        }
    }

    /// Records an accepted IMU initialisation (the poses stay in the map's world frame; the
    /// estimate's `r_wg` says where gravity is in it).
    pub fn set_imu_initialisation(&mut self, initialisation: ImuInitialisation) {
        self.imu = Some(initialisation);
    }

    /// Replaces the IMU initialisation's camera–IMU time offset by a newer estimate (nothing
    /// before the initialisation).
    pub fn set_time_offset(&mut self, estimate: TimeOffsetEstimate) {
        if let Some(imu) = self.imu.as_mut() {
            imu.time_offset = Some(estimate);
        }
    }

    /// The keyframe database (none until place recognition is enabled).
    pub fn database(&self) -> Option<&KeyFrameDatabase> {
        self.database.as_ref()
    }

    /// Adds keyframe `kf`'s bag-of-words and feature vectors to the keyframe database (made
    /// with `scoring` if there is none); `false` if the keyframe is missing.
    pub fn add_to_database(
        &mut self,
        kf: KeyFrameId,
        bow: BowVector,
        features: FeatureVector,
        scoring: Scoring,
    ) -> bool {
        if !self.keyframes.contains_key(&kf) {
            return false;
        }
        self.database
            .get_or_insert_with(|| KeyFrameDatabase::new(scoring))
            .add(kf, bow, features);
        true
    }

    /// Records that a loop joined keyframes `a` and `b`; such keyframes are never culled.
    pub fn add_loop_edge(&mut self, a: KeyFrameId, b: KeyFrameId) {
        if a != b && self.keyframes.contains_key(&a) && self.keyframes.contains_key(&b) {
            self.loop_edges.insert((a.min(b), a.max(b)));
        }
    }

    /// The pairs of keyframes closed loops joined (lower id first).
    pub fn loop_edges(&self) -> impl Iterator<Item = (KeyFrameId, KeyFrameId)> + '_ {
        self.loop_edges.iter().copied()
    }

    /// Whether a closed loop joined `kf` to another keyframe.
    pub fn has_loop_edge(&self, kf: KeyFrameId) -> bool {
        self.loop_edges.iter().any(|&(a, b)| a == kf || b == kf)
    }

    /// Loop corrections so far (see [`Map::mark_corrected`]).
    pub fn corrections(&self) -> u64 {
        self.corrections
    }

    /// Counts a loop correction: the poses of the map moved at once.
    pub fn mark_corrected(&mut self) {
        self.corrections += 1;
    }

    /// Takes every keyframe, point, covisibility edge, database entry and loop edge of
    /// `other` (another map of the atlas, ORB-SLAM3's map merging) into this map, `other`'s
    /// world moved onto this one's by `t_self_other` (`p_self = T · p_other`; velocities
    /// rotate with it). Ids are unique over the atlas, so nothing collides; the two sides share
    /// no point yet (the merge fuses them next). Counts as a correction: a tracker on `other`
    /// moves its last frame with its reference keyframe.
    pub(super) fn absorb(&mut self, other: Map, t_self_other: &Se3) {
        let t_other_self = t_self_other.inverse();
        let rotation = t_self_other.rotation;
        for (id, mut keyframe) in other.keyframes {
            keyframe.set_t_cw(keyframe.t_cw().compose(&t_other_self));
            if let Some(imu) = keyframe.imu().copied() {
                keyframe.set_imu(KeyFrameImu {
                    velocity: rotation.act(&imu.velocity),
                    ..imu
                });
            }
            self.keyframes.insert(id, keyframe);
        }
        for (id, mut point) in other.points {
            point.set_position(t_self_other.act(point.position()), &self.keyframes);
            self.points.insert(id, point);
        }
        self.covisibility.absorb(other.covisibility);
        self.erased.extend(other.erased);
        match (&mut self.database, &other.database) {
            (Some(mine), Some(theirs)) => mine.absorb(theirs),
            (None, Some(_)) => self.database = other.database,
            _ => {}
        }
        self.loop_edges.extend(other.loop_edges);
        self.next_keyframe = self.next_keyframe.max(other.next_keyframe);
        self.next_point = self.next_point.max(other.next_point);
        self.corrections = self.corrections.max(other.corrections) + 1;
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

    /// All keyframes in id order.
    pub fn keyframes(&self) -> impl Iterator<Item = &KeyFrame> {
        self.keyframes.values()
    }

    /// The keyframe inserted last.
    pub fn latest_keyframe(&self) -> Option<&KeyFrame> {
        self.keyframes.values().next_back()
    }

    /// All map points in id order.
    pub fn points(&self) -> impl Iterator<Item = &MapPoint> {
        self.points.values()
    }

    /// `T_cw` of keyframe `kf`, or of an erased one through the parents it had (its pose
    /// relative to its parent at the erasure, on the parent's pose now), as ORB-SLAM2 keeps
    /// the trajectory of frames whose reference keyframe was culled.
    pub fn keyframe_pose(&self, kf: KeyFrameId) -> Option<Se3> {
        let mut t_ck = Se3::identity();
        let mut current = kf;
        // Each step goes to a keyframe that outlived the one before, so the chain ends; the
        // bound guards against a corrupt map all the same.
        for _ in 0..=self.erased.len() {
            if let Some(k) = self.keyframes.get(&current) {
                return Some(t_ck.compose(k.t_cw()));
            }
            let (parent, t_cp) = self.erased.get(&current)?;
            t_ck = t_ck.compose(t_cp);
            current = *parent;
        }
        None
    }

    /// The covisibility graph and spanning tree.
    pub fn covisibility(&self) -> &CovisibilityGraph {
        &self.covisibility
    }

    /// The median depth, in the camera at `t_cw`, of the points `ids` in front of it
    /// (ORB-SLAM2's `ComputeSceneMedianDepth`): the length a monocular map's distances compare
    /// to, its scale being arbitrary. `None` without such a point.
    pub fn median_depth(
        &self,
        t_cw: &Se3,
        ids: impl IntoIterator<Item = MapPointId>,
    ) -> Option<f64> {
        let mut depths: Vec<f64> = ids
            .into_iter()
            .filter_map(|id| Some(t_cw.act(self.points.get(&id)?.position()).z))
            .filter(|z| *z > 0.0)
            .collect();
        if depths.is_empty() {
            return None;
        }
        let mid = (depths.len() - 1) / 2;
        let (_, median, _) = depths.select_nth_unstable_by(mid, f64::total_cmp);
        Some(*median)
    }

    /// Counts a frame that predicted point `id` in its view (for culling by local mapping).
    /// Tracking counts under a read guard: statistics, not a change of the map.
    pub fn mark_visible(&self, id: MapPointId) {
        if let Some(p) = self.points.get(&id) {
            p.add_visible(1);
        }
    }

    /// Counts a frame that matched point `id`.
    pub fn mark_found(&self, id: MapPointId) {
        if let Some(p) = self.points.get(&id) {
            p.add_found(1);
        }
    }

    /// Adds a keyframe made from a tracked `frame` (its pose must be set): the frame's matched
    /// points (not its outliers) become observations of the keyframe, and the keyframe is
    /// connected in the covisibility graph (its best neighbour becomes its parent). `None`
    /// without a pose.
    pub fn add_keyframe(&mut self, frame: &Frame) -> Option<KeyFrameId> {
        let t_cw = frame.t_cw?;
        let id = KeyFrameId(self.next_keyframe);
        self.next_keyframe += 1;
        self.keyframes.insert(id, KeyFrame::new(id, frame, t_cw));
        for (i, mp) in frame.map_points.iter().enumerate() {
            if let Some(mp) = mp
                && !frame.outliers[i]
                && self.attach(*mp, id, i)
            {
                self.refresh_point(*mp);
            }
        }
        self.covisibility.set_parent_to_best(id);
        Some(id)
    }

    /// Creates a map point at `position` observed by keypoint `index` of keyframe `reference`,
    /// with its descriptor, normal and distances. `None` if the keyframe or keypoint is missing
    /// or the keypoint has a point already.
    pub fn add_point(
        &mut self,
        position: Vector3<f64>,
        reference: KeyFrameId,
        index: usize,
    ) -> Option<MapPointId> {
        let kf = self.keyframes.get(&reference)?;
        let descriptor = *kf.descriptors().get(index)?;
        if kf.map_point(index).is_some() {
            return None;
        }
        let id = MapPointId(self.next_point);
        self.next_point += 1;
        self.points
            .insert(id, MapPoint::new(id, position, reference, descriptor));
        self.attach(id, reference, index);
        self.refresh_point(id);
        Some(id)
    }

    /// Records that keypoint `index` of keyframe `kf` sees point `mp`. `false` (and no change)
    /// if either is missing, the keypoint has another point or `kf` sees `mp` already.
    pub fn add_observation(&mut self, mp: MapPointId, kf: KeyFrameId, index: usize) -> bool {
        let free = self
            .keyframes
            .get(&kf)
            .is_some_and(|k| index < k.keypoints().len() && k.map_point(index).is_none());
        if !free || !self.attach(mp, kf, index) {
            return false;
        }
        self.refresh_point(mp);
        true
    }

    /// Removes the observation of `mp` by `kf`; a point left without observations is erased.
    pub fn erase_observation(&mut self, mp: MapPointId, kf: KeyFrameId) {
        if self.detach(mp, kf).is_none() {
            return;
        }
        if self.observers(mp).is_empty() {
            self.points.remove(&mp);
        } else {
            self.refresh_point(mp);
        }
    }

    /// Erases a point and all its observations.
    pub fn erase_point(&mut self, mp: MapPointId) {
        let observers = self.observers(mp);
        for kf in &observers {
            self.detach(mp, *kf);
        }
        self.points.remove(&mp);
    }

    /// Replaces point `old` by `new` (e.g. when fusion finds them the same): each keyframe that
    /// saw `old` sees `new` at the same keypoint, unless it sees `new` already; `new` takes
    /// `old`'s visible / found counts and `old` is erased. `false` (and no change) if either is
    /// missing or they are the same.
    pub fn replace_point(&mut self, old: MapPointId, new: MapPointId) -> bool {
        if old == new || !self.points.contains_key(&new) {
            return false;
        }
        let Some(point) = self.points.get(&old) else {
            return false;
        };
        let (visible, found) = (point.visible(), point.found());
        let observations: Vec<(KeyFrameId, usize)> =
            point.observations().iter().map(|(k, i)| (*k, *i)).collect();
        for &(kf, index) in &observations {
            self.detach(old, kf);
            self.attach(new, kf, index);
        }
        self.points.remove(&old);
        if let Some(p) = self.points.get(&new) {
            p.add_visible(visible);
            p.add_found(found);
        }
        self.refresh_point(new);
        true
    }

    /// Moves keyframe `kf` to `t_cw` (bundle adjustment); the points' viewing directions and
    /// distances follow with [`Map::set_point_position`] or the next change of their
    /// observations. `false` if it is missing.
    pub fn set_keyframe_pose(&mut self, kf: KeyFrameId, t_cw: Se3) -> bool {
        match self.keyframes.get_mut(&kf) {
            Some(k) => {
                k.set_t_cw(t_cw);
                true
            }
            None => false,
        }
    }

    /// Corrects every stereo keyframe for the rig's disparity offset `offset` (tracking's
    /// estimate, see [`Frame::set_disparity_offset`]), so that bundle adjustment weighs the
    /// earlier keyframes' depths as the later ones'. A point slides along the ray of its
    /// reference keyframe to the depth the corrected disparity gives there (what made it);
    /// a keypoint whose corrected disparity is not positive observes its point without depth.
    /// Keyframes corrected within `tolerance` pixels of `offset` keep their correction: the
    /// map is corrected again when the estimate has moved, not at every keyframe (which would
    /// cost the whole map each time).
    pub fn set_disparity_offset(&mut self, offset: f32, tolerance: f32) {
        let mut moves: Vec<(MapPointId, Vector3<f64>)> = Vec::new();
        let mut lost_depth = Vec::new();
        for k in self.keyframes.values_mut() {
            let frame = k.frame();
            let Some(applied) = frame
                .disparity_offset
                .filter(|a| (*a - offset).abs() > tolerance)
            else {
                continue;
            };
            for (i, mp) in frame.map_points.iter().enumerate() {
                let (Some(mp), Some(raw)) = (mp, frame.raw_disparity(i)) else {
                    continue;
                };
                let before = raw + frame.disparity_correction(i, applied);
                let after = raw + frame.disparity_correction(i, offset);
                if after <= 0.0 {
                    lost_depth.push(*mp);
                    continue;
                }
                let Some(point) = self.points.get(mp).filter(|p| p.reference() == k.id()) else {
                    continue;
                };
                let pc = k.t_cw().act(point.position()) * f64::from(before / after);
                moves.push((*mp, k.t_cw().inverse_act(&pc)));
            }
            k.set_disparity_offset(offset);
        }
        for (mp, position) in moves {
            self.set_point_position(mp, position);
        }
        for mp in lost_depth {
            if let Some(p) = self.points.get_mut(&mp) {
                p.lose_depth();
            }
        }
    }

    /// Moves point `mp` to `position` and recomputes its viewing direction and distances.
    /// `false` if it is missing.
    pub fn set_point_position(&mut self, mp: MapPointId, position: Vector3<f64>) -> bool {
        match self.points.get_mut(&mp) {
            Some(p) => {
                p.set_position(position, &self.keyframes);
                true
            }
            None => false,
        }
    }

    /// Erases keyframe `kf` (keyframe culling): its observations go (a point left without
    /// observations is erased), its covisibility edges go and its spanning-tree children find
    /// new parents. `false` if it is missing.
    pub fn erase_keyframe(&mut self, kf: KeyFrameId) -> bool {
        let Some(frame) = self.keyframes.get(&kf) else {
            return false;
        };
        let points: Vec<MapPointId> = frame.map_points().iter().flatten().copied().collect();
        let t_cw = *frame.t_cw();
        let parent = self.covisibility.parent(kf);
        for mp in &points {
            self.detach(*mp, kf);
        }
        self.keyframes.remove(&kf);
        self.covisibility.remove_keyframe(kf);
        if let Some(database) = self.database.as_mut() {
            database.remove(kf);
        }
        if let Some((p, t_pw)) = parent.and_then(|p| Some((p, *self.keyframes.get(&p)?.t_cw()))) {
            self.erased.insert(kf, (p, t_cw.compose(&t_pw.inverse())));
        }
        for mp in points {
            if self.observers(mp).is_empty() {
                self.points.remove(&mp);
            } else {
                self.refresh_point(mp);
            }
        }
        true
    }

    /// Both directions of an observation, without refreshing the point or the graph; `false`
    /// if either is missing, the keypoint does not exist or `kf` sees `mp` already.
    fn attach(&mut self, mp: MapPointId, kf: KeyFrameId, index: usize) -> bool {
        let (Some(point), Some(frame)) = (self.points.get_mut(&mp), self.keyframes.get_mut(&kf))
        else {
            return false;
        };
        if index >= frame.keypoints().len()
            || !point.attach(kf, index, frame.observation_weight(index))
        {
            return false;
        }
        frame.set_map_point(index, Some(mp));
        self.covisibility
            .share(kf, point.observations().keys().copied());
        true
    }

    /// Removes both directions of an observation, returning its keypoint index.
    fn detach(&mut self, mp: MapPointId, kf: KeyFrameId) -> Option<usize> {
        let frame = self.keyframes.get_mut(&kf)?;
        let point = self.points.get_mut(&mp)?;
        let index = point.detach(kf, |i| frame.observation_weight(i))?;
        frame.set_map_point(index, None);
        self.covisibility
            .unshare(kf, point.observations().keys().copied());
        Some(index)
    }

    /// The keyframes that observe `mp`.
    fn observers(&self, mp: MapPointId) -> Vec<KeyFrameId> {
        self.points
            .get(&mp)
            .map(|p| p.observations().keys().copied().collect())
            .unwrap_or_default()
    }

    fn refresh_point(&mut self, mp: MapPointId) {
        if let Some(p) = self.points.get_mut(&mp) {
            p.refresh(&self.keyframes);
        }
    }
}

/// The one owner of the maps, shared by the pipeline's threads (`Arc<MapStore>`): a
/// readers-writer lock around the [`Atlas`] and a version that increases with every write, so
/// that a thread that worked on a copy (local BA) can tell whether the map changed meanwhile.
/// Its guards give the active map; [`MapReadGuard::atlas`] and [`MapWriteGuard::atlas_mut`] the
/// others.
#[derive(Debug, Default)]
pub struct MapStore {
    atlas: RwLock<Atlas>,
    version: AtomicU64,
}

impl From<Map> for MapStore {
    /// A store holding `map` (a copy to work on, a map loaded from elsewhere).
    fn from(map: Map) -> Self {
        Self::from(Atlas::from(map))
    }
}

impl From<Atlas> for MapStore {
    /// A store holding `atlas` (one loaded from a file).
    fn from(atlas: Atlas) -> Self {
        Self {
            atlas: RwLock::new(atlas),
            version: AtomicU64::new(0),
        }
    }
}

impl MapStore {
    /// A store holding an empty map.
    pub fn new() -> Self {
        Self::default()
    }

    /// Read access to the active map (a panicked writer leaves the data usable: it is plain
    /// data).
    pub fn read(&self) -> MapReadGuard<'_> {
        MapReadGuard {
            atlas: self.atlas.read().unwrap_or_else(PoisonError::into_inner),
        }
    }

    /// Write access; the version increases when the guard is dropped.
    pub fn write(&self) -> MapWriteGuard<'_> {
        MapWriteGuard {
            atlas: self.atlas.write().unwrap_or_else(PoisonError::into_inner),
            version: &self.version,
        }
    }

    /// The number of writes so far.
    pub fn version(&self) -> u64 {
        self.version.load(Ordering::Acquire)
    }
}

/// Read access to the active map of a [`MapStore`].
#[derive(Debug)]
pub struct MapReadGuard<'a> {
    atlas: RwLockReadGuard<'a, Atlas>,
}

impl MapReadGuard<'_> {
    /// Every map.
    pub fn atlas(&self) -> &Atlas {
        &self.atlas
    }
}

impl Deref for MapReadGuard<'_> {
    type Target = Map;

    fn deref(&self) -> &Map {
        self.atlas.active()
    }
}

/// Write access to the active map of a [`MapStore`]; dropping it counts the write.
#[derive(Debug)]
pub struct MapWriteGuard<'a> {
    atlas: RwLockWriteGuard<'a, Atlas>,
    version: &'a AtomicU64,
}

impl MapWriteGuard<'_> {
    /// Every map.
    pub fn atlas(&self) -> &Atlas {
        &self.atlas
    }

    /// Every map, to change (e.g. [`Atlas::start_new_map`]).
    pub fn atlas_mut(&mut self) -> &mut Atlas {
        &mut self.atlas
    }
}

impl Deref for MapWriteGuard<'_> {
    type Target = Map;

    fn deref(&self) -> &Map {
        self.atlas.active()
    }
}

impl DerefMut for MapWriteGuard<'_> {
    fn deref_mut(&mut self) -> &mut Map {
        self.atlas.active_mut()
    }
}

impl Drop for MapWriteGuard<'_> {
    fn drop(&mut self) {
        // Still under the lock: a reader that sees the new version sees the new map.
        self.version.fetch_add(1, Ordering::Release);
    }
}
