//! Online estimate of a stereo rig's disparity offset: a residual yaw `ψ` of the rectified
//! right camera makes every measured disparity short by `δ · (1 + x²)`, `δ = fx · ψ` at the
//! principal point and `x` the normalised image column ([`Frame::disparity_correction`]); 0.1°
//! is 1.25 pixels at KITTI's fx. Unlike a baseline error it is not a scale: it lengthens far
//! points far more than near ones (1 pixel is 3 % at 40 pixels of disparity, 20 % at 5), so a
//! stereo trajectory comes out too long by an amount that depends on the scene. It is observable from the images alone: between two frames the flow a point's
//! depth explains grows with `d + δ`, so with a free relative pose only one `δ` fits near and
//! far points at once.
//!
//! Each pair of consecutive tracked stereo frames at least a baseline apart gives an estimate: Gauss-Newton (Huber
//! weights) on the relative pose and `δ`, each frame's points with depth projected into the
//! other frame's keypoints, and `δ`'s information with the pose marginalised out. The estimates
//! are averaged by information, starting from a prior of 0 (one pixel of standard deviation);
//! pairs with no translation carry no information and leave it unchanged.

use nalgebra::{SMatrix, SVector, Vector2, Vector3, Vector6};
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::{LieGroup, Se3};

use crate::frame::Frame;

/// `1/σ²` of the prior `δ = 0` (σ = 1 pixel).
const PRIOR_INFORMATION: f64 = 1.0;
/// Huber threshold of a reprojection residual, in units of its keypoint's σ (√5.991, the 95 %
/// χ² gate of two dimensions).
const HUBER: f64 = 2.447;
/// Gauss-Newton iterations per pair of frames.
const ITERATIONS: usize = 5;
/// Shortest translation between the two frames of a pair, baselines. The offset shows only in
/// the flow that depth explains, `t · (d + δ) / bf` pixels for a translation `t`, so a flow
/// error `ε` the model does not explain (keypoint positions, blur) becomes an offset error
/// `ε · b / t`: measured on the simulated indoor sequences (2–3 cm a frame, 0.2 baselines) the
/// consecutive pairs drifted the estimate to −0.18 pixels on a perfect rig and made the
/// trajectory 0.7 % short; KITTI's 1 m a frame is 1.9 baselines.
const MIN_TRANSLATION_BASELINES: f64 = 1.0;
/// Change of the correction (pixels) since the last keyframe for which tracking requests a
/// keyframe: the map's keyframes and points take a correction when a keyframe is inserted
/// (0.1 pixels is 1 % of the depth at 10 pixels of disparity).
pub(crate) const RECALIBRATION_PIXELS: f32 = 0.1;
/// Fewest correspondences (each with depth in at least one frame) a pair needs.
const MIN_CORRESPONDENCES: usize = 20;

/// The running estimate of the disparity offset.
#[derive(Debug, Clone, PartialEq)]
pub struct DisparityOffset {
    /// Σ information · estimate (the prior contributes 0).
    weighted_sum: f64,
    /// Σ information, the prior's included.
    information: f64,
}

impl Default for DisparityOffset {
    fn default() -> Self {
        Self {
            weighted_sum: 0.0,
            information: PRIOR_INFORMATION,
        }
    }
}

/// One keypoint of frame `a` with depth seen as keypoint of frame `b`.
struct Correspondence {
    /// `(u, v)` in `a`, the raw (uncorrected) disparity there and the factor `1 + x²` of the
    /// offset's correction.
    source: (Vector2<f64>, f64, f64),
    /// `(u, v)` in `b` and `1/σ` of its pyramid level.
    target: (Vector2<f64>, f64),
    /// Whether `a` is the newer frame (the pose maps the other way).
    reversed: bool,
}

impl DisparityOffset {
    /// The current estimate, pixels.
    pub fn offset(&self) -> f64 {
        self.weighted_sum / self.information
    }

    /// Adds the estimate of the tracked stereo frames `last` and `current` (their matched map
    /// points give the correspondences, their poses the start); `None` when the pair gives
    /// none (under a baseline apart, too few correspondences, a singular system), else the
    /// pair's `(δ, information)`.
    pub fn observe(&mut self, last: &Frame, current: &Frame) -> Option<(f64, f64)> {
        let (t_lw, t_cw) = (last.t_cw?, current.t_cw?);
        let correspondences = correspondences(last, current);
        if correspondences.len() < MIN_CORRESPONDENCES {
            return None;
        }
        let t_cl = t_cw.compose(&t_lw.inverse());
        if t_cl.translation.norm() < MIN_TRANSLATION_BASELINES * current.baseline() {
            return None;
        }
        let (delta, information) =
            estimate(&current.camera, &correspondences, t_cl, self.offset())?;
        self.weighted_sum += information * delta;
        self.information += information;
        Some((delta, information))
    }
}

