//! The keypoint matches a monocular start is tried on (ORB-SLAM2's
//! `SearchForInitialization`): before there is a map, each keypoint of the reference frame is
//! searched for among the current frame's keypoints of the same pyramid level within a window
//! around its own position.
//!
//! ORB-SLAM2 matches only the level-0 keypoints, from an extractor of twice the features that
//! it runs until the map starts; with one extractor, level 0 holds a sixth of the keypoints
//! (measured on the simulated indoor-easy: 100–130 matches between consecutive frames, too
//! few to keep a reference long enough for parallax), so every level takes part here, each
//! match on its own level as the initialiser weighs it.

use slam_orb::{RotationHistogram, TH_LOW, hamming};

use crate::frame::Frame;

/// Best distance over second best above which a match is ambiguous (ORB-SLAM2's 0.9 here).
const NN_RATIO: f32 = 0.9;

/// Matches `(reference index, current index)` of the keypoints of `reference` and `current` on
/// the same level within `window` pixels of each other: the nearest descriptor within
/// [`TH_LOW`], clearly better than the second, each current keypoint matched once (to its
/// best), and only the matches of the three dominant rotations kept.
pub fn search_for_initialisation(
    reference: &Frame,
    current: &Frame,
    window: f32,
) -> Vec<(usize, usize)> {
    // For each current keypoint, its best reference keypoint and distance so far.
    let mut best_of_current: Vec<Option<(usize, u32)>> = vec![None; current.len()];
    for (i, kp) in reference.keypoints.iter().enumerate() {
        let level = kp.octave;
        let candidates = current
            .grid
            .features_in_area(kp.x, kp.y, window, level, Some(level));
        let (mut best, mut second) = ((u32::MAX, usize::MAX), u32::MAX);
        for j in candidates {
            let d = hamming(&reference.descriptors[i], &current.descriptors[j]);
            if d < best.0 {
                second = best.0;
                best = (d, j);
            } else if d < second {
                second = d;
            }
        }
        let taken = best.1 != usize::MAX
            && best_of_current[best.1].is_some_and(|(_, other)| other <= best.0);
        if best.0 <= TH_LOW && (best.0 as f32) < NN_RATIO * second as f32 && !taken {
            best_of_current[best.1] = Some((i, best.0));
        }
    }
    let mut histogram = RotationHistogram::new(RotationHistogram::DEFAULT_BINS);
    let mut matches = Vec::new();
    for (j, m) in best_of_current.iter().enumerate() {
        if let Some((i, _)) = m {
            histogram.add(j, reference.keypoints[*i].angle, current.keypoints[j].angle);
            matches.push((*i, j));
        }
    }
    let kept = histogram.consistent();
    matches.retain(|(_, j)| kept.binary_search(j).is_ok());
    matches
}
