//! New points between keyframes (ORB-SLAM2's `CreateNewMapPoints`): the keypoints of a new
//! keyframe that have no point yet (far, or without a stereo match) are matched to those of
//! its best covisible keyframes along the epipolar lines, triangulated, and kept when both
//! views agree (in front, reprojection within the χ² gate, distances consistent with the
//! pyramid levels).

use nalgebra::{Matrix3, Vector2, Vector3};
use slam_optim::camera::{Information, Measurement, StereoPinhole, residual};
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::{RotationHistogram, TH_LOW, hamming};

use super::{LocalMappingConfig, MONOCULAR_NEIGHBOURS};
use crate::frame::Frame;
use crate::geometry::{fundamental, triangulate as triangulate_rays};
use crate::map::{KeyFrame, KeyFrameId, Map, MapPointId, MapStore};

/// χ² at 95 % of a monocular (2 dof) and a stereo (3 dof) reprojection.
pub(crate) const CHI2_MONO: f64 = 5.991;
/// See [`CHI2_MONO`].
pub(crate) const CHI2_STEREO: f64 = 7.815;
/// χ² at 95 % of 1 dof: a match must lie this close to its epipolar line (in σ²).
const CHI2_EPIPOLAR: f64 = 3.84;
/// A monocular pair of keyframes closer than this fraction of the scene's depth triangulates
/// nothing (ORB-SLAM2's 0.01).
const MIN_MONOCULAR_BASELINE_DEPTHS: f64 = 0.01;
/// Rays closer than this cosine have too little parallax for a monocular triangulation.
const MIN_PARALLAX_COS: f64 = 0.9998;

/// Triangulates new points from keyframe `kf` against its `config.triangulation_neighbours`
/// best covisible keyframes; the points made. Each neighbour's search only reads the map, so
/// tracking goes on meanwhile; the map is written only to add its points (local mapping is
/// the map's one writer while it maps a keyframe, so what the search read still holds).
pub(super) fn triangulate(
    store: &MapStore,
    kf: KeyFrameId,
    config: &LocalMappingConfig,
) -> Vec<MapPointId> {
    let neighbours = {
        let map = store.read();
        let monocular = map.keyframe(kf).is_some_and(|k| k.frame().is_monocular());
        let n = config.triangulation_neighbours * if monocular { MONOCULAR_NEIGHBOURS } else { 1 };
        map.covisibility().best_covisible(kf, n)
    };
    let mut made = Vec::new();
    for other in neighbours {
        let points = new_points(&store.read(), kf, other);
        if points.is_empty() {
            continue;
        }
        let mut map = store.write();
        for (i1, i2, position) in points {
            if let Some(mp) = map.add_point(position, kf, i1) {
                map.add_observation(mp, other, i2);
                made.push(mp);
            }
        }
    }
    made
}

/// The points keyframes `kf` and `other` can add: `(index in kf, index in other, position)`
/// of each checked match of their keypoints without a point.
fn new_points(map: &Map, kf: KeyFrameId, other: KeyFrameId) -> Vec<(usize, usize, Vector3<f64>)> {
    let (Some(k1), Some(k2)) = (map.keyframe(kf), map.keyframe(other)) else {
        return Vec::new();
    };
    // Too short a baseline for depth: the neighbour's own stereo sees better; a monocular
    // pair, under 1 % of the neighbour's median depth (ORB-SLAM2).
    let baseline = (k2.centre() - k1.centre()).norm();
    let too_short = if k2.frame().is_monocular() {
        let points = k2.map_points().iter().flatten().copied();
        map.median_depth(k2.t_cw(), points)
            .is_none_or(|z| baseline < MIN_MONOCULAR_BASELINE_DEPTHS * z)
    } else {
        baseline < k2.frame().baseline()
    };
    if too_short {
        return Vec::new();
    }
    search_for_triangulation(k1, k2)
        .into_iter()
        .filter_map(|(i1, i2)| Some((i1, i2, checked_point(k1, i1, k2, i2)?)))
        .collect()
}

