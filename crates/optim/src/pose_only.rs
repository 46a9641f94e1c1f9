//! Pose-only optimisation: the fast path every tracked frame runs (ORB-SLAM2's
//! `Optimizer::PoseOptimization`). One camera pose `T_cw`, fixed world points observed in a
//! rectified pinhole camera (monocular `(u, v)` or stereo `(u, v, u_right)`), Huber kernel, and
//! rounds of optimisation followed by χ² inlier tests; no sparse machinery, only 6x6 normal
//! equations. [`optimize_rig_pose`] is the same for observations made by several cameras
//! rigidly fixed to the optimised one (a loop's keyframe and its covisible window, moved as
//! one body).
//!
//! Differences from ORB-SLAM2, on purpose: each round starts from the previous round's pose
//! instead of the initial one (the outliers found so far no longer pull it), and a round stops
//! early once the cost no longer decreases. The minimum reached is the same.

pub use crate::camera::{Information, Measurement, StereoPinhole, level_information};

use crate::camera::residual;
use crate::lie::{LieGroup, Se3};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// One observation of a fixed world point.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PoseObservation {
    /// The point in the world frame.
    pub point: Vector3<f64>,
    /// Its measurement.
    pub measurement: Measurement,
    /// `1/σ²` of the measurement's rows in pixels⁻²; see [`level_information`].
    pub information: Information,
}

/// The ORB-SLAM2 schedule.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PoseOnlyOptions {
    /// Rounds of optimisation + inlier test.
    pub rounds: usize,
    /// Levenberg-Marquardt iterations per round, at most.
    pub iterations_per_round: usize,
    /// χ² threshold of a monocular residual (2 DoF, 95 %).
    pub chi2_mono: f64,
    /// χ² threshold of a stereo residual (3 DoF, 95 %).
    pub chi2_stereo: f64,
    /// Rounds (from the first) that use the Huber kernel; later rounds are plain least squares
    /// on the inliers.
    pub robust_rounds: usize,
    /// Stop the schedule when fewer inliers than this remain.
    pub min_inliers: usize,
}

impl Default for PoseOnlyOptions {
    fn default() -> Self {
        Self {
            rounds: 4,
            iterations_per_round: 10,
            chi2_mono: 5.991,
            chi2_stereo: 7.815,
            robust_rounds: 2,
            min_inliers: 10,
        }
    }
}

/// A camera rigidly fixed to the optimised one.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RigCamera {
    /// Its calibration.
    pub camera: StereoPinhole,
    /// Its pose relative to the optimised camera, `T_ic` (the identity for that camera
    /// itself): the optimised `T_cw` puts it at `T_iw = T_ic · T_cw`.
    pub t_ic: Se3,
}

/// One observation by a camera of a rig.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RigObservation {
    /// The index of the observing camera in the rig.
    pub camera: usize,
    /// What it observed.
    pub observation: PoseObservation,
}

/// The optimised pose and which observations are inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseOnlyResult {
    /// The optimised `T_cw`.
    pub pose: Se3,
    /// Inlier flag per observation, after the last round's χ² test.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub num_inliers: usize,
}

/// Rows of the residual's Jacobian with respect to the pose perturbation `T ← Exp(δ) · T`
/// (δ = (ω, v)), for which `∂pc/∂δ = [−[pc]×, I]`; written out so no matrix products are
/// needed. The third row is for stereo.
fn jacobian_rows(camera: &StereoPinhole, pc: &Vector3<f64>) -> [[f64; 6]; 3] {
    let (x, y) = (pc.x, pc.y);
    let iz = 1.0 / pc.z;
    let iz2 = iz * iz;
    let (fx, fy) = (camera.fx, camera.fy);
    // Rows of d(projection)/dδ; the residual's are their negatives.
    let du = [
        -fx * x * y * iz2,
        fx * (1.0 + x * x * iz2),
        -fx * y * iz,
        fx * iz,
        0.0,
        -fx * x * iz2,
    ];
    let dv = [
        -fy * (1.0 + y * y * iz2),
        fy * x * y * iz2,
        fy * x * iz,
        0.0,
        fy * iz,
        -fy * y * iz2,
    ];
    // u_r = u − bf/z: only the z-dependence differs, through dz/dδ = (y, −x, 0, 0, 0, 1).
    let b = camera.bf * iz2;
    let dur = [du[0] + b * y, du[1] - b * x, du[2], du[3], du[4], du[5] + b];
    [du, dv, dur].map(|row| row.map(|d| -d))
}

