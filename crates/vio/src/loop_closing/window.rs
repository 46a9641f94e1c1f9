//! The loop pose refined over the new keyframe's covisible window (as ORB-SLAM3 refines a
//! loop with the matches of the keyframe's neighbours): one keyframe's view of the old map
//! leaves a rotation and a sideways translation nearly interchangeable when its points are far
//! and in one direction (7 cm against 0.7° measured on a simulated wall 6 m away); the
//! neighbours, which keep their poses relative to the keyframe, see the old points from other
//! places and directions and pin the pose down. One rigid correction moves the whole window:
//! the keyframe's `T_wc` is the only variable, each neighbour observing through its fixed
//! pose relative to it.

use std::collections::BTreeSet;

use slam_optim::factors::BodyReprojection;
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::robust::RobustKernel;
use slam_optim::{FactorGraph, Solver, SolverOptions};

use super::LoopClosingConfig;
use super::alignment::{Alignment, SEARCH_WINDOW, loop_points};
use crate::local_mapping::triangulation::{CHI2_MONO, CHI2_STEREO, within_gate as within_gate_of};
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

/// The new keyframe's `T_cw` from `initial` on the window's matches (the old points fixed),
/// Huber-weighted, in two rounds with the outliers of the first dropped; the pose and which
/// matches are inliers.
fn optimise(
    current: &Map,
    old: &Map,
    matches: &[WindowMatch],
    initial: &Se3,
) -> Option<(Se3, Vec<bool>)> {
    let mut inliers = vec![true; matches.len()];
    let mut t_cw = *initial;
    for _round in 0..2 {
        let mut graph = FactorGraph::new();
        let t_wc = graph.add_variable(t_cw.inverse());
        let mut used = Vec::new();
        for (m, _) in matches.iter().zip(&inliers).filter(|(_, inlier)| **inlier) {
            let (Some(keyframe), Some(point)) = (current.keyframe(m.keyframe), old.point(m.point))
            else {
                continue;
            };
            let (measurement, information) = keyframe.frame().measurement(m.index);
            let p = graph.add_variable(*point.position());
            graph.fix(p);
            let t_bc = m.t_ic.inverse();
            let gate = if keyframe.frame().u_right[m.index].is_some() {
                CHI2_STEREO
            } else {
                CHI2_MONO
            };
            let factor =
                BodyReprojection::new(t_wc, p, &t_bc, *keyframe.camera(), measurement, information);
            graph
                .add_robust_factor(factor, RobustKernel::Huber(gate.sqrt()))
                .ok()?;
            used.push(m);
        }
        let solver = Solver::new(SolverOptions {
            max_iterations: ITERATIONS,
            ..SolverOptions::default()
        });
        solver.solve(&mut graph).ok()?;
        t_cw = graph.value(t_wc)?.inverse();
        for (k, m) in matches.iter().enumerate() {
            inliers[k] = within_gate(current, old, m, &t_cw);
        }
    }
    Some((t_cw, inliers))
}

/// Whether match `m` reprojects within its χ² gate from the new keyframe's pose `t_cw`.
fn within_gate(current: &Map, old: &Map, m: &WindowMatch, t_cw: &Se3) -> bool {
    let (Some(keyframe), Some(point)) = (current.keyframe(m.keyframe), old.point(m.point)) else {
        return false;
    };
    let (measurement, information) = keyframe.frame().measurement(m.index);
    within_gate_of(
        keyframe.camera(),
        &m.t_ic.compose(t_cw),
        point.position(),
        &measurement,
        information,
    )
}
