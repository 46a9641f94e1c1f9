//! Where a frame with depth is in an older part of the map (the geometric check of a loop
//! candidate, ORB-SLAM2's `ComputeSim3` for a stereo / RGB-D map, where the scale is known):
//! its keypoints matched by bag of words to the candidate keyframe's points, a rigid transform
//! from the matched 3-D points by RANSAC (Horn's closed form on three pairs, slam-optim's
//! Umeyama), then the points of the candidate's neighbourhood searched by projection from that
//! pose and the pose optimised on all of them. The pose is the frame's `T_cw` in the old
//! part's coordinates: a loop's correction.

use std::collections::BTreeSet;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slam_optim::align::umeyama;
use slam_optim::lie::Se3;
use slam_optim::pose_only::PoseOnlyOptions;
use slam_orb::bow::FeatureVector;
use slam_orb::{BruteForceMatcher, RotationHistogram, TH_LOW};

use crate::frame::Frame;
use crate::local_mapping::fusion::distinct_points_of;
use crate::map::{KeyFrameId, Map, MapPointId};
use crate::matcher::search_local_points;
use crate::tracking::{optimize, project};

/// Ratio of the best to the second-best descriptor distance of the BoW matches (ORB-SLAM2's
/// loop closing matcher: 0.75).
const NN_RATIO: f32 = 0.75;
/// χ² gates of a RANSAC inlier at one pixel of its level (ORB-SLAM2's 9.210 for two
/// dimensions; a stereo observation also checks its right column at 7.815 per three).
const CHI2_PIXEL: f64 = 9.210;
/// RANSAC hypotheses (ORB-SLAM2's `Sim3Solver` runs up to 300).
const RANSAC_ITERATIONS: usize = 300;
/// Window factor of the search by projection (the tracker's local-map search uses 1; the
/// first loop pose is off by the RANSAC's error).
pub(super) const SEARCH_WINDOW: f32 = 3.0;

/// What a placement needs: matches by bag of words, RANSAC inliers, final inliers, and how many
/// of the candidate's covisible keyframes lend their points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Thresholds {
    pub(crate) min_bow_matches: usize,
    pub(crate) min_ransac_inliers: usize,
    pub(crate) min_inliers: usize,
    pub(crate) neighbourhood: usize,
}

/// A frame placed in the map by a candidate keyframe.
#[derive(Debug, Clone)]
pub(crate) struct Alignment {
    /// The candidate keyframe.
    pub(crate) keyframe: KeyFrameId,
    /// The frame's `T_cw` in the map.
    pub(crate) t_cw: Se3,
    /// The frame's keypoints and the map points they see there, inliers of the final pose.
    pub(crate) matches: Vec<(usize, MapPointId)>,
}

/// Places `frame` (bag-of-words features `features`, a stereo or RGB-D frame) by the map
/// points of `candidate` and its neighbours; `None` when the matches, the RANSAC inliers or the
/// final inliers are fewer than `config` asks. `seed` makes the RANSAC repeatable.
pub(crate) fn align(
    map: &Map,
    frame: &Frame,
    features: &FeatureVector,
    candidate: KeyFrameId,
    config: &Thresholds,
    seed: u64,
) -> Option<Alignment> {
    let pairs = bow_matches(map, frame, features, candidate);
    if pairs.len() < config.min_bow_matches {
        return None;
    }
    let (t_cw, inliers) = ransac(map, frame, &pairs, seed)?;
    if inliers.len() < config.min_ransac_inliers {
        return None;
    }
    let mut placed = frame.clone();
    placed.map_points.fill(None);
    placed.outliers.fill(false);
    placed.t_cw = Some(t_cw);
    for &k in &inliers {
        placed.map_points[pairs[k].0] = Some(pairs[k].1);
    }
    let options = PoseOnlyOptions::default();
    optimize(&mut placed, map, &options);
    let points = loop_points(map, candidate, config.neighbourhood);
    let projections = project(map, &placed, &points);
    search_local_points(&mut placed, &projections, map, SEARCH_WINDOW);
    let inliers = optimize(&mut placed, map, &options);
    if inliers < config.min_inliers {
        return None;
    }
    let matches = placed
        .map_points
        .iter()
        .enumerate()
        .filter_map(|(i, p)| Some((i, (*p)?)))
        .collect();
    Some(Alignment {
        keyframe: candidate,
        t_cw: placed.t_cw?,
        matches,
    })
}

/// The points of `candidate` and its `neighbourhood` best covisible keyframes, each once: the
/// old side of a loop.
pub(super) fn loop_points(
    map: &Map,
    candidate: KeyFrameId,
    neighbourhood: usize,
) -> Vec<MapPointId> {
    let neighbours = map.covisibility().best_covisible(candidate, neighbourhood);
    distinct_points_of(map, std::iter::once(candidate).chain(neighbours))
}