/// Where observations are made: each one's observing camera, the point in it and the Jacobian
/// rows of its residual with respect to the optimised pose's perturbation. Monomorphised: the
/// one-camera path costs what it did before rigs.
trait Observers<O> {
    /// What `o` observed.
    fn observation<'a>(&self, o: &'a O) -> &'a PoseObservation;
    /// The observing camera and the point in it, from the point `pc` in the optimised camera;
    /// `None` for an observation naming no camera of the rig.
    fn view(&self, o: &O, pc: &Vector3<f64>) -> Option<(&StereoPinhole, Vector3<f64>)>;
    /// The residual's Jacobian rows at `pc` (optimised camera) seen as `p` in `camera`.
    fn rows(
        &self,
        o: &O,
        camera: &StereoPinhole,
        pc: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> [[f64; 6]; 3];
}

/// Observations made by the optimised camera itself.
struct OneCamera<'a>(&'a StereoPinhole);

impl Observers<PoseObservation> for OneCamera<'_> {
    fn observation<'a>(&self, o: &'a PoseObservation) -> &'a PoseObservation {
        o
    }

    fn view(
        &self,
        _: &PoseObservation,
        pc: &Vector3<f64>,
    ) -> Option<(&StereoPinhole, Vector3<f64>)> {
        Some((self.0, *pc))
    }

    fn rows(
        &self,
        _: &PoseObservation,
        camera: &StereoPinhole,
        pc: &Vector3<f64>,
        _: &Vector3<f64>,
    ) -> [[f64; 6]; 3] {
        jacobian_rows(camera, pc)
    }
}

/// Observations made by the cameras of a rig, with each camera's adjoint.
struct Rig<'a> {
    cameras: &'a [RigCamera],
    /// `Ad(T_ic)` of each camera split in its blocks: `R_ic` and `[t_ic]× · R_ic`.
    blocks: Vec<(Matrix3<f64>, Matrix3<f64>)>,
}

impl<'a> Rig<'a> {
    fn new(cameras: &'a [RigCamera]) -> Self {
        let blocks = cameras
            .iter()
            .map(|c| {
                let r = c.t_ic.rotation.matrix();
                (r, crate::lie::hat(&c.t_ic.translation) * r)
            })
            .collect();
        Self { cameras, blocks }
    }
}

impl Observers<RigObservation> for Rig<'_> {
    fn observation<'a>(&self, o: &'a RigObservation) -> &'a PoseObservation {
        &o.observation
    }

    fn view(
        &self,
        o: &RigObservation,
        pc: &Vector3<f64>,
    ) -> Option<(&StereoPinhole, Vector3<f64>)> {
        let rig = self.cameras.get(o.camera)?;
        Some((&rig.camera, rig.t_ic.act(pc)))
    }

    /// The observing camera's rows (perturbation `δ_i` of `T_iw`) times `Ad(T_ic)`:
    /// `T_ic · Exp(δ) · T_cw = Exp(Ad(T_ic) δ) · T_ic · T_cw`.
    fn rows(
        &self,
        o: &RigObservation,
        camera: &StereoPinhole,
        _: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> [[f64; 6]; 3] {
        let (r, tr) = &self.blocks[o.camera];
        jacobian_rows(camera, p).map(|row| {
            let (w, v) = (
                Vector3::new(row[0], row[1], row[2]),
                Vector3::new(row[3], row[4], row[5]),
            );
            let dw = r.transpose() * w + tr.transpose() * v;
            let dv = r.transpose() * v;
            [dw.x, dw.y, dw.z, dv.x, dv.y, dv.z]
        })
    }
}

fn threshold(o: &PoseObservation, options: &PoseOnlyOptions) -> f64 {
    match o.measurement {
        Measurement::Mono(_) => options.chi2_mono,
        Measurement::Stereo(_) => options.chi2_stereo,
    }
}

