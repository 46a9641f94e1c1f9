//! Matching map points to a frame's keypoints by projection (ORB-SLAM2's `ORBmatcher::
//! SearchByProjection`, both overloads): from the previous frame with the motion model and a
//! rotation-consistency histogram, and from the local map with predicted scale levels.

use nalgebra::Vector3;
use slam_optim::lie::Se3;
use slam_orb::{RotationHistogram, TH_HIGH, hamming};

use crate::frame::Frame;
use crate::map::{Map, MapPoint, MapPointId};

/// Ratio of the best to the second-best distance on the same level (ORB-SLAM2's 0.8).
const NN_RATIO: f32 = 0.8;
/// Views closer to the mean viewing direction than this cosine search a smaller window.
const NEAR_MEAN_VIEW_COS: f64 = 0.998;

/// Where a map point falls in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The point.
    pub point: MapPointId,
    /// Pixel column.
    pub u: f64,
    /// Pixel row.
    pub v: f64,
    /// Column in the right image (`u − bf / z`).
    pub u_right: f64,
    /// Pyramid level predicted from the distance.
    pub level: u32,
    /// Cosine between the viewing ray and the point's mean viewing direction.
    pub view_cos: f64,
}

/// The projection of `p` into `frame` (pose `t_cw`) if it is in front, inside the image, within
/// its scale-invariance distances and seen within 60° of its mean viewing direction
/// (ORB-SLAM2's `isInFrustum` with `viewingCosLimit` 0.5).
pub fn in_frustum(frame: &Frame, t_cw: &Se3, p: &MapPoint) -> Option<Projection> {
    let pc = t_cw.act(p.position());
    if pc.z.is_nan() || pc.z <= 0.0 {
        return None;
    }
    let c = &frame.camera;
    let u = c.fx * pc.x / pc.z + c.cx;
    let v = c.fy * pc.y / pc.z + c.cy;
    if !frame.in_bounds(u, v) {
        return None;
    }
    let centre = t_cw.inverse_act(&Vector3::zeros());
    let po = p.position() - centre;
    let distance = po.norm();
    if distance < 0.8 * p.min_distance() || distance > 1.2 * p.max_distance() {
        return None;
    }
    let view_cos = po.dot(p.normal()) / distance;
    if view_cos < 0.5 {
        return None;
    }
    Some(Projection {
        point: p.id(),
        u,
        v,
        u_right: u - c.bf / pc.z,
        level: p.predict_level(distance, &frame.scale_factors),
        view_cos,
    })
}

/// Matches the map points of `last` into `current` (whose `t_cw` is the prediction), searching
/// `th · scale` pixels around each projection on levels consistent with the camera moving
/// forwards or backwards, keeping only matches of the dominant rotations. Returns the number of
/// new matches.
pub fn search_from_last_frame(current: &mut Frame, last: &Frame, map: &Map, th: f32) -> usize {
    let (Some(t_cw), Some(t_lw)) = (current.t_cw, last.t_cw) else {
        return 0;
    };
    let centre = t_cw.inverse_act(&Vector3::zeros());
    let t_lc = t_lw.act(&centre);
    // A monocular camera's motion along its axis is at an unknown scale: every level nearby.
    let baseline = current.baseline();
    let stereo = !current.is_monocular();
    let forward = stereo && t_lc.z > baseline;
    let backward = stereo && -t_lc.z > baseline;
    let bf = current.camera.bf;
    let mut histogram = RotationHistogram::new(RotationHistogram::DEFAULT_BINS);
    let mut matched = Vec::new();
    for (i, mp) in last.map_points.iter().enumerate() {
        let Some(id) = *mp else { continue };
        if last.outliers[i] {
            continue;
        }
        let Some(point) = map.point(id) else { continue };
        let pc = t_cw.act(point.position());
        if pc.z.is_nan() || pc.z <= 0.0 {
            continue;
        }
        let c = &current.camera;
        let u = c.fx * pc.x / pc.z + c.cx;
        let v = c.fy * pc.y / pc.z + c.cy;
        if !current.in_bounds(u, v) {
            continue;
        }
        let octave = last.keypoints[i].octave;
        let radius = th * last.scale_factors[octave as usize];
        let candidates = if forward {
            current
                .grid
                .features_in_area(u as f32, v as f32, radius, octave, None)
        } else if backward {
            current
                .grid
                .features_in_area(u as f32, v as f32, radius, 0, Some(octave))
        } else {
            current.grid.features_in_area(
                u as f32,
                v as f32,
                radius,
                octave.saturating_sub(1),
                Some(octave + 1),
            )
        };
        let u_right = u - bf / pc.z;
        let mut best = (TH_HIGH + 1, usize::MAX);
        for j in candidates {
            if current.map_points[j].is_some() {
                continue;
            }
            if let Some(ur) = current.u_right[j]
                && (u_right - f64::from(ur)).abs() > f64::from(radius)
            {
                continue;
            }
            let d = hamming(point.descriptor(), &current.descriptors[j]);
            if d < best.0 {
                best = (d, j);
            }
        }
        if best.0 <= TH_HIGH {
            current.map_points[best.1] = Some(id);
            current.outliers[best.1] = false;
            histogram.add(
                best.1,
                last.keypoints[i].angle,
                current.keypoints[best.1].angle,
            );
            matched.push(best.1);
        }
    }
    // Rotation consistency: the matches outside the three dominant bins are dropped.
    let kept = histogram.consistent();
    let mut found = 0;
    for j in matched {
        if kept.binary_search(&j).is_ok() {
            found += 1;
        } else {
            current.map_points[j] = None;
        }
    }
    found
}

/// Matches the projected local map points into `frame`, each within `th ·` (2.5 or 4 by viewing
/// angle) `· scale` pixels on its predicted level and the one below, with the ratio test between
/// the two best on the same level. Returns the number of new matches.
pub fn search_local_points(
    frame: &mut Frame,
    projections: &[Projection],
    map: &Map,
    th: f32,
) -> usize {
    let mut found = 0;
    for p in projections {
        let Some(point) = map.point(p.point) else {
            continue;
        };
        let base = if p.view_cos > NEAR_MEAN_VIEW_COS {
            2.5
        } else {
            4.0
        };
        let scale = frame
            .scale_factors
            .get(p.level as usize)
            .copied()
            .unwrap_or(1.0);
        let radius = base * th * scale;
        let candidates = frame.grid.features_in_area(
            p.u as f32,
            p.v as f32,
            radius,
            p.level.saturating_sub(1),
            Some(p.level),
        );
        let mut best = (u32::MAX, usize::MAX, 0u32);
        let mut second = (u32::MAX, 0u32);
        for j in candidates {
            if frame.map_points[j].is_some() {
                continue;
            }
            if let Some(ur) = frame.u_right[j]
                && (p.u_right - f64::from(ur)).abs() > f64::from(radius)
            {
                continue;
            }
            let d = hamming(point.descriptor(), &frame.descriptors[j]);
            let level = frame.keypoints[j].octave;
            if d < best.0 {
                second = (best.0, best.2);
                best = (d, j, level);
            } else if d < second.0 {
                second = (d, level);
            }
        }
        if best.0 > TH_HIGH {
            continue;
        }
        if best.2 == second.1 && second.0 != u32::MAX && best.0 as f32 > NN_RATIO * second.0 as f32
        {
            continue;
        }
        frame.map_points[best.1] = Some(p.point);
        frame.outliers[best.1] = false;
        found += 1;
    }
    found
}