/// The intrinsic matrix of a frame's pinhole.
pub(crate) fn intrinsics(frame: &Frame) -> Matrix3<f64> {
    let c = &frame.camera;
    Matrix3::new(c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0)
}

/// Matches of the keypoints without a point of `k1` and `k2` (ORB-SLAM2's
/// `SearchForTriangulation`, here without a vocabulary: every pair is first tested against the
/// epipolar line, which is cheap, and only the pairs on it compare descriptors): the best
/// descriptor within `TH_LOW` of each keypoint of `k1`, each keypoint of `k2` used once,
/// rotation-consistent. Pairs without depth in either view must also lie away from the epipole,
/// where depth is unobservable. `(index in k1, index in k2)`.
fn search_for_triangulation(k1: &KeyFrame, k2: &KeyFrame) -> Vec<(usize, usize)> {
    let (f1, f2) = (k1.frame(), k2.frame());
    let f21 = fundamental(k1.t_cw(), &intrinsics(f1), k2.t_cw(), &intrinsics(f2));
    // The epipole: the centre of k1 seen by k2.
    let c1_in_2 = k2.t_cw().act(&k1.centre());
    let epipole = (c1_in_2.z > 0.0).then(|| {
        let c = &f2.camera;
        Vector2::new(
            c.fx * c1_in_2.x / c1_in_2.z + c.cx,
            c.fy * c1_in_2.y / c1_in_2.z + c.cy,
        )
    });
    let free2: Vec<usize> = (0..f2.len())
        .filter(|&i| k2.map_point(i).is_none())
        .collect();
    let mut taken = vec![false; f2.len()];
    let mut matches: Vec<(usize, usize)> = Vec::new();
    let mut histogram = RotationHistogram::new(RotationHistogram::DEFAULT_BINS);
    for i1 in (0..f1.len()).filter(|&i| k1.map_point(i).is_none()) {
        let kp1 = &f1.keypoints[i1];
        let line = f21 * Vector3::new(f64::from(kp1.x), f64::from(kp1.y), 1.0);
        let norm2 = line.x * line.x + line.y * line.y;
        if norm2 <= 0.0 || !norm2.is_finite() {
            continue;
        }
        let stereo1 = f1.depth[i1].is_some();
        let mut best = (TH_LOW + 1, usize::MAX);
        for &i2 in &free2 {
            if taken[i2] {
                continue;
            }
            let kp2 = &f2.keypoints[i2];
            let (x2, y2) = (f64::from(kp2.x), f64::from(kp2.y));
            let distance = line.x * x2 + line.y * y2 + line.z;
            let sigma = f64::from(f2.scale_factors[kp2.octave as usize]);
            if distance * distance > CHI2_EPIPOLAR * sigma * sigma * norm2 {
                continue;
            }
            if !stereo1
                && f2.depth[i2].is_none()
                && let Some(e) = epipole
            {
                let near = 100.0 * sigma;
                if (x2 - e.x).powi(2) + (y2 - e.y).powi(2) < near * near {
                    continue;
                }
            }
            let d = hamming(&f1.descriptors[i1], &f2.descriptors[i2]);
            if d < best.0 {
                best = (d, i2);
            }
        }
        if best.0 <= TH_LOW {
            taken[best.1] = true;
            histogram.add(matches.len(), kp1.angle, f2.keypoints[best.1].angle);
            matches.push((i1, best.1));
        }
    }
    histogram
        .consistent()
        .into_iter()
        .filter_map(|m| matches.get(m).copied())
        .collect()
}

