//! The search for the active map's places in the maps set aside (ORB-SLAM3's place recognition
//! over the atlas, `DetectCommonRegionsFromBoW` for a merge): a keyframe of the active map
//! that finds no loop in it queries each visual map set aside, newest first, for keyframes
//! looking at least as much like it as its own neighbours do; candidates found by consecutive
//! keyframes (each map's groups kept apart) are verified as a loop's are, against the old
//! map's points, with the keyframe's window in the active map. The active map needs as many
//! keyframes as a loop does before it looks: a map just started has no window to verify with.

use std::collections::BTreeMap;

use super::detection::{Consistency, candidates_in, lowest_neighbour_score};
use super::{LoopClosingConfig, Revisit, verify};
use crate::map::{Atlas, KeyFrameId, MapId};

/// The groups of candidates consecutive keyframes found in each map set aside.
#[derive(Debug, Clone, Default)]
pub(super) struct MergeSearch {
    consistency: BTreeMap<MapId, Consistency>,
}

/// What one search found.
pub(super) struct Found {
    /// The place and its map, if one was verified.
    pub(super) revisit: Option<Revisit>,
    /// Candidates verified geometrically.
    pub(super) verified: usize,
}

impl MergeSearch {
    /// Looks for the place of keyframe `kf` of the atlas's active map in its visual maps set
    /// aside.
    pub(super) fn search(
        &mut self,
        atlas: &Atlas,
        kf: KeyFrameId,
        config: &LoopClosingConfig,
    ) -> Found {
        let mut found = Found {
            revisit: None,
            verified: 0,
        };
        let active = atlas.active();
        // A map whose world gravity fixes merges in 4 DoF (not built): visual maps only.
        let ready = active.keyframe_count() > config.min_keyframes_between
            && active.imu_initialisation().is_none();
        let Some(database) = active.database().filter(|_| ready) else {
            return found;
        };
        let (Some(bow), Some(features)) = (database.bow(kf), database.features(kf)) else {
            return found;
        };
        let Some(min_score) = lowest_neighbour_score(active, kf, bow) else {
            return found;
        };
        self.consistency
            .retain(|id, _| atlas.inactive().iter().any(|m| m.id() == *id));
        for old in atlas.inactive().iter().rev() {
            if old.imu_initialisation().is_some() {
                continue;
            }
            let candidates = candidates_in(old, bow, min_score);
            let consistency = self.consistency.entry(old.id()).or_default();
            if candidates.is_empty() {
                consistency.clear();
            }
            let accepted = consistency.update(old, &candidates, config.consistency);
            for candidate in accepted {
                found.verified += 1;
                if let Some(alignment) = verify(active, old, kf, features, candidate, config) {
                    found.revisit = Some(Revisit {
                        alignment,
                        merge: Some(old.id()),
                    });
                    return found;
                }
            }
        }
        found
    }

    /// Forgets the groups (after a loop or a merge).
    pub(super) fn clear(&mut self) {
        self.consistency.clear();
    }
}
