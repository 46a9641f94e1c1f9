//! The bundle adjustment of a monocular start (ORB-SLAM2's global BA of the two initial
//! keyframes) on slam-optim's solver, and the choice of scale: median depth 1 in the
//! reference view.

use nalgebra::Vector3;
use slam_optim::factors::Reprojection;
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::robust::RobustKernel;
use slam_optim::{FactorGraph, Solver, SolverOptions};

use crate::frame::Frame;
use crate::local_mapping::triangulation::{CHI2_MONO, within_gate};

/// A point of the start: reference keypoint, current keypoint, position in the reference
/// camera's frame.
pub(super) type Point = (usize, usize, Vector3<f64>);

/// `iterations` of Levenberg-Marquardt on the current camera's pose `t_cr` and the points (the
/// reference camera fixed at the origin; the scale stays that of the guess, held by the
/// damping as in ORB-SLAM2), Huber kernels at the monocular χ² gate; the refined pose and the
/// points in front of both views within the gate at each keypoint's level. `None` when the
/// solver fails.
pub(super) fn refine(
    reference: &Frame,
    current: &Frame,
    t_cr: &Se3,
    points: &[Point],
    iterations: usize,
) -> Option<(Se3, Vec<Point>)> {
    let mut graph = FactorGraph::new();
    let pose_r = graph.add_variable(Se3::identity());
    graph.fix(pose_r);
    let pose_c = graph.add_variable(*t_cr);
    let keys = graph.add_eliminated_variables(points.iter().map(|p| p.2));
    let huber = RobustKernel::Huber(CHI2_MONO.sqrt());
    for (&(i1, i2, _), &point) in points.iter().zip(&keys) {
        for (frame, pose, i) in [(reference, pose_r, i1), (current, pose_c, i2)] {
            let (measurement, information) = frame.measurement(i);
            let factor = Reprojection::new(pose, point, frame.camera, measurement, information);
            graph.add_robust_factor(factor, huber).ok()?;
        }
    }
    let solver = Solver::new(SolverOptions {
        max_iterations: iterations,
        ..SolverOptions::default()
    });
    solver.solve(&mut graph).ok()?;
    let t_cr = *graph.value(pose_c)?;
    let identity = Se3::identity();
    let mut kept = Vec::with_capacity(points.len());
    for (&(i1, i2, _), &key) in points.iter().zip(&keys) {
        let p = *graph.value(key)?;
        let seen = |frame: &Frame, t_cw: &Se3, i: usize| {
            let (measurement, information) = frame.measurement(i);
            within_gate(&frame.camera, t_cw, &p, &measurement, information)
        };
        if seen(reference, &identity, i1) && seen(current, &t_cr, i2) {
            kept.push((i1, i2, p));
        }
    }
    Some((t_cr, kept))
}

/// The start rescaled so that the median depth of its points in the reference view is 1
/// (ORB-SLAM2's `ComputeSceneMedianDepth`: the lower median), and that median; `None` when it
/// is not positive and finite.
pub(super) fn to_unit_median_depth(
    t_cr: &Se3,
    points: Vec<Point>,
) -> Option<(Se3, Vec<Point>, f64)> {
    let mut depths: Vec<f64> = points.iter().map(|p| p.2.z).collect();
    depths.sort_by(f64::total_cmp);
    let median = *depths.get(depths.len().checked_sub(1)? / 2)?;
    if !(median.is_finite() && median > 0.0) {
        return None;
    }
    let t_cr = Se3::new(t_cr.rotation, t_cr.translation / median);
    let points = points
        .into_iter()
        .map(|(i1, i2, p)| (i1, i2, p / median))
        .collect();
    Some((t_cr, points, median))
}
