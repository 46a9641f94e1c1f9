//! The loop pose refined over the new keyframe's covisible window (as ORB-SLAM3 refines a
//! loop with the matches of the keyframe's neighbours): one keyframe's view of the old map
//! leaves a rotation and a sideways translation nearly interchangeable when its points are far
//! and in one direction (7 cm against 0.7° measured on a simulated wall 6 m away); the
//! neighbours, which keep their poses relative to the keyframe, see the old points from other
//! places and directions and pin the pose down. One rigid correction moves the whole window:
//! the keyframe's `T_wc` is the only variable, each neighbour observing through its fixed
//! pose relative to it.

use std::collections::{BTreeMap, BTreeSet};

use slam_optim::lie::{LieGroup, Se3};
use slam_optim::pose_only::{
    PoseObservation, PoseOnlyOptions, RigCamera, RigObservation, optimize_rig_pose,
};

use super::LoopClosingConfig;
use super::alignment::{Alignment, SEARCH_WINDOW, loop_points};
use crate::local_mapping::triangulation::{CHI2_MONO, CHI2_STEREO};
use crate::map::{KeyFrameId, Map, MapPointId};
use crate::matcher::search_local_points;
use crate::tracking::project;

/// Solver iterations of each of the two rounds (before and after dropping the outliers).
const ITERATIONS: usize = 10;

/// One match of a window keyframe to an old point.
struct WindowMatch {
    /// `T_ic`: the window keyframe relative to the new one.
    t_ic: Se3,
    keyframe: KeyFrameId,
    index: usize,
    point: MapPointId,
}

/// `alignment` of keyframe `kf` (of map `current`) refined over `kf` and its best covisible
/// neighbours: the old points (of map `old`: `current` itself for a loop, a map set aside for
/// a merge) searched by projection in each from the alignment's pose, then `kf`'s pose
/// optimised on all matches; `None` with fewer inliers than `config.min_inliers`.
pub(super) fn refine(
    current: &Map,
    old: &Map,
    kf: KeyFrameId,
    alignment: &Alignment,
    config: &LoopClosingConfig,
) -> Option<Alignment> {
    let t_cw_old = *current.keyframe(kf)?.t_cw();
    let t_wc_old = t_cw_old.inverse();
    let points = loop_points(old, alignment.keyframe, config.neighbourhood);
    let mut matches: Vec<WindowMatch> = alignment
        .matches
        .iter()
        .map(|&(index, point)| WindowMatch {
            t_ic: Se3::identity(),
            keyframe: kf,
            index,
            point,
        })
        .collect();
    let window: BTreeSet<KeyFrameId> = current
        .covisibility()
        .best_covisible(kf, config.neighbourhood)
        .into_iter()
        .collect();
    for &k in &window {
        let Some(keyframe) = current.keyframe(k) else {
            continue;
        };
        let t_ic = keyframe.t_cw().compose(&t_wc_old);
        let mut frame = keyframe.frame().clone();
        frame.map_points.fill(None);
        frame.outliers.fill(false);
        frame.t_cw = Some(t_ic.compose(&alignment.t_cw));
        let projections = project(old, &frame, &points);
        search_local_points(&mut frame, &projections, old, SEARCH_WINDOW);
        for (index, point) in frame.map_points.iter().enumerate() {
            if let Some(point) = point {
                matches.push(WindowMatch {
                    t_ic,
                    keyframe: k,
                    index,
                    point: *point,
                });
            }
        }
    }
    let (t_cw, inliers) = optimise(current, old, &matches, &alignment.t_cw)?;
    if inliers.iter().filter(|i| **i).count() < config.min_inliers {
        return None;
    }
    let matches = matches
        .iter()
        .zip(&inliers)
        .filter(|(m, inlier)| **inlier && m.keyframe == kf)
        .map(|(m, _)| (m.index, m.point))
        .collect();
    Some(Alignment {
        keyframe: alignment.keyframe,
        t_cw,
        matches,
    })
}

/// The new keyframe's `T_cw` from `initial` on the window's matches (the old points fixed,
/// the window a rig around the keyframe: slam-optim's pose-only optimisation of a rig),
/// Huber-weighted, in two rounds with the outliers of the first dropped; the pose and which
/// matches are inliers.
fn optimise(
    current: &Map,
    old: &Map,
    matches: &[WindowMatch],
    initial: &Se3,
) -> Option<(Se3, Vec<bool>)> {
    let mut rig: Vec<RigCamera> = Vec::new();
    let mut camera_of: BTreeMap<KeyFrameId, usize> = BTreeMap::new();
    let mut observations = Vec::with_capacity(matches.len());
    let mut used = Vec::with_capacity(matches.len());
    for (k, m) in matches.iter().enumerate() {
        let (Some(keyframe), Some(point)) = (current.keyframe(m.keyframe), old.point(m.point))
        else {
            continue;
        };
        let camera = *camera_of.entry(m.keyframe).or_insert_with(|| {
            rig.push(RigCamera {
                camera: *keyframe.camera(),
                t_ic: m.t_ic,
            });
            rig.len() - 1
        });
        let (measurement, information) = keyframe.frame().measurement(m.index);
        observations.push(RigObservation {
            camera,
            observation: PoseObservation {
                point: *point.position(),
                measurement,
                information,
            },
        });
        used.push(k);
    }
    let options = PoseOnlyOptions {
        rounds: 2,
        iterations_per_round: ITERATIONS,
        chi2_mono: CHI2_MONO,
        chi2_stereo: CHI2_STEREO,
        robust_rounds: 2,
        min_inliers: 0,
    };
    let result = optimize_rig_pose(&rig, initial, &observations, &options);
    if !result.pose.translation.iter().all(|x| x.is_finite()) {
        return None;
    }
    let mut inliers = vec![false; matches.len()];
    for (&k, inlier) in used.iter().zip(&result.inliers) {
        inliers[k] = *inlier;
    }
    Some((result.pose, inliers))
}