/// The keypoint pairs of `last` and `current` that share a map point, each direction where
/// the source keypoint has a disparity.
fn correspondences(last: &Frame, current: &Frame) -> Vec<Correspondence> {
    let in_last: std::collections::HashMap<_, usize> = last
        .map_points
        .iter()
        .enumerate()
        .filter_map(|(i, mp)| mp.map(|id| (id, i)))
        .collect();
    let pixel = |f: &Frame, i: usize| {
        let k = &f.keypoints[i];
        Vector2::new(f64::from(k.x), f64::from(k.y))
    };
    let inverse_sigma =
        |f: &Frame, i: usize| 1.0 / f64::from(f.scale_factors[f.keypoints[i].octave as usize]);
    let mut out = Vec::new();
    for (j, mp) in current.map_points.iter().enumerate() {
        let Some(&i) = mp.and_then(|id| in_last.get(&id)) else {
            continue;
        };
        if current.outliers[j] {
            continue;
        }
        for (a, ia, b, ib, reversed) in [(last, i, current, j, false), (current, j, last, i, true)]
        {
            if let Some(d) = a.raw_disparity(ia) {
                let factor = f64::from(a.disparity_correction(ia, 1.0));
                out.push(Correspondence {
                    source: (pixel(a, ia), f64::from(d), factor),
                    target: (pixel(b, ib), inverse_sigma(b, ib)),
                    reversed,
                });
            }
        }
    }
    out
}

/// The whitened residual of `c` at pose `T_cl` and offset `delta`; `None` behind a camera or
/// at a disparity that is not positive.
fn residual(
    camera: &StereoPinhole,
    c: &Correspondence,
    t_cl: &Se3,
    t_lc: &Se3,
    delta: f64,
) -> Option<Vector2<f64>> {
    let (uv, d, factor) = c.source;
    let disparity = d + delta * factor;
    if disparity <= 0.0 {
        return None;
    }
    let z = camera.bf / disparity;
    let p = Vector3::new(
        (uv.x - camera.cx) / camera.fx * z,
        (uv.y - camera.cy) / camera.fy * z,
        z,
    );
    let q = if c.reversed {
        t_lc.act(&p)
    } else {
        t_cl.act(&p)
    };
    if q.z <= f64::EPSILON {
        return None;
    }
    let projected = Vector2::new(
        camera.fx * q.x / q.z + camera.cx,
        camera.fy * q.y / q.z + camera.cy,
    );
    Some((c.target.0 - projected) * c.target.1)
}

/// Gauss-Newton on `(ξ, δ)` with `T_cl = T_cl⁰ · Exp(ξ)` from `delta`: the estimate of `δ`
/// and its information with the pose marginalised out (numeric Jacobians: 7 parameters).
fn estimate(
    camera: &StereoPinhole,
    correspondences: &[Correspondence],
    t_cl: Se3,
    delta: f64,
) -> Option<(f64, f64)> {
    let mut state = (t_cl, delta);
    let mut hessian = SMatrix::<f64, 7, 7>::zeros();
    for _ in 0..ITERATIONS {
        let (t, d) = state;
        let t_inv = t.inverse();
        let steps: [(Se3, f64); 7] = std::array::from_fn(|k| {
            if k < 6 {
                let mut xi = Vector6::zeros();
                xi[k] = 1e-6;
                (t.plus(&xi), d)
            } else {
                (t, d + 1e-4)
            }
        });
        let step_size = |k: usize| if k < 6 { 1e-6 } else { 1e-4 };
        let perturbed: Vec<(Se3, Se3)> = steps.iter().map(|(s, _)| (*s, s.inverse())).collect();
        hessian = SMatrix::zeros();
        let mut gradient = SVector::<f64, 7>::zeros();
        for c in correspondences {
            let Some(r) = residual(camera, c, &t, &t_inv, d) else {
                continue;
            };
            let mut jacobian = SMatrix::<f64, 2, 7>::zeros();
            let mut valid = true;
            for k in 0..7 {
                let (s, s_inv) = &perturbed[k];
                match residual(camera, c, s, s_inv, steps[k].1) {
                    Some(rk) => jacobian.set_column(k, &((rk - r) / step_size(k))),
                    None => valid = false,
                }
            }
            if !valid {
                continue;
            }
            let norm = r.norm();
            let weight = if norm <= HUBER { 1.0 } else { HUBER / norm };
            hessian += weight * jacobian.transpose() * jacobian;
            gradient += weight * jacobian.transpose() * r;
        }
        let step = hessian.cholesky()?.solve(&(-gradient));
        if !step.iter().all(|x| x.is_finite()) {
            return None;
        }
        let xi = Vector6::from_iterator(step.iter().take(6).copied());
        state = (t.plus(&xi), d + step[6]);
    }
    let pose = hessian.fixed_view::<6, 6>(0, 0).into_owned();
    let cross = hessian.fixed_view::<6, 1>(0, 6).into_owned();
    let marginal = hessian[(6, 6)] - (cross.transpose() * pose.cholesky()?.solve(&cross))[(0, 0)];
    (marginal.is_finite() && marginal > 0.0 && state.1.is_finite()).then_some((state.1, marginal))
}
