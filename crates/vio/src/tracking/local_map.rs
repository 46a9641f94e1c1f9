//! The local map of a frame: the keyframes that share its matched points, their covisible
//! neighbours, parents and children, and the projections of their points into the frame.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use crate::frame::Frame;
use crate::map::{KeyFrameId, Map, MapPointId};
use crate::matcher::{Projection, in_frustum};

/// Keyframes observing the frame's matched points, most shared points first.
pub(super) fn keyframes_of(frame: &Frame, map: &Map) -> Vec<KeyFrameId> {
    let mut votes: BTreeMap<KeyFrameId, usize> = BTreeMap::new();
    for id in frame.map_points.iter().flatten() {
        if let Some(p) = map.point(*id) {
            for kf in p.observations().keys() {
                *votes.entry(*kf).or_default() += 1;
            }
        }
    }
    let mut v: Vec<(usize, KeyFrameId)> = votes.into_iter().map(|(k, n)| (n, k)).collect();
    v.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    v.into_iter().map(|(_, k)| k).collect()
}

/// The points of the local keyframes: the seeds, the `covisible` best covisible neighbours of
/// each, their children and parents, at most `max_keyframes` keyframes.
pub(super) fn local_points(
    map: &Map,
    seeds: &[KeyFrameId],
    covisible: usize,
    max_keyframes: usize,
) -> Vec<MapPointId> {
    let mut chosen: BTreeSet<KeyFrameId> = BTreeSet::new();
    let mut order = Vec::new();
    let mut push = |k: KeyFrameId, order: &mut Vec<KeyFrameId>| {
        if order.len() < max_keyframes && chosen.insert(k) {
            order.push(k);
        }
    };
    for &k in seeds {
        push(k, &mut order);
    }
    let graph = map.covisibility();
    let first: Vec<KeyFrameId> = order.clone();
    for k in first {
        if map.keyframe(k).is_none() {
            continue;
        }
        for n in graph.best_covisible(k, covisible) {
            push(n, &mut order);
        }
        for c in graph.children(k) {
            push(c, &mut order);
        }
        if let Some(p) = graph.parent(k) {
            push(p, &mut order);
        }
    }
    let mut seen = HashSet::new();
    let mut points = Vec::new();
    for k in &order {
        if let Some(kf) = map.keyframe(*k) {
            for mp in kf.map_points().iter().flatten() {
                if seen.insert(*mp) {
                    points.push(*mp);
                }
            }
        }
    }
    points
}

/// Projections of the local points not yet matched in the frame.
pub(super) fn project(map: &Map, frame: &Frame, points: &[MapPointId]) -> Vec<Projection> {
    let Some(t_cw) = frame.t_cw else {
        return Vec::new();
    };
    let matched: HashSet<MapPointId> = frame.map_points.iter().flatten().copied().collect();
    points
        .iter()
        .filter(|id| !matched.contains(id))
        .filter_map(|id| in_frustum(frame, &t_cw, map.point(*id)?))
        .collect()
}