/// The point of match `(i1, i2)`, when it passes ORB-SLAM2's checks: triangulated from the
/// rays when they have more parallax than the stereo depths (and enough for a monocular
/// triangulation when neither view has depth), else unprojected from the depth with the most
/// parallax; in front of both cameras; reprojected within the χ² gate of its level in both;
/// its distances to the two centres in the ratio of the two pyramid levels.
fn checked_point(k1: &KeyFrame, i1: usize, k2: &KeyFrame, i2: usize) -> Option<Vector3<f64>> {
    let (f1, f2) = (k1.frame(), k2.frame());
    let (kp1, kp2) = (&f1.keypoints[i1], &f2.keypoints[i2]);
    let unit = |f: &Frame, k: &slam_orb::KeyPoint| {
        let c = &f.camera;
        Vector2::new(
            (f64::from(k.x) - c.cx) / c.fx,
            (f64::from(k.y) - c.cy) / c.fy,
        )
    };
    let (x1, x2) = (unit(f1, kp1), unit(f2, kp2));
    let ray =
        |t_cw: &Se3, x: &Vector2<f64>| t_cw.rotation.inverse().act(&Vector3::new(x.x, x.y, 1.0));
    let (r1, r2) = (ray(k1.t_cw(), &x1), ray(k2.t_cw(), &x2));
    let cos_rays = r1.dot(&r2) / (r1.norm() * r2.norm());
    let stereo_cos = |f: &Frame, i: usize| {
        f.depth[i].map_or(2.0, |z| {
            (2.0 * (f.baseline() / 2.0).atan2(f64::from(z))).cos()
        })
    };
    let (cos1, cos2) = (stereo_cos(f1, i1), stereo_cos(f2, i2));
    let (stereo1, stereo2) = (f1.depth[i1].is_some(), f2.depth[i2].is_some());
    let position = if cos_rays < cos1.min(cos2)
        && cos_rays > 0.0
        && (stereo1 || stereo2 || cos_rays < MIN_PARALLAX_COS)
    {
        triangulate_rays(&x1, k1.t_cw(), &x2, k2.t_cw())?
    } else if stereo1 && cos1 < cos2 {
        f1.point_in_world(i1)?
    } else if stereo2 && cos2 < cos1 {
        f2.point_in_world(i2)?
    } else {
        return None;
    };
    if !reprojects(k1, i1, &position) || !reprojects(k2, i2, &position) {
        return None;
    }
    let distance1 = (position - k1.centre()).norm();
    let distance2 = (position - k2.centre()).norm();
    if distance1 <= 0.0 || distance2 <= 0.0 {
        return None;
    }
    let scale = |f: &Frame, level: u32| f64::from(f.scale_factors[level as usize]);
    let ratio_distance = distance2 / distance1;
    let ratio_octave = scale(f1, kp1.octave) / scale(f2, kp2.octave);
    let factor = 1.5 * f1.scale_factors.get(1).map_or(1.2, |s| f64::from(*s));
    (ratio_distance * factor >= ratio_octave && ratio_distance <= ratio_octave * factor)
        .then_some(position)
}

/// Whether `position` is in front of keyframe `kf` and reprojects onto its keypoint `index`
/// within the χ² gate of the keypoint's level (monocular, or stereo with the right column).
pub(crate) fn reprojects(kf: &KeyFrame, index: usize, position: &Vector3<f64>) -> bool {
    let (measurement, information) = kf.frame().measurement(index);
    within_gate(kf.camera(), kf.t_cw(), position, &measurement, information)
}

/// Whether `position` is in front of the camera at `t_cw` and its projection lies within the
/// χ² gate (monocular or stereo) of `measurement` weighted by `information` (1/σ²).
pub(crate) fn within_gate(
    camera: &StereoPinhole,
    t_cw: &Se3,
    position: &Vector3<f64>,
    measurement: &Measurement,
    information: Information,
) -> bool {
    let gate = match measurement {
        Measurement::Mono(_) => CHI2_MONO,
        Measurement::Stereo(_) => CHI2_STEREO,
    };
    residual(camera, &t_cw.act(position), measurement)
        .is_some_and(|r| information.chi2(measurement, &r) <= gate)
}
