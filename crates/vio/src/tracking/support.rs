//! Whether a frame's inliers determine its pose: the linearised covariance of the pose at the
//! optimum (the inverse of `Σ Jᵀ Ω J` over the inlier observations, one pixel of noise at level
//! 0 as the pose optimisation assumes) and its largest standard deviations in position and
//! orientation.
//!
//! Why: an inlier count alone cannot tell a pose held by points at every depth from one that
//! only far points (no parallax: the position is free) or points on one line (the rotation
//! about it is free) agree with; the pose optimisation returns such a pose with as many inliers
//! as a good one. The covariance says how far the pose could move without the inliers noticing.

use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector6};
use slam_optim::camera::projection_jacobian;

use super::Tracker;
use crate::frame::Frame;
use crate::map::Map;

/// Largest standard deviation of a monocular frame's position, in its median depths: a
/// baseline of the stereo rigs' threshold is 1–3 % of their scenes' depth; a monocular map's
/// scale is arbitrary, so its frames are held to a fraction of what they see.
const MONOCULAR_POSITION_SIGMA_DEPTHS: f64 = 0.05;

/// Eigenvalues of the information below this fraction of the largest count as zero.
const SINGULAR: f64 = 1e-12;

/// The largest standard deviations of a frame's pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PoseSupport {
    /// Of the camera position, metres (infinite when unobservable).
    pub(super) position_sigma: f64,
    /// Of the orientation, radians (infinite when unobservable).
    pub(super) rotation_sigma: f64,
}

/// The support of `frame`'s pose by its matched points (the inliers after an optimisation).
pub(super) fn pose_support(frame: &Frame, map: &Map) -> PoseSupport {
    let unobservable = PoseSupport {
        position_sigma: f64::INFINITY,
        rotation_sigma: f64::INFINITY,
    };
    let Some(t_cw) = frame.t_cw else {
        return unobservable;
    };
    let c = &frame.camera;
    let mut information = Matrix6::<f64>::zeros();
    for (i, mp) in frame.map_points.iter().enumerate() {
        let Some(point) = mp.and_then(|id| map.point(id)) else {
            continue;
        };
        let pc = t_cw.act(point.position());
        if pc.z.is_nan() || pc.z <= f64::EPSILON {
            continue;
        }
        let d_projection = projection_jacobian(c, &pc);
        // The camera moved by T_wc ← T_wc · Exp(δ), δ = (ρ, φ) in the camera frame:
        // ∂pc/∂ρ = −I, ∂pc/∂φ = [pc]×.
        let skew = pc.cross_matrix();
        let (measurement, weights) = frame.measurement(i);
        let rows = weights.decorrelate([0, 1, 2].map(|r| d_projection.row(r).transpose()));
        for (row, w) in rows.iter().zip(weights.weights()).take(measurement.rows()) {
            let j_rho = -row;
            let j_phi = skew.transpose() * row;
            let j = Vector6::new(j_rho.x, j_rho.y, j_rho.z, j_phi.x, j_phi.y, j_phi.z);
            information += w * j * j.transpose();
        }
    }
    let eigen = SymmetricEigen::new(information);
    let largest = eigen.eigenvalues.max();
    let smallest = eigen.eigenvalues.min();
    if largest.is_nan() || largest <= 0.0 || smallest.is_nan() || smallest <= SINGULAR * largest {
        return unobservable;
    }
    let inverse = eigen.eigenvalues.map(|l| 1.0 / l);
    let covariance =
        eigen.eigenvectors * Matrix6::from_diagonal(&inverse) * eigen.eigenvectors.transpose();
    let sigma = |block: Matrix3<f64>| SymmetricEigen::new(block).eigenvalues.max().max(0.0).sqrt();
    PoseSupport {
        position_sigma: sigma(covariance.fixed_view::<3, 3>(0, 0).into_owned()),
        rotation_sigma: sigma(covariance.fixed_view::<3, 3>(3, 3).into_owned()),
    }
}

impl Tracker {
    /// Whether `frame`'s pose is pinned down by its inliers: its position to
    /// `max_position_sigma_baselines` (a monocular frame, without a baseline: to
    /// [`MONOCULAR_POSITION_SIGMA_DEPTHS`] of its median depth) and its orientation to
    /// `max_rotation_sigma`.
    pub(super) fn pose_supported(&self, frame: &Frame) -> bool {
        let map = self.map.read();
        let support = pose_support(frame, &map);
        let max_position_sigma = if frame.is_monocular() {
            let points = frame.map_points.iter().flatten().copied();
            let depth = frame.t_cw.and_then(|t_cw| map.median_depth(&t_cw, points));
            depth.map_or(0.0, |z| MONOCULAR_POSITION_SIGMA_DEPTHS * z)
        } else {
            self.config.max_position_sigma_baselines * frame.baseline()
        };
        support.position_sigma <= max_position_sigma
            && support.rotation_sigma <= self.config.max_rotation_sigma
    }
}
