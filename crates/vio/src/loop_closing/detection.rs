//! Loop detection (ORB-SLAM2's `DetectLoop` and `KeyFrameDatabase::DetectLoopCandidates`):
//! the keyframes that look like the new one more than its own covisible neighbours do, grouped
//! with their neighbours, and kept only when consecutive keyframes keep finding the same group
//! (a place seen once by chance does not persist; a revisited one does).

use std::collections::BTreeSet;

use slam_orb::bow::BowVector;

use crate::map::{KeyFrameId, Map, PlaceCandidate};

/// Share of the most common words a candidate needs (ORB-SLAM2: 0.8).
const COMMON_WORDS_RATIO: f64 = 0.8;
/// Share of the best group score a group needs (ORB-SLAM2: 0.75).
const GROUP_SCORE_RATIO: f64 = 0.75;
/// Neighbours whose scores add to a candidate's (ORB-SLAM2: 10).
const GROUP_NEIGHBOURS: usize = 10;

/// The keyframes of the database that may close a loop with `kf` (bag-of-words vector `bow`):
/// not `kf` nor a covisible neighbour, sharing at least 0.8 of the most shared words, scoring
/// at least the lowest score of `kf`'s neighbours; of each candidate's group (itself and its
/// ten best neighbours among the candidates) only the best, and only groups scoring 0.75 of
/// the best group. Best first.
pub(super) fn candidates(map: &Map, kf: KeyFrameId, bow: &BowVector) -> Vec<KeyFrameId> {
    let (Some(database), Some(min_score)) = (map.database(), lowest_neighbour_score(map, kf, bow))
    else {
        return Vec::new();
    };
    let connected = map.covisibility().neighbourhood(kf);
    let found = database.query(bow, |k| !connected.contains(&k));
    best_of_groups(map, found, min_score)
}

/// The lowest similarity to `kf` (bag-of-words vector `bow`) of a keyframe that shares points
/// with it: a place it revisits must look at least as much like it. `None` without a
/// neighbour in the database.
pub(super) fn lowest_neighbour_score(map: &Map, kf: KeyFrameId, bow: &BowVector) -> Option<f64> {
    let database = map.database()?;
    map.covisibility()
        .neighbourhood(kf)
        .iter()
        .filter(|&&n| n != kf)
        .filter_map(|&n| database.bow(n))
        .map(|b| database.score(bow, b))
        .reduce(f64::min)
}

/// The keyframes of another map, `other`, that may show the place of a keyframe with
/// bag-of-words vector `bow` scoring at least `min_score` ([`lowest_neighbour_score`] in its
/// own map), as [`candidates`] chooses them. Best first.
pub(super) fn candidates_in(other: &Map, bow: &BowVector, min_score: f64) -> Vec<KeyFrameId> {
    match other.database() {
        Some(database) => best_of_groups(other, database.query(bow, |_| true), min_score),
        None => Vec::new(),
    }
}

/// The keyframes of the database that may place a lost frame with bag-of-words vector `bow`
/// (ORB-SLAM2's `DetectRelocalizationCandidates`): [`candidates`] without a lowest score and
/// without keyframes to leave out. Best first.
pub(crate) fn relocalisation_candidates(map: &Map, bow: &BowVector) -> Vec<KeyFrameId> {
    match map.database() {
        Some(database) => best_of_groups(map, database.query(bow, |_| true), f64::NEG_INFINITY),
        None => Vec::new(),
    }
}

/// Of the database's answers `found`, those sharing 0.8 of the most shared words and scoring
/// at least `min_score`; of each one's group (itself and its ten best neighbours among them)
/// the best, for the groups scoring 0.75 of the best group.
fn best_of_groups(map: &Map, found: Vec<PlaceCandidate>, min_score: f64) -> Vec<KeyFrameId> {
    let graph = map.covisibility();
    let Some(most_common) = found.iter().map(|c| c.common_words).max() else {
        return Vec::new();
    };
    let min_common = COMMON_WORDS_RATIO * f64::from(most_common);
    let kept: Vec<PlaceCandidate> = found
        .into_iter()
        .filter(|c| f64::from(c.common_words) > min_common && c.score >= min_score)
        .collect();
    let score_of = |k: KeyFrameId| kept.iter().find(|c| c.keyframe == k).map(|c| c.score);
    let groups: Vec<(f64, KeyFrameId)> = kept
        .iter()
        .map(|c| {
            let (mut total, mut best) = (c.score, (c.score, c.keyframe));
            for n in graph.best_covisible(c.keyframe, GROUP_NEIGHBOURS) {
                if let Some(s) = score_of(n) {
                    total += s;
                    if s > best.0 {
                        best = (s, n);
                    }
                }
            }
            (total, best.1)
        })
        .collect();
    let best_total = groups.iter().map(|g| g.0).fold(0.0, f64::max);
    let mut chosen = Vec::new();
    for (total, keyframe) in groups {
        if total >= GROUP_SCORE_RATIO * best_total && !chosen.contains(&keyframe) {
            chosen.push(keyframe);
        }
    }
    chosen
}

/// The groups of candidates consecutive keyframes have found (ORB-SLAM2's
/// `mvConsistentGroups`): each a candidate with its covisible neighbours, and for how many
/// keyframes in a row a group overlapping it was found.
#[derive(Debug, Clone, Default)]
pub(super) struct Consistency {
    groups: Vec<(BTreeSet<KeyFrameId>, usize)>,
}

impl Consistency {
    /// Takes the candidates of the next keyframe and returns those whose group overlaps a
    /// group found `required` keyframes in a row before.
    pub(super) fn update(
        &mut self,
        map: &Map,
        candidates: &[KeyFrameId],
        required: usize,
    ) -> Vec<KeyFrameId> {
        let mut next: Vec<(BTreeSet<KeyFrameId>, usize)> = Vec::new();
        let mut continued = vec![false; self.groups.len()];
        let mut enough = Vec::new();
        for &candidate in candidates {
            let group = map.covisibility().neighbourhood(candidate);
            let mut consistent = false;
            for (i, (previous, count)) in self.groups.iter().enumerate() {
                if group.is_disjoint(previous) {
                    continue;
                }
                consistent = true;
                let count = count + 1;
                if !continued[i] {
                    next.push((group.clone(), count));
                    continued[i] = true;
                }
                if count >= required && !enough.contains(&candidate) {
                    enough.push(candidate);
                }
            }
            if !consistent {
                next.push((group, 0));
            }
        }
        self.groups = next;
        enough
    }

    /// Forgets the groups (after a loop is closed, or a keyframe without candidates).
    pub(super) fn clear(&mut self) {
        self.groups.clear();
    }
}
