//! Relocalisation of a lost stereo / RGB-D frame (ORB-SLAM2's `Relocalization`): the keyframe
//! database's candidates for the frame's bag-of-words vector, each tried in turn by loop
//! closing's geometric check (BoW matches to the candidate's points, RANSAC on the 3-D pairs
//! the frame's depth gives, search by projection, pose optimisation) until one places the frame
//! with ORB-SLAM2's 50 inliers. The frame's depth makes the pairs 3-D, so Horn's closed form
//! stands in for EPnP here; a monocular frame will need EPnP.

use super::Tracker;
use crate::frame::Frame;
use crate::loop_closing::alignment::{Thresholds, align};
use crate::loop_closing::detection::relocalisation_candidates;
use crate::map::{Map, image_vectors};

/// ORB-SLAM2's relocalisation thresholds: 15 BoW matches, 10 RANSAC inliers (its PnP
/// solver's), 50 inliers after the search by projection; the candidate's ten best covisible
/// keyframes lend their points.
const THRESHOLDS: Thresholds = Thresholds {
    min_bow_matches: 15,
    min_ransac_inliers: 10,
    min_inliers: 50,
    neighbourhood: 10,
};

impl Tracker {
    /// Places the lost `frame` in the map by place recognition; whether it found a pose (then
    /// the frame has it and its matches).
    pub(super) fn relocalise(&self, frame: &mut Frame, map: &Map) -> bool {
        let Some(vocabulary) = &self.vocabulary else {
            return false;
        };
        let (bow, features) = image_vectors(vocabulary, &frame.descriptors);
        for candidate in relocalisation_candidates(map, &bow) {
            let seed = frame.id ^ candidate.0.rotate_left(32);
            if let Some(placed) = align(map, frame, &features, candidate, &THRESHOLDS, seed) {
                frame.t_cw = Some(placed.t_cw);
                frame.map_points.fill(None);
                frame.outliers.fill(false);
                for (index, point) in placed.matches {
                    frame.map_points[index] = Some(point);
                }
                return true;
            }
        }
        false
    }
}
