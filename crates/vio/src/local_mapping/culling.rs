//! Culling, ORB-SLAM2's `MapPointCulling` and `KeyFrameCulling`: a new point must prove itself
//! (later frames find it where it should be seen, and more keyframes observe it), and a
//! keyframe whose points the other keyframes already see at the same detail only costs time.

use crate::map::{KeyFrameId, Map, MapPointId, MapStore};

use super::LocalMappingConfig;

/// Found / visible ratio below which a recent point goes.
const MIN_FOUND_RATIO: f64 = 0.25;
/// Observation weight a point needs two keyframes after its creation (ORB-SLAM2's `cnThObs`
/// for stereo / RGB-D: 3; a monocular observation counts 1, one with depth 2).
const MIN_OBSERVATION_WEIGHT: usize = 3;
/// The same in a monocular map, whose observations all count 1 (ORB-SLAM2's 2).
const MIN_MONOCULAR_OBSERVATION_WEIGHT: usize = 2;
/// Observers (besides the keyframe) that make one of its points redundant.
const REDUNDANT_OBSERVERS: usize = 3;

/// Culls the `recent` points that fail their probation, as keyframe `current` arrives: a point
/// found in fewer than a quarter of the frames that should have seen it, or observed too little
/// two keyframes after it was made, is erased; one that survived three keyframes leaves
/// probation. Returns how many were erased.
pub(super) fn cull_recent_points(
    map: &mut Map,
    current: KeyFrameId,
    recent: &mut Vec<MapPointId>,
) -> usize {
    let monocular = map
        .keyframe(current)
        .is_some_and(|k| k.frame().is_monocular());
    let min_weight = if monocular {
        MIN_MONOCULAR_OBSERVATION_WEIGHT
    } else {
        MIN_OBSERVATION_WEIGHT
    };
    let mut erased = 0;
    recent.retain(|&mp| {
        let Some(point) = map.point(mp) else {
            return false;
        };
        let age = current.0.saturating_sub(point.reference().0);
        let found_ratio = f64::from(point.found()) / f64::from(point.visible().max(1));
        if found_ratio < MIN_FOUND_RATIO || (age >= 2 && point.observation_weight() <= min_weight) {
            map.erase_point(mp);
            erased += 1;
            false
        } else {
            age < 3
        }
    });
    erased
}

/// Erases the covisible neighbours of `current` (never the map's first keyframe) in which more
/// than `config.redundancy` of the points are seen by at least three other keyframes at the same
/// or a finer pyramid level (one level coarser allowed). For stereo / RGB-D only the points
/// with a close depth (under `close_depth_baselines` baselines) count, as in ORB-SLAM2.
/// Returns how many went. The checks read the map (tracking goes on meanwhile); only an
/// erasure writes it.
/// With `max_imu_gap`, a keyframe whose neighbours in time would be further apart than that
/// (seconds) stays: the IMU between keyframes is not preintegrated over longer.
pub(super) fn cull_keyframes(
    store: &MapStore,
    current: KeyFrameId,
    close_depth_baselines: f64,
    max_imu_gap: Option<f64>,
    config: &LocalMappingConfig,
) -> usize {
    let (first, neighbours): (Option<KeyFrameId>, Vec<KeyFrameId>) = {
        let map = store.read();
        let first = map.keyframes().next().map(|k| k.id());
        (
            first,
            map.covisibility()
                .neighbours(current)
                .map(|n| n.0)
                .collect(),
        )
    };
    let mut culled = 0;
    for kf in neighbours {
        if Some(kf) == first || kf == current {
            continue;
        }
        let cullable = |map: &Map| {
            !map.has_loop_edge(kf)
                && is_redundant(map, kf, close_depth_baselines, config.redundancy)
                && max_imu_gap.is_none_or(|gap| gap_without(map, kf) <= gap)
        };
        if cullable(&store.read()) {
            store.write().erase_keyframe(kf);
            culled += 1;
        }
    }
    culled
}

/// Seconds between the keyframes before and after `kf` in time (0 when it is the first or
/// the last: erasing it leaves no gap inside the chain).
fn gap_without(map: &Map, kf: KeyFrameId) -> f64 {
    let Some(t) = map.keyframe(kf).map(|k| k.frame().stamp) else {
        return 0.0;
    };
    let stamps = map.keyframes().map(|k| k.frame().stamp);
    let (before, after) = stamps.fold((None::<f64>, None::<f64>), |(b, a), s| {
        if s < t {
            (Some(b.map_or(s, |b| b.max(s))), a)
        } else if s > t {
            (b, Some(a.map_or(s, |a| a.min(s))))
        } else {
            (b, a)
        }
    });
    before.zip(after).map_or(0.0, |(b, a)| a - b)
}

/// Whether more than `redundancy` of the counted points of `kf` are seen elsewhere.
fn is_redundant(map: &Map, kf: KeyFrameId, close_depth_baselines: f64, redundancy: f64) -> bool {
    let Some(keyframe) = map.keyframe(kf) else {
        return false;
    };
    let frame = keyframe.frame();
    let close = close_depth_baselines * frame.baseline();
    let (mut counted, mut redundant) = (0usize, 0usize);
    for (i, mp) in keyframe.map_points().iter().enumerate() {
        let Some(point) = mp.and_then(|id| map.point(id)) else {
            continue;
        };
        // Keypoints without depth (monocular observations) count only in a monocular map.
        match frame.depth[i] {
            Some(z) if f64::from(z) <= close && z > 0.0 => {}
            None if frame.is_monocular() => {}
            _ => continue,
        }
        counted += 1;
        if point.observation_weight() <= MIN_OBSERVATION_WEIGHT {
            continue;
        }
        let level = keyframe.keypoints()[i].octave;
        let observers = point
            .observations()
            .iter()
            .filter(|(other, _)| **other != kf)
            .filter(|(other, index)| {
                map.keyframe(**other)
                    .and_then(|o| o.keypoints().get(**index))
                    .is_some_and(|k| k.octave <= level + 1)
            })
            .take(REDUNDANT_OBSERVERS)
            .count();
        if observers >= REDUNDANT_OBSERVERS {
            redundant += 1;
        }
    }
    counted > 0 && redundant as f64 > redundancy * counted as f64
}
