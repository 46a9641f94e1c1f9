//! Tracking against the reference keyframe without a pose prior (ORB-SLAM2's
//! `TrackReferenceKeyFrame`), for the frames where the constant-velocity prediction is missing
//! (the second frame, after a loss) or failed.
//!
//! Why it exists: a search by projection only finds a point within a few pixels of where the
//! predicted pose puts it. With no velocity the prediction is the last pose, and a camera that
//! moves fast (on KITTI 1 m and 2.5° of yaw per frame, 8 to 70 pixels of image motion) has its
//! true matches outside the window; the search then returns matches that agree with the wrong
//! (unmoved) prediction, and the pose optimisation confirms it. Matching by descriptor alone
//! finds the true correspondences wherever they are in the image, and the pose optimisation
//! from the last pose then converges to the true one.
//!
//! ORB-SLAM2 restricts the candidates of each keyframe point to the frame keypoints in the same
//! vocabulary node; the tracker has no vocabulary, so every frame keypoint is a candidate (the
//! ratio test is then against the second best of the whole frame, a stricter test). Only the
//! keyframe's keypoints that have a map point are searched.

use slam_optim::lie::Se3;
use slam_orb::matching::two_nearest;
use slam_orb::{RotationHistogram, TH_LOW};

use super::{Tracker, optimize};
use crate::frame::Frame;
use crate::map::{KeyFrame, Map};

/// Ratio of the best to the second-best distance (ORB-SLAM2's matcher of
/// `TrackReferenceKeyFrame`).
const NN_RATIO: f32 = 0.7;

/// Matches the map points of `kf`'s keypoints to the unmatched keypoints of `frame` by
/// descriptor: the nearest frame descriptor within [`TH_LOW`] and closer than [`NN_RATIO`]
/// times the second nearest, one keyframe point per frame keypoint (the closest), and only the
/// matches of the dominant rotations. Returns the number of matches.
pub(super) fn search_reference_keyframe(frame: &mut Frame, kf: &KeyFrame, map: &Map) -> usize {
    // (distance, keyframe keypoint) of the best claim on each frame keypoint.
    let mut claims: Vec<Option<(u32, usize)>> = vec![None; frame.len()];
    for (i, mp) in kf.map_points().iter().enumerate() {
        if mp.is_none_or(|id| map.point(id).is_none()) {
            continue;
        }
        let Some((j, best, second)) = two_nearest(&kf.descriptors()[i], &frame.descriptors) else {
            continue;
        };
        if best > TH_LOW || best as f32 >= NN_RATIO * second as f32 || frame.map_points[j].is_some()
        {
            continue;
        }
        if claims[j].is_none_or(|(d, _)| best < d) {
            claims[j] = Some((best, i));
        }
    }
    let mut histogram = RotationHistogram::new(RotationHistogram::DEFAULT_BINS);
    for (j, claim) in claims.iter().enumerate() {
        if let Some((_, i)) = claim {
            histogram.add(j, kf.keypoints()[*i].angle, frame.keypoints[j].angle);
        }
    }
    let kept = histogram.consistent();
    for &j in &kept {
        if let Some((_, i)) = claims[j] {
            frame.map_points[j] = kf.map_point(i);
            frame.outliers[j] = false;
        }
    }
    kept.len()
}

impl Tracker {
    /// ORB-SLAM2's `TrackReferenceKeyFrame`: the reference keyframe's points by descriptor,
    /// then a pose optimisation from the last pose `t_lw`. Whether enough matches and inliers
    /// remain (on failure the frame keeps no matches).
    pub(super) fn track_reference_keyframe(&self, frame: &mut Frame, map: &Map, t_lw: Se3) -> bool {
        frame.map_points.fill(None);
        frame.t_cw = Some(t_lw);
        let Some(kf) = self.reference.and_then(|r| map.keyframe(r)) else {
            return false;
        };
        let ok = search_reference_keyframe(frame, kf, map) >= self.config.min_reference_matches
            && optimize(frame, map, &self.config.pose) >= self.config.pose.min_inliers;
        if !ok {
            frame.map_points.fill(None);
        }
        ok
    }
}
