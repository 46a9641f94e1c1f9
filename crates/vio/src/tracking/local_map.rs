//! The local map of a frame: the keyframes that share its matched points, their covisible
//! neighbours, parents and children, the keyframes that look at the same place from nearby, and
//! the projections of their points into the frame.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use nalgebra::Vector3;

use super::ViewingKeyFrames;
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

/// The local keyframes: the seeds, the `covisible` best covisible neighbours of each, their
/// children and parents, at most `max_keyframes` keyframes.
pub(super) fn local_keyframes(
    map: &Map,
    seeds: &[KeyFrameId],
    covisible: usize,
    max_keyframes: usize,
) -> Vec<KeyFrameId> {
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
    order
}

/// Up to `limits.count` keyframes outside `local` that look at the place the frame looks at:
/// their centre within `limits.max_distance_depths` times the frame's median depth of its own,
/// their optical axis within `limits.max_angle` of its axis, the most aligned first.
///
/// Covisibility only links keyframes that share map points, so a camera that comes back to a
/// place (a room it turns around in, a corridor it walks again) would map it anew and drift;
/// these keyframes bring the old points of the place back into the search. ORB-SLAM2 leaves
/// such revisits to loop closing.
pub(super) fn viewing_keyframes(
    map: &Map,
    frame: &Frame,
    local: &[KeyFrameId],
    limits: &ViewingKeyFrames,
) -> Vec<KeyFrameId> {
    if limits.count == 0 {
        return Vec::new();
    }
    let Some(t_cw) = frame.t_cw.as_ref() else {
        return Vec::new();
    };
    // A monocular frame's depths are those of the map points it matched.
    let matched = || map.median_depth(t_cw, frame.map_points.iter().flatten().copied());
    let Some(depth) = median_depth(frame).or_else(matched) else {
        return Vec::new();
    };
    let max_distance = limits.max_distance_depths * depth;
    let axis_of = |t_cw: &slam_optim::lie::Se3, centre: &Vector3<f64>| {
        t_cw.inverse_act(&Vector3::z()) - centre
    };
    let centre = t_cw.inverse_act(&Vector3::zeros());
    let axis = axis_of(t_cw, &centre);
    let min_cos = limits.max_angle.cos();
    let local: HashSet<KeyFrameId> = local.iter().copied().collect();
    let mut candidates: Vec<(f64, KeyFrameId)> = map
        .keyframes()
        .filter(|kf| !local.contains(&kf.id()))
        .filter_map(|kf| {
            let c = kf.centre();
            let cos = axis_of(kf.t_cw(), &c).dot(&axis);
            ((c - centre).norm() < max_distance && cos > min_cos).then_some((cos, kf.id()))
        })
        .collect();
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    candidates
        .into_iter()
        .take(limits.count)
        .map(|(_, k)| k)
        .collect()
}

/// Median depth of the frame's keypoints that have one.
fn median_depth(frame: &Frame) -> Option<f64> {
    let mut depths: Vec<f32> = frame.depth.iter().flatten().copied().collect();
    if depths.is_empty() {
        return None;
    }
    let mid = depths.len() / 2;
    let (_, median, _) = depths.select_nth_unstable_by(mid, f32::total_cmp);
    Some(f64::from(*median))
}

/// The map points of `keyframes`, each once, in keyframe order.
pub(super) fn points_of(map: &Map, keyframes: &[KeyFrameId]) -> Vec<MapPointId> {
    let mut seen = HashSet::new();
    let mut points = Vec::new();
    for k in keyframes {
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
pub(crate) fn project(map: &Map, frame: &Frame, points: &[MapPointId]) -> Vec<Projection> {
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