/// Cost `½ Σ ρ(s)` (Huber with `δ² = χ²` threshold, or plain), gradient and Gauss-Newton
/// Hessian of the active observations at one pose, in a single pass.
struct Linearized {
    cost: f64,
    h: Matrix6<f64>,
    g: Vector6<f64>,
}

fn linearize<O>(
    observers: &impl Observers<O>,
    t_cw: &Se3,
    observations: &[O],
    active: &[bool],
    huber: bool,
    options: &PoseOnlyOptions,
) -> Linearized {
    let rotation = t_cw.rotation.matrix();
    let mut h = [[0.0f64; 6]; 6];
    let mut g = [0.0f64; 6];
    let mut cost = 0.0;
    for (observed, _) in observations.iter().zip(active).filter(|(_, a)| **a) {
        let o = observers.observation(observed);
        let pc = rotation * o.point + t_cw.translation;
        let Some(((camera, p), r)) = observers
            .view(observed, &pc)
            .and_then(|(camera, p)| Some(((camera, p), residual(camera, &p, &o.measurement)?)))
        else {
            cost = f64::INFINITY;
            continue;
        };
        let s = o.information.chi2(&o.measurement, &r);
        let chi2 = threshold(o, options);
        let (rho, weight) = if huber && s > chi2 {
            let root = (chi2 * s).sqrt();
            (2.0 * root - chi2, root / s)
        } else {
            (s, 1.0)
        };
        cost += 0.5 * rho;
        let rows = o
            .information
            .decorrelate(observers.rows(observed, camera, &pc, &p).map(Vector6::from));
        let r = o.information.decorrelate([r.x, r.y, r.z]);
        let weights = o.information.weights();
        let n = o.measurement.rows();
        for ((row, rk), w) in rows.iter().zip(r).zip(weights).take(n) {
            let w = weight * w;
            for i in 0..6 {
                let wi = w * row[i];
                g[i] += wi * rk;
                for j in i..6 {
                    h[i][j] += wi * row[j];
                }
            }
        }
    }
    Linearized {
        cost,
        h: Matrix6::from_fn(|i, j| if i <= j { h[i][j] } else { h[j][i] }),
        g: Vector6::from_column_slice(&g),
    }
}

/// Levenberg-Marquardt on `T_cw` over the active observations; stops when a step improves
/// the cost by less than 1e-6 of it (sub-micrometre pose changes for real frames).
fn optimise_round<O>(
    observers: &impl Observers<O>,
    mut t_cw: Se3,
    observations: &[O],
    active: &[bool],
    huber: bool,
    options: &PoseOnlyOptions,
) -> Se3 {
    let mut at = linearize(observers, &t_cw, observations, active, huber, options);
    let mut lambda = 1e-5;
    for _ in 0..options.iterations_per_round {
        loop {
            let mut damped = at.h;
            for i in 0..6 {
                damped[(i, i)] += lambda * at.h[(i, i)].max(1e-6);
            }
            let step = damped.cholesky().map(|c| -c.solve(&at.g));
            if let Some(delta) = step {
                // At the minimum the model predicts no decrease; stop rather than damp a step
                // that rounding makes fail.
                let predicted = 0.5 * delta.dot(&((damped - at.h) * delta - at.g));
                if predicted <= 1e-6 * at.cost {
                    return t_cw;
                }
                let candidate = Se3::exp(&delta).compose(&t_cw);
                let next = linearize(observers, &candidate, observations, active, huber, options);
                if next.cost < at.cost {
                    let converged = at.cost - next.cost <= 1e-6 * at.cost;
                    t_cw = candidate;
                    at = next;
                    lambda = (lambda / 10.0).max(1e-12);
                    if converged {
                        return t_cw;
                    }
                    break;
                }
            }
            lambda *= 10.0;
            if lambda > 1e10 {
                return t_cw;
            }
        }
    }
    t_cw
}

/// Optimises `T_cw` from `initial_t_cw` on the observations with the ORB-SLAM2 schedule: after each
/// round every observation is re-tested (outliers too) against its χ² threshold, and only the
/// inliers enter the next round. Observations with non-finite numbers or behind the camera are
/// outliers. With no observations, or fewer than `min_inliers` usable ones, the initial pose is
/// returned with the inlier test at that pose.
pub fn optimize_pose(
    camera: &StereoPinhole,
    initial_t_cw: &Se3,
    observations: &[PoseObservation],
    options: &PoseOnlyOptions,
) -> PoseOnlyResult {
    optimize_with(&OneCamera(camera), initial_t_cw, observations, options)
}

