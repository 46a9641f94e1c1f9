//! Fusion of duplicated points (ORB-SLAM2's `SearchInNeighbors` and `ORBmatcher::Fuse`): a
//! point made twice (by two keyframes that did not know of each other's, or triangulated again)
//! splits the observations of one place. The new keyframe's points are projected into its
//! two-hop neighbourhood and the neighbours' points into it; where a projection lands on a
//! keypoint with the same descriptor, the keypoint observes the point, or, when it has a point
//! already, the one with fewer observations is replaced by the other.

use std::collections::BTreeSet;

use slam_orb::{TH_LOW, hamming};

use super::triangulation::reprojects;
use super::{LocalMappingConfig, MONOCULAR_NEIGHBOURS};
use crate::map::{KeyFrameId, Map, MapPointId, MapStore};
use crate::matcher::in_frustum;

/// Search radius, pixels at level 0 (ORB-SLAM2's default `th` of `Fuse`).
const RADIUS: f32 = 3.0;
/// Points fused under one write lock, in their order: tracking reads the map between two such
/// batches.
const POINTS_PER_LOCK: usize = 64;

/// Fuses the points of keyframe `kf` with those of its neighbours (the
/// `config.fusion_neighbours` best covisible and `config.fusion_second_hop` best of each);
/// returns how many points were merged or gained an observation.
pub(super) fn fuse_neighbours(
    store: &MapStore,
    kf: KeyFrameId,
    config: &LocalMappingConfig,
) -> usize {
    let targets = targets(&store.read(), kf, config);
    let mut fused = 0;
    for &target in &targets {
        let points = points_of(&store.read(), kf);
        fused += fuse(store, target, &points);
    }
    let candidates = distinct_points_of(&store.read(), targets);
    fused + fuse(store, kf, &candidates)
}

/// The two-hop neighbourhood of `kf` that [`fuse_neighbours`] searches, best first.
fn targets(map: &Map, kf: KeyFrameId, config: &LocalMappingConfig) -> Vec<KeyFrameId> {
    let graph = map.covisibility();
    let mut targets: Vec<KeyFrameId> = Vec::new();
    let mut chosen = BTreeSet::from([kf]);
    let monocular = map.keyframe(kf).is_some_and(|k| k.frame().is_monocular());
    let first_hop = config.fusion_neighbours * if monocular { MONOCULAR_NEIGHBOURS } else { 1 };
    for n in graph.best_covisible(kf, first_hop) {
        if chosen.insert(n) {
            targets.push(n);
        }
        for m in graph.best_covisible(n, config.fusion_second_hop) {
            if chosen.insert(m) {
                targets.push(m);
            }
        }
    }
    targets
}

/// The points keyframe `kf` observes.
fn points_of(map: &Map, kf: KeyFrameId) -> Vec<MapPointId> {
    map.keyframe(kf)
        .map(|k| k.map_points().iter().flatten().copied().collect())
        .unwrap_or_default()
}

/// The points the `keyframes` observe, each once, in the order the keyframes and their
/// keypoints first see them (the candidates of a fusion, the old side of a loop).
pub(crate) fn distinct_points_of(
    map: &Map,
    keyframes: impl IntoIterator<Item = KeyFrameId>,
) -> Vec<MapPointId> {
    let mut seen = BTreeSet::new();
    keyframes
        .into_iter()
        .flat_map(|k| points_of(map, k))
        .filter(|mp| seen.insert(*mp))
        .collect()
}

/// Projects `points` into keyframe `kf` and fuses each with the keypoint it lands on, in
/// order, [`POINTS_PER_LOCK`] at a time; returns how many fused.
fn fuse(store: &MapStore, kf: KeyFrameId, points: &[MapPointId]) -> usize {
    points
        .chunks(POINTS_PER_LOCK)
        .map(|batch| fuse_batch(&mut store.write(), kf, batch))
        .sum()
}

/// [`fuse`] of one batch, under one write lock (loop closing fuses with it too).
pub(crate) fn fuse_batch(map: &mut Map, kf: KeyFrameId, points: &[MapPointId]) -> usize {
    let mut fused = 0;
    for &mp in points {
        let Some(target) = best_keypoint(map, kf, mp) else {
            continue;
        };
        let done = match map.keyframe(kf).and_then(|k| k.map_point(target)) {
            Some(other) if other == mp => false,
            Some(other) => {
                let weight = |id| map.point(id).map_or(0, |p| p.observation_weight());
                if weight(other) > weight(mp) {
                    map.replace_point(mp, other)
                } else {
                    map.replace_point(other, mp)
                }
            }
            None => map.add_observation(mp, kf, target),
        };
        fused += usize::from(done);
    }
    fused
}

/// The keypoint of `kf` that point `mp` fuses with: inside the projection's window on the
/// predicted level or the one below, within the χ² gate of its level, the closest descriptor
/// within `TH_LOW`. `None` when `kf` already observes `mp` or it does not project.
fn best_keypoint(map: &Map, kf: KeyFrameId, mp: MapPointId) -> Option<usize> {
    let keyframe = map.keyframe(kf)?;
    let point = map.point(mp)?;
    if point.observations().contains_key(&kf) {
        return None;
    }
    let frame = keyframe.frame();
    let projection = in_frustum(frame, keyframe.t_cw(), point)?;
    let scale = frame
        .scale_factors
        .get(projection.level as usize)
        .copied()?;
    let candidates = frame.grid.features_in_area(
        projection.u as f32,
        projection.v as f32,
        RADIUS * scale,
        projection.level.saturating_sub(1),
        Some(projection.level),
    );
    let mut best = (TH_LOW + 1, usize::MAX);
    for i in candidates {
        if !reprojects(keyframe, i, point.position()) {
            continue;
        }
        let d = hamming(point.descriptor(), &frame.descriptors[i]);
        if d < best.0 {
            best = (d, i);
        }
    }
    (best.0 <= TH_LOW).then_some(best.1)
}
