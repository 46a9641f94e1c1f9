//! Keyframe insertion (ORB-SLAM2's `ProcessNewKeyFrame` with the point creation of its
//! `CreateNewKeyFrame`): the keyframe joins the map with the points tracking matched, and its
//! keypoints with depth make new points; a monocular start inserts its two keyframes and
//! their points.

use crate::frame::Frame;
use crate::map::{KeyFrameId, Map, MapPointId};
use crate::tracking::{KeyFrameRequest, MonocularMapStart, RECALIBRATION_PIXELS};

/// How keyframes make points from depth.
pub(super) struct Settings {
    /// Points closer than this many baselines are "close".
    pub close_depth_baselines: f64,
    /// Whether every keypoint with depth makes a point, not only the close ones.
    pub far_points: bool,
}

/// What an insertion added.
pub(super) struct Inserted {
    /// The request's keyframe.
    pub keyframe: KeyFrameId,
    /// The points made.
    pub made: Vec<MapPointId>,
    /// A monocular start's first keyframe, of its reference frame.
    pub monocular_reference: Option<KeyFrameId>,
}

impl Inserted {
    fn one(keyframe: KeyFrameId, made: Vec<MapPointId>) -> Self {
        Self {
            keyframe,
            made,
            monocular_reference: None,
        }
    }
}

/// Adds the request's keyframe and its new points (the map's keyframes first take the
/// disparity offset tracking corrected the frame by, where theirs is more than
/// `RECALIBRATION_PIXELS` away): for the map's first keyframe a point of
/// every keypoint with depth; later, of the unmatched keypoints with depth, all of them with
/// `far_points`, else the close ones and at least the 100 nearest. The keyframe and the points
/// made; `None` when the frame has no pose, or was tracked in a map that tracking has set aside
/// since (the atlas's new map is not that frame's).
pub(super) fn insert(
    map: &mut Map,
    request: &KeyFrameRequest,
    settings: &Settings,
) -> Option<Inserted> {
    if request.map != map.id() {
        return None;
    }
    let frame = &request.frame;
    if let Some(offset) = frame.disparity_offset {
        map.set_disparity_offset(offset, RECALIBRATION_PIXELS);
    }
    if let Some(start) = &request.monocular_start {
        let (first, second, made) = insert_monocular_start(map, frame, start)?;
        return Some(Inserted {
            keyframe: second,
            made,
            monocular_reference: Some(first),
        });
    }
    let kf = map.add_keyframe(frame)?;
    let mut made = Vec::new();
    if request.first {
        for i in 0..frame.len() {
            if let Some(p) = frame.point_in_world(i) {
                made.extend(map.add_point(p, kf, i));
            }
        }
        return Some(Inserted::one(kf, made));
    }
    let close = settings.close_depth_baselines * frame.baseline();
    let mut by_depth: Vec<(f32, usize)> = frame
        .depth
        .iter()
        .enumerate()
        .filter_map(|(i, z)| z.map(|z| (z, i)))
        .collect();
    by_depth.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (rank, (z, i)) in by_depth.into_iter().enumerate() {
        if frame.map_points[i].is_none()
            && let Some(p) = frame.point_in_world(i)
        {
            made.extend(map.add_point(p, kf, i));
        }
        if !settings.far_points && f64::from(z) > close && rank >= 100 {
            break;
        }
    }
    Some(Inserted::one(kf, made))
}

/// The two keyframes of a monocular start (ORB-SLAM2's `CreateInitialMapMonocular`): the
/// reference frame's, which makes the start's points, then `current`'s, which sees them. The
/// two keyframes and the points; `None` when a frame has no pose.
fn insert_monocular_start(
    map: &mut Map,
    current: &Frame,
    start: &MonocularMapStart,
) -> Option<(KeyFrameId, KeyFrameId, Vec<MapPointId>)> {
    let first = map.add_keyframe(&start.reference)?;
    let mut current = current.clone();
    current.t_cw?;
    let mut made = Vec::new();
    for &(i_reference, i_current, p_w) in &start.points {
        let Some(slot) = current.map_points.get_mut(i_current) else {
            continue;
        };
        if let Some(mp) = map.add_point(p_w, first, i_reference) {
            *slot = Some(mp);
            made.push(mp);
        }
    }
    let second = map.add_keyframe(&current)?;
    Some((first, second, made))
}
