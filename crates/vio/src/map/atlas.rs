//! The atlas (ORB-SLAM3's `Atlas`): the active [`Map`], which tracking, local mapping and loop
//! closing work on, and the maps set aside before it. When tracking stays lost where the active
//! map cannot place it, a new map starts and the old one is kept as it is (keyframes, points,
//! keyframe database), so that nothing mapped is lost. Ids of keyframes and points continue from
//! map to map: an id names one keyframe or point in the whole atlas, and a stage still holding
//! ids of a map set aside finds nothing under them in the new one. When place recognition finds
//! the active map's place in a map set aside, the active map is merged into it (loop closing's
//! `merging`): one map again, in the old map's world.

use slam_optim::lie::{LieGroup, Se3};

use super::ids::{KeyFrameId, MapId};
use super::store::Map;

/// The active map and the inactive ones, oldest first.
#[derive(Debug, Clone, Default)]
pub struct Atlas {
    active: Map,
    inactive: Vec<Map>,
    /// The merges so far, in order.
    merged: Vec<MapMerge>,
}

/// One map merged into another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapMerge {
    /// The map that went (the active one then).
    pub from: MapId,
    /// The map it went into.
    pub into: MapId,
    /// `from`'s world in `into`'s: `p_into = T · p_from`.
    pub t_into_from: Se3,
    /// The keyframe of `from` that found `into`'s place.
    pub keyframe: KeyFrameId,
    /// The keyframe of `into` it found.
    pub old_keyframe: KeyFrameId,
}

impl From<Map> for Atlas {
    /// An atlas whose only map is `map`.
    fn from(map: Map) -> Self {
        Self {
            active: map,
            inactive: Vec::new(),
            merged: Vec::new(),
        }
    }
}

impl Atlas {
    /// The map being tracked and mapped.
    pub fn active(&self) -> &Map {
        &self.active
    }

    /// The same, to change.
    pub fn active_mut(&mut self) -> &mut Map {
        &mut self.active
    }

    /// The maps set aside, oldest first.
    pub fn inactive(&self) -> &[Map] {
        &self.inactive
    }

    /// Every map, oldest first (the active one last).
    pub fn maps(&self) -> impl Iterator<Item = &Map> {
        self.inactive.iter().chain(std::iter::once(&self.active))
    }

    /// Number of maps.
    pub fn map_count(&self) -> usize {
        self.inactive.len() + 1
    }

    /// Keyframes over every map.
    pub fn keyframe_count(&self) -> usize {
        self.maps().map(Map::keyframe_count).sum()
    }

    /// Map points over every map.
    pub fn point_count(&self) -> usize {
        self.maps().map(Map::point_count).sum()
    }

    /// The map that holds keyframe `kf` (or held it, if it was culled).
    pub fn map_of(&self, kf: KeyFrameId) -> Option<&Map> {
        self.maps().find(|m| m.keyframe_pose(kf).is_some())
    }

    /// `T_cw` of keyframe `kf` in the world of its map ([`Map::keyframe_pose`]).
    pub fn keyframe_pose(&self, kf: KeyFrameId) -> Option<Se3> {
        self.maps().find_map(|m| m.keyframe_pose(kf))
    }

    /// Sets the active map aside and makes `map` (read from a file, in which it followed the
    /// active one) active, under the next `MapId`.
    pub(super) fn push_loaded(&mut self, mut map: Map) {
        map.id = MapId(self.maps().map(|m| m.id.0).max().map_or(0, |i| i + 1));
        let old = std::mem::replace(&mut self.active, map);
        self.inactive.push(old);
    }

    /// Sets the active map aside and makes a new, empty one active (ORB-SLAM3's
    /// `CreateNewMap`); its id. The new map's keyframe and point ids continue from the old
    /// one's.
    pub fn start_new_map(&mut self) -> MapId {
        let id = MapId(self.maps().map(|m| m.id.0).max().map_or(0, |i| i + 1));
        let new = Map {
            id,
            next_keyframe: self.active.next_keyframe,
            next_point: self.active.next_point,
            ..Map::default()
        };
        let old = std::mem::replace(&mut self.active, new);
        self.inactive.push(old);
        id
    }

    /// Merges the active map into the inactive map `old` (ORB-SLAM3's `MergeLocal`, its
    /// rigid part), where its keyframe `keyframe` found `old`'s `old_keyframe`: the active
    /// map's world moved onto `old`'s by `t_old_active` (every keyframe, point, covisibility
    /// edge and database entry: poses and velocities moved, ids kept); `old`, holding both,
    /// becomes the active map. `false` (nothing changed) when `old` is not a map set aside.
    pub fn merge_active_into(
        &mut self,
        old: MapId,
        t_old_active: &Se3,
        (keyframe, old_keyframe): (KeyFrameId, KeyFrameId),
    ) -> bool {
        let Some(index) = self.inactive.iter().position(|m| m.id == old) else {
            return false;
        };
        let mut merged = self.inactive.remove(index);
        let active = std::mem::take(&mut self.active);
        self.merged.push(MapMerge {
            from: active.id,
            into: old,
            t_into_from: *t_old_active,
            keyframe,
            old_keyframe,
        });
        merged.absorb(active, t_old_active);
        self.active = merged;
        true
    }

    /// The merges so far, in order.
    pub fn merges(&self) -> &[MapMerge] {
        &self.merged
    }

    /// The map that holds what map `id` held, and `id`'s world in that map's (`p = T ·
    /// p_id`): `id` itself and the identity, or the map it was merged into, followed through
    /// later merges. A pose tracked in `id` is in that map's world once moved by it.
    pub fn resolve(&self, id: MapId) -> (MapId, Se3) {
        self.merged
            .iter()
            .fold((id, Se3::identity()), |(at, t_at_id), merge| {
                if merge.from == at {
                    (merge.into, merge.t_into_from.compose(&t_at_id))
                } else {
                    (at, t_at_id)
                }
            })
    }
}