/// [`optimize_pose`] for observations made by the cameras of `rig`, each fixed to the optimised
/// camera at its `T_ic`: the optimised `T_cw` is the rig's, every camera moving with it. An
/// observation naming no camera of the rig is an outlier.
pub fn optimize_rig_pose(
    rig: &[RigCamera],
    initial_t_cw: &Se3,
    observations: &[RigObservation],
    options: &PoseOnlyOptions,
) -> PoseOnlyResult {
    optimize_with(&Rig::new(rig), initial_t_cw, observations, options)
}

/// The schedule of [`optimize_pose`] over any observers.
fn optimize_with<O>(
    observers: &impl Observers<O>,
    initial_t_cw: &Se3,
    observations: &[O],
    options: &PoseOnlyOptions,
) -> PoseOnlyResult {
    let finite = |o: &PoseObservation| {
        o.point.iter().all(|x| x.is_finite())
            && o.information.is_valid()
            && match o.measurement {
                Measurement::Mono(m) => m.iter().all(|x| x.is_finite()),
                Measurement::Stereo(m) => m.iter().all(|x| x.is_finite()),
            }
    };
    let usable: Vec<bool> = observations
        .iter()
        .map(|o| finite(observers.observation(o)))
        .collect();
    let mut inliers = usable.clone();
    let mut t_cw = *initial_t_cw;
    for round in 0..options.rounds {
        if inliers.iter().filter(|x| **x).count() < options.min_inliers {
            break;
        }
        let huber = round < options.robust_rounds;
        t_cw = optimise_round(observers, t_cw, observations, &inliers, huber, options);
        let rotation = t_cw.rotation.matrix();
        for ((observed, inlier), ok) in observations.iter().zip(inliers.iter_mut()).zip(&usable) {
            let o = observers.observation(observed);
            let pc = rotation * o.point + t_cw.translation;
            *inlier = *ok
                && observers
                    .view(observed, &pc)
                    .and_then(|(camera, p)| residual(camera, &p, &o.measurement))
                    .is_some_and(|r| {
                        o.information.chi2(&o.measurement, &r) <= threshold(o, options)
                    });
        }
    }
    let num_inliers = inliers.iter().filter(|x| **x).count();
    PoseOnlyResult {
        pose: t_cw,
        inliers,
        num_inliers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::synthetic::{EUROC_RECTIFIED, PoseOnlyScene};

    const CAMERA: StereoPinhole = EUROC_RECTIFIED;

    fn scene(
        truth_t_cw: &Se3,
        n: usize,
        outliers: f64,
        seed: u64,
    ) -> (Vec<PoseObservation>, Vec<bool>) {
        let s = PoseOnlyScene::generate(truth_t_cw, n, outliers, seed);
        (s.observations, s.outliers)
    }

    fn truth_t_cw() -> Se3 {
        PoseOnlyScene::default_t_cw()
    }

    #[test]
    fn recovers_the_pose_and_flags_gross_outliers() {
        let truth_t_cw = truth_t_cw();
        let (obs, is_outlier) = scene(&truth_t_cw, 500, 0.3, 7);
        let initial_t_cw = truth_t_cw.plus(&Vector6::new(0.02, -0.03, 0.01, 0.05, 0.08, -0.1));
        let result = optimize_pose(&CAMERA, &initial_t_cw, &obs, &PoseOnlyOptions::default());
        let err = truth_t_cw.between(&result.pose);
        assert!(err.translation.norm() < 0.01, "{}", err.translation.norm());
        assert!(err.rotation.angle().to_degrees() < 0.1);
        let outliers = is_outlier.iter().filter(|x| **x).count();
        let caught = is_outlier
            .iter()
            .zip(&result.inliers)
            .filter(|(o, i)| **o && !**i)
            .count();
        assert!(
            caught as f64 >= 0.95 * outliers as f64,
            "{caught} of {outliers}"
        );
        // Most true inliers survive the 95 % χ² test.
        assert!(result.num_inliers as f64 > 0.85 * (500 - outliers) as f64);
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let t_cw = truth_t_cw();
        let (obs, _) = scene(&t_cw, 20, 0.0, 3);
        for o in &obs {
            let rows = jacobian_rows(&CAMERA, &t_cw.act(&o.point));
            let r = |d: Vector6<f64>| {
                let p = Se3::exp(&d).compose(&t_cw).act(&o.point);
                residual(&CAMERA, &p, &o.measurement).unwrap()
            };
            let n = if matches!(o.measurement, Measurement::Mono(_)) {
                2
            } else {
                3
            };
            for k in 0..6 {
                let mut d = Vector6::zeros();
                d[k] = 1e-6;
                let numeric = (r(d) - r(-d)) / 2e-6;
                for row in 0..n {
                    let a = rows[row][k];
                    assert!(
                        (numeric[row] - a).abs() < 1e-4 * (1.0 + a.abs()),
                        "{row},{k}: {} vs {a}",
                        numeric[row]
                    );
                }
            }
        }
    }

    /// The pose the factor graph finds with `Reprojection` factors on fixed points.
    fn graph_pose(obs: &[PoseObservation], initial_t_cw: &Se3) -> Se3 {
        use crate::factors::Reprojection;
        use crate::{FactorGraph, Solver};
        let mut graph = FactorGraph::new();
        let t_cw = graph.add_variable(*initial_t_cw);
        for o in obs {
            let point = graph.add_variable(o.point);
            graph.fix(point);
            let factor = Reprojection::new(t_cw, point, CAMERA, o.measurement, o.information);
            graph.add_factor(factor).unwrap();
        }
        Solver::default().solve(&mut graph).unwrap();
        *graph.value(t_cw).unwrap()
    }

    #[test]
    fn a_right_column_weighted_on_its_own_gives_the_factor_graphs_optimum() {
        let truth_t_cw = truth_t_cw();
        let (mut obs, _) = scene(&truth_t_cw, 200, 0.0, 11);
        let initial_t_cw = truth_t_cw.plus(&Vector6::new(0.01, -0.01, 0.02, 0.03, -0.02, 0.05));
        let plain = PoseOnlyOptions {
            rounds: 1,
            iterations_per_round: 50,
            robust_rounds: 0,
            ..PoseOnlyOptions::default()
        };
        let isotropic = optimize_pose(&CAMERA, &initial_t_cw, &obs, &plain).pose;
        for o in &mut obs {
            let Information::Isotropic(pixel) = o.information else {
                unreachable!("the scene weighs every row alike")
            };
            o.information = Information::Depth {
                pixel,
                disparity: 40.0 * pixel,
            };
        }
        let ours = optimize_pose(&CAMERA, &initial_t_cw, &obs, &plain).pose;
        let graph = graph_pose(&obs, &initial_t_cw);
        let d = ours.between(&graph);
        let apart = ours.between(&isotropic).translation.norm();
        eprintln!(
            "from the graph's {:.2e} m, from the isotropic {apart:.2e} m",
            d.translation.norm()
        );
        assert!(
            d.translation.norm() < 5e-5 && d.rotation.angle() < 5e-6,
            "{d:?}"
        );
        // The weighting matters: the isotropic optimum is hundreds of times farther away
        // (the schedule stops within 1e-6 of the cost, some micrometres here).
        assert!(apart > 5e-3, "{apart}");
    }

    #[test]
    fn degenerate_input_is_handled() {
        let t_cw = truth_t_cw();
        let none = optimize_pose(&CAMERA, &t_cw, &[], &PoseOnlyOptions::default());
        assert_eq!(none.num_inliers, 0);
        assert_eq!(none.pose, t_cw);
        let (mut obs, _) = scene(&t_cw, 50, 0.0, 5);
        obs[0].point.x = f64::NAN;
        obs[1].point = t_cw.inverse().act(&Vector3::new(0.0, 0.0, -5.0)); // behind the camera
        obs[2].information = 0.0.into();
        let result = optimize_pose(&CAMERA, &t_cw, &obs, &PoseOnlyOptions::default());
        assert!(!result.inliers[0] && !result.inliers[1] && !result.inliers[2]);
        assert!(t_cw.between(&result.pose).translation.norm() < 0.05);
    }

    /// A rig of the optimised camera and two others fixed to it, each seeing its own share of
    /// a scene placed in front of it.
    fn rig_scene(truth_t_cw: &Se3, seed: u64) -> (Vec<RigCamera>, Vec<RigObservation>) {
        let rig: Vec<RigCamera> = [
            Se3::identity(),
            Se3::exp(&Vector6::new(0.0, 0.4, 0.0, -0.3, 0.0, 0.1)),
            Se3::exp(&Vector6::new(0.1, -0.5, 0.05, 0.4, 0.1, -0.2)),
        ]
        .into_iter()
        .map(|t_ic| RigCamera {
            camera: CAMERA,
            t_ic,
        })
        .collect();
        let mut observations = Vec::new();
        for (i, c) in rig.iter().enumerate() {
            // The scene of camera i at its pose T_iw = T_ic · T_cw.
            let t_iw = c.t_ic.compose(truth_t_cw);
            let (obs, _) = scene(&t_iw, 150, 0.0, seed + i as u64);
            observations.extend(obs.into_iter().map(|observation| RigObservation {
                camera: i,
                observation,
            }));
        }
        (rig, observations)
    }

    #[test]
    fn rig_jacobian_matches_central_differences() {
        let t_cw = truth_t_cw();
        let (rig, obs) = rig_scene(&t_cw, 21);
        let observers = Rig::new(&rig);
        for o in obs.iter().step_by(17) {
            let pc = t_cw.act(&o.observation.point);
            let (camera, p) = observers.view(o, &pc).unwrap();
            let rows = observers.rows(o, camera, &pc, &p);
            let r = |d: Vector6<f64>| {
                let pc = Se3::exp(&d).compose(&t_cw).act(&o.observation.point);
                let p = rig[o.camera].t_ic.act(&pc);
                residual(&CAMERA, &p, &o.observation.measurement).unwrap()
            };
            for k in 0..6 {
                let mut d = Vector6::zeros();
                d[k] = 1e-6;
                let numeric = (r(d) - r(-d)) / 2e-6;
                for row in 0..o.observation.measurement.rows() {
                    let a = rows[row][k];
                    assert!(
                        (numeric[row] - a).abs() < 1e-4 * (1.0 + a.abs()),
                        "camera {} {row},{k}: {} vs {a}",
                        o.camera,
                        numeric[row]
                    );
                }
            }
        }
    }

    #[test]
    fn a_rig_recovers_its_pose_and_one_camera_is_the_plain_optimisation() {
        let truth_t_cw = truth_t_cw();
        let (rig, obs) = rig_scene(&truth_t_cw, 31);
        let initial_t_cw = truth_t_cw.plus(&Vector6::new(0.02, -0.03, 0.01, 0.05, 0.08, -0.1));
        let options = PoseOnlyOptions::default();
        let result = optimize_rig_pose(&rig, &initial_t_cw, &obs, &options);
        let err = truth_t_cw.between(&result.pose);
        assert!(err.translation.norm() < 0.005, "{}", err.translation.norm());
        assert!(err.rotation.angle().to_degrees() < 0.05);
        assert!(result.num_inliers as f64 > 0.85 * obs.len() as f64);
        // The optimised camera's own observations alone: the same as `optimize_pose`.
        let own: Vec<RigObservation> = obs.iter().filter(|o| o.camera == 0).copied().collect();
        let plain: Vec<PoseObservation> = own.iter().map(|o| o.observation).collect();
        let as_rig = optimize_rig_pose(&rig[..1], &initial_t_cw, &own, &options);
        let alone = optimize_pose(&CAMERA, &initial_t_cw, &plain, &options);
        assert!(as_rig.pose.between(&alone.pose).log().norm() < 1e-12);
        assert_eq!(as_rig.inliers, alone.inliers);
        // An observation of a camera the rig lacks is an outlier.
        let mut stray = obs.clone();
        stray[0].camera = 9;
        let result = optimize_rig_pose(&rig, &initial_t_cw, &stray, &options);
        assert!(!result.inliers[0]);
    }

    #[test]
    fn level_information_follows_the_pyramid() {
        assert_eq!(level_information(1.2, 0), 1.0);
        assert!((level_information(1.2, 2) - 1.0 / 1.44f64.powi(2)).abs() < 1e-15);
    }
}