/// The frame's keypoints with depth matched by bag of words to the points of `candidate`
/// (one frame keypoint per point, the dominant rotations only): `(keypoint, point)`.
fn bow_matches(
    map: &Map,
    frame: &Frame,
    features: &FeatureVector,
    candidate: KeyFrameId,
) -> Vec<(usize, MapPointId)> {
    let (Some(kf), Some(theirs)) = (
        map.keyframe(candidate),
        map.database().and_then(|d| d.features(candidate)),
    ) else {
        return Vec::new();
    };
    let matcher = BruteForceMatcher {
        ratio: Some(NN_RATIO),
        cross_check: true,
        max_distance: TH_LOW,
        parallel: false,
    };
    let matches =
        features.match_descriptors(&frame.descriptors, theirs, kf.descriptors(), &matcher);
    let mut histogram = RotationHistogram::new(RotationHistogram::DEFAULT_BINS);
    let mut claimed = BTreeSet::new();
    let mut pairs = Vec::new();
    for m in matches {
        let Some(point) = kf
            .map_point(m.train_idx)
            .filter(|p| map.point(*p).is_some())
        else {
            continue;
        };
        if frame.point_in_camera(m.query_idx).is_none() || !claimed.insert(point) {
            continue;
        }
        histogram.add(
            pairs.len(),
            kf.keypoints()[m.train_idx].angle,
            frame.keypoints[m.query_idx].angle,
        );
        pairs.push((m.query_idx, point));
    }
    let kept: BTreeSet<usize> = histogram.consistent().into_iter().collect();
    pairs
        .into_iter()
        .enumerate()
        .filter(|(k, _)| kept.contains(k))
        .map(|(_, p)| p)
        .collect()
}

/// The rigid `T_cw` with the most pairs reprojecting within the χ² gates, from minimal
/// samples of three, refitted on its inliers: `(T_cw, inlier indices into pairs)`.
fn ransac(
    map: &Map,
    frame: &Frame,
    pairs: &[(usize, MapPointId)],
    seed: u64,
) -> Option<(Se3, Vec<usize>)> {
    let (world, camera): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) = pairs
        .iter()
        .filter_map(|&(i, p)| Some((*map.point(p)?.position(), frame.point_in_camera(i)?)))
        .unzip();
    if world.len() != pairs.len() || pairs.len() < 3 {
        return None;
    }
    let fit = |sample: &[usize]| -> Option<Se3> {
        let w: Vec<_> = sample.iter().map(|&k| world[k]).collect();
        let c: Vec<_> = sample.iter().map(|&k| camera[k]).collect();
        let s = umeyama(&w, &c, false).ok()?;
        Some(Se3::new(s.rotation, s.translation))
    };
    let inliers_of = |t_cw: &Se3| -> Vec<usize> {
        (0..pairs.len())
            .filter(|&k| reprojects(frame, pairs[k].0, &t_cw.act(&world[k])))
            .collect()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Vec<usize> = Vec::new();
    for _ in 0..RANSAC_ITERATIONS {
        let a = rng.random_range(0..pairs.len());
        let b = rng.random_range(0..pairs.len());
        let c = rng.random_range(0..pairs.len());
        if a == b || b == c || a == c {
            continue;
        }
        let Some(t_cw) = fit(&[a, b, c]) else {
            continue;
        };
        let inliers = inliers_of(&t_cw);
        if inliers.len() > best.len() {
            best = inliers;
        }
    }
    let t_cw = fit(&best)?;
    let inliers = inliers_of(&t_cw);
    Some((t_cw, inliers))
}

/// Whether the point at `pc` (camera coordinates) reprojects onto keypoint `i` within the χ²
/// gates of its level.
fn reprojects(frame: &Frame, i: usize, pc: &Vector3<f64>) -> bool {
    if pc.z <= 0.0 {
        return false;
    }
    let c = &frame.camera;
    let k = &frame.keypoints[i];
    let u = c.fx * pc.x / pc.z + c.cx;
    let v = c.fy * pc.y / pc.z + c.cy;
    let s = f64::from(frame.scale_factors[k.octave as usize]);
    let (du, dv) = (u - f64::from(k.x), v - f64::from(k.y));
    if du * du + dv * dv > CHI2_PIXEL * s * s {
        return false;
    }
    frame.u_right[i].is_none_or(|ur| {
        let dr = u - c.bf / pc.z - f64::from(ur);
        dr * dr <= CHI2_PIXEL * s * s
    })
}
