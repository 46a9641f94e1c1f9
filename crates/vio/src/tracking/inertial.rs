//! The IMU in tracking once the map's IMU is initialised (ORB-SLAM3's visual-inertial
//! tracking): the pose of a frame is predicted by the IMU preintegrated from the last tracked
//! frame instead of by constant velocity; a tracked frame's pose, velocity and bias are refined
//! with the IMU factor to the last tracked frame ([`TrackingImu::refine`], ORB-SLAM3's
//! `PoseInertialOptimizationLastFrame`); and a frame vision cannot track takes the IMU's
//! prediction for a few seconds (`TrackingState::ImuOnly`).
//!
//! The last tracked frame (the anchor) is not fixed in the refinement: it carries a Gaussian
//! prior, the marginals of its own refinement, so that vision corrects the velocity over the
//! frames (a fixed anchor would leave the velocity to the IMU alone, drifting with the
//! accelerometer bias). The marginals are per variable (pose, velocity, bias): the prior drops
//! their cross-covariances.
//!
//! Where the map's IMU initialisation estimated a camera–IMU time offset `t_d` (`t_imu =
//! t_camera + t_d`, `inertial/time_offset.rs`), frames are integrated between their stamps
//! shifted by it. (Making `t_d` a state of each frame's refinement, its observations moved
//! along the body's twist, was tried: one frame cannot tell a shift from a pose change, and
//! the estimate, its correlations with the dropped anchor, wandered ±15 ms.)

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3, Vector6};
use slam_optim::camera::Measurement;
use slam_optim::covariance::marginal_covariances;
use slam_optim::factors::{BodyReprojection, Prior};
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::{FactorGraph, Key, RobustKernel, Solver, SolverOptions, SqrtInformation};
use slam_preint::{
    BiasPrior, BiasRandomWalkFactor, ImuBias, ImuFactor, ImuSample, InertialStateKeys, NavState,
    Preintegrated, PreintegrationParams,
};

use crate::frame::Frame;
use crate::inertial::MAX_TIME_OFFSET;
use crate::local_mapping::triangulation::{CHI2_MONO, CHI2_STEREO};
use crate::map::Map;

/// Standard deviations of the first anchor's state, where tracking starts using the IMU: the
/// pose from vision (rad, m), the velocity and bias from the keyframe the IMU initialisation
/// gave them (measured errors of the initialisation on the simulated sequences: gyro bias
/// 1–7·10⁻⁴ rad/s, accelerometer bias 0.02–0.03 m/s²).
const START_SIGMAS: StartSigmas = StartSigmas {
    rotation: 1e-3,
    position: 5e-3,
    velocity: 0.1,
    gyro_bias: 1e-3,
    accel_bias: 0.05,
};

struct StartSigmas {
    rotation: f64,
    position: f64,
    velocity: f64,
    gyro_bias: f64,
    accel_bias: f64,
}

/// Iterations of the refinement (ORB-SLAM3: 4 rounds of 10 with outlier checks; the matches
/// come here as the inliers of the visual pose optimisation).
const REFINE_ITERATIONS: usize = 10;

/// Largest age of the keyframe whose velocity the first anchor takes, s (keyframes with an IMU
/// are at most 0.5 s apart; over a longer gap, after a loss, the frames' finite difference is
/// the better guess).
const MAX_START_GAP: f64 = 0.5;

/// Samples kept before the anchor's stamp, s: the integration interpolates the reading at the
/// interval's start from the sample before it.
const SAMPLE_MARGIN: f64 = 0.05;

/// The state of the last tracked frame and its prior.
#[derive(Debug, Clone)]
struct Anchor {
    stamp: f64,
    t_wb: Se3,
    velocity: Vector3<f64>,
    bias: ImuBias,
    pose_covariance: Matrix6<f64>,
    velocity_covariance: Matrix3<f64>,
    bias_covariance: Matrix6<f64>,
}

/// The IMU a tracker uses: its samples since the anchor and the anchor's state.
#[derive(Debug)]
pub(super) struct TrackingImu {
    params: PreintegrationParams,
    t_bc: Se3,
    samples: Vec<ImuSample>,
    anchor: Option<Anchor>,
}

impl TrackingImu {
    /// The IMU with `params` (noise and gravity magnitude) at `T_bc` from the camera.
    pub fn new(params: PreintegrationParams, t_bc: Se3) -> Self {
        Self {
            params,
            t_bc,
            samples: Vec::new(),
            anchor: None,
        }
    }

    /// Appends a sample; one not after the last (repeated or out of order) or not finite is
    /// dropped.
    pub fn push(&mut self, sample: ImuSample) {
        let finite = sample.t.is_finite()
            && sample
                .gyro
                .iter()
                .chain(&sample.accel)
                .all(|x| x.is_finite());
        if finite && self.samples.last().is_none_or(|last| sample.t > last.t) {
            self.samples.push(sample);
        }
    }

    /// Forgets the anchor (the map it was in changed under it, or tracking lost it too long
    /// ago).
    pub fn reset(&mut self) {
        self.anchor = None;
    }

    /// Gravity in the map's world, once its IMU is initialised.
    fn gravity(&self, map: &Map) -> Option<Vector3<f64>> {
        let init = map.imu_initialisation()?;
        Some(init.estimate.r_wg.act(&self.params.gravity))
    }

    /// The IMU preintegrated from camera time `from` to camera time `stamp` at `bias`, on the
    /// IMU's clock through the map's time offset.
    fn preintegrate(
        &self,
        map: &Map,
        from: f64,
        bias: ImuBias,
        stamp: f64,
        gravity: Vector3<f64>,
    ) -> Option<Preintegrated> {
        let offset = time_offset(map);
        let (from, stamp) = (from + offset, stamp + offset);
        let mut pim = Preintegrated::new(self.params.with_gravity(gravity), bias);
        pim.integrate_between(&self.samples, from, stamp).ok()?;
        // The record must reach the frame: held readings over a gap are no measurement.
        let last = self.samples.last()?.t;
        (last >= stamp - 0.5 * (stamp - from).min(SAMPLE_MARGIN)).then_some(pim)
    }

    /// The camera pose `T_cw` the IMU predicts for a frame at `stamp` from the anchor, within
    /// `max_interval` seconds of it.
    pub fn predict(&self, map: &Map, stamp: f64, max_interval: f64) -> Option<Se3> {
        let anchor = self.anchor.as_ref()?;
        let interval = stamp - anchor.stamp;
        if !(interval > 0.0 && interval <= max_interval) {
            return None;
        }
        let pim = self.preintegrate(map, anchor.stamp, anchor.bias, stamp, self.gravity(map)?)?;
        let start = NavState::from_pose(&anchor.t_wb, anchor.velocity);
        let t_wb = pim.predict(&start, &anchor.bias).pose();
        Some(t_wb.compose(&self.t_bc).inverse())
    }

    /// Refines the pose of the tracked `frame` (its matches the inliers of its visual pose
    /// optimisation) with the IMU from the anchor, and makes it the anchor. Without an anchor
    /// the frame becomes the first one (see [`Self::start`]; `previous` is the frame tracked
    /// just before, its stamp and `T_cw`). Nothing happens before the map's IMU is initialised;
    /// whether the pose was refined.
    pub fn refine(&mut self, frame: &mut Frame, map: &Map, previous: Option<(f64, Se3)>) -> bool {
        let (Some(gravity), Some(t_cw)) = (self.gravity(map), frame.t_cw) else {
            return false;
        };
        let t_wb = t_cw.inverse().compose(&self.t_bc.inverse());
        let refined = self
            .anchor
            .as_ref()
            .filter(|a| frame.stamp > a.stamp)
            .and_then(|anchor| {
                let pim =
                    self.preintegrate(map, anchor.stamp, anchor.bias, frame.stamp, gravity)?;
                solve(anchor, &pim, frame, map, &self.t_bc, t_wb)
            });
        let refined_now = refined.is_some();
        self.anchor = match refined {
            Some(anchor) => {
                frame.t_cw = Some(anchor.t_wb.compose(&self.t_bc).inverse());
                Some(anchor)
            }
            None => self.start(map, frame.stamp, t_wb, gravity, previous),
        };
        if let Some(anchor) = &self.anchor {
            let start = anchor.stamp + time_offset(map) - SAMPLE_MARGIN - MAX_TIME_OFFSET;
            let keep_from = self.samples.partition_point(|s| s.t < start);
            self.samples.drain(..keep_from);
        }
        refined_now
    }

    /// The first anchor: the frame's body pose `t_wb` at `stamp` and the bias of the newest
    /// keyframe before it with an inertial state; the velocity that keyframe's, carried to the
    /// frame by the IMU, when it is at most [`MAX_START_GAP`] older, else the finite difference
    /// to the `previous` frame's pose. `None` without either.
    fn start(
        &self,
        map: &Map,
        stamp: f64,
        t_wb: Se3,
        gravity: Vector3<f64>,
        previous: Option<(f64, Se3)>,
    ) -> Option<Anchor> {
        let (kf_stamp, t_cw_kf, state) = map
            .keyframes()
            .filter(|k| k.frame().stamp <= stamp)
            .filter_map(|k| Some((k.frame().stamp, *k.t_cw(), *k.imu()?)))
            .max_by(|a, b| a.0.total_cmp(&b.0))?;
        let velocity = if stamp - kf_stamp > MAX_START_GAP {
            let (t_prev, t_cw_prev) = previous.filter(|(t, _)| *t < stamp)?;
            let t_wb_prev = t_cw_prev.inverse().compose(&self.t_bc.inverse());
            (t_wb.translation - t_wb_prev.translation) / (stamp - t_prev)
        } else if kf_stamp < stamp {
            let pim = self.preintegrate(map, kf_stamp, state.bias, stamp, gravity)?;
            let t_wb_kf = t_cw_kf.inverse().compose(&self.t_bc.inverse());
            let start = NavState::from_pose(&t_wb_kf, state.velocity);
            pim.predict(&start, &state.bias).velocity
        } else {
            state.velocity
        };
        let s = &START_SIGMAS;
        let pose = Vector6::new(
            s.rotation, s.rotation, s.rotation, s.position, s.position, s.position,
        );
        let bias = Vector6::new(
            s.gyro_bias,
            s.gyro_bias,
            s.gyro_bias,
            s.accel_bias,
            s.accel_bias,
            s.accel_bias,
        );
        Some(Anchor {
            stamp,
            t_wb,
            velocity,
            bias: state.bias,
            pose_covariance: Matrix6::from_diagonal(&pose.component_mul(&pose)),
            velocity_covariance: Matrix3::identity() * (s.velocity * s.velocity),
            bias_covariance: Matrix6::from_diagonal(&bias.component_mul(&bias)),
        })
    }

    /// After a loop correction moved the map by `correction` (`T_w'w`, new world from old),
    /// the anchor moves with it.
    pub fn follow(&mut self, correction: &Se3) {
        if let Some(anchor) = self.anchor.as_mut() {
            anchor.t_wb = correction.compose(&anchor.t_wb);
            anchor.velocity = correction.rotation.act(&anchor.velocity);
        }
    }
}

/// The camera–IMU time offset the map's IMU initialisation estimated, s (zero without one).
fn time_offset(map: &Map) -> f64 {
    let estimate = map.imu_initialisation().and_then(|i| i.time_offset);
    estimate.map_or(0.0, |o| o.seconds)
}

/// The square-root information of a covariance; `None` when it is not positive definite.
fn sqrt_info<const N: usize>(
    covariance: &SMatrix<f64, N, N>,
    what: &str,
) -> Option<SqrtInformation<N>> {
    let info = covariance.cholesky()?.inverse();
    SqrtInformation::from_information(&((info + info.transpose()) * 0.5), what).ok()
}

/// The refinement's factor graph: the anchor's state with its priors, the frame's state, the
/// IMU and bias random-walk factors between them, and the frame's matches to the map's points
/// (fixed) with Huber kernels at the χ² gates. The frame's new state and marginals.
fn solve(
    anchor: &Anchor,
    pim: &Preintegrated,
    frame: &Frame,
    map: &Map,
    t_bc: &Se3,
    t_wb: Se3,
) -> Option<Anchor> {
    let mut graph = FactorGraph::new();
    let i = InertialStateKeys {
        t_wb: graph.add_variable(anchor.t_wb),
        velocity: graph.add_variable(anchor.velocity),
        bias: graph.add_variable(anchor.bias),
    };
    let predicted = pim.predict(
        &NavState::from_pose(&anchor.t_wb, anchor.velocity),
        &anchor.bias,
    );
    let j = InertialStateKeys {
        t_wb: graph.add_variable(t_wb),
        velocity: graph.add_variable(predicted.velocity),
        bias: graph.add_variable(anchor.bias),
    };
    graph
        .add_factor(Prior::new(
            i.t_wb,
            &anchor.t_wb,
            sqrt_info(&anchor.pose_covariance, "anchor pose")?,
        ))
        .ok()?;
    graph
        .add_factor(Prior::new(
            i.velocity,
            &anchor.velocity,
            sqrt_info(&anchor.velocity_covariance, "anchor velocity")?,
        ))
        .ok()?;
    graph
        .add_factor(BiasPrior::new(i.bias, &anchor.bias, &anchor.bias_covariance).ok()?)
        .ok()?;
    graph.add_factor(ImuFactor::new(&i, &j, pim).ok()?).ok()?;
    let walk = BiasRandomWalkFactor::new(i.bias, j.bias, &pim.params().noise, pim.dt()).ok()?;
    graph.add_factor(walk).ok()?;
    let mut observations = 0;
    for (k, mp) in frame.map_points.iter().enumerate() {
        let Some(point) = mp.and_then(|id| map.point(id)) else {
            continue;
        };
        let point: Key<Vector3<f64>> = graph.add_variable(*point.position());
        graph.fix(point);
        let (measurement, information) = frame.measurement(k);
        let gate = match measurement {
            Measurement::Mono(_) => CHI2_MONO,
            Measurement::Stereo(_) => CHI2_STEREO,
        };
        let factor =
            BodyReprojection::new(j.t_wb, point, t_bc, frame.camera, measurement, information);
        graph
            .add_robust_factor(factor, RobustKernel::Huber(gate.sqrt()))
            .ok()?;
        observations += 1;
    }
    if observations == 0 {
        return None;
    }
    let solver = Solver::new(SolverOptions {
        max_iterations: REFINE_ITERATIONS,
        ..SolverOptions::default()
    });
    solver.solve(&mut graph).ok()?;
    let covariances =
        marginal_covariances(&graph, &[j.t_wb.id(), j.velocity.id(), j.bias.id()]).ok()?;
    let state = Anchor {
        stamp: frame.stamp,
        t_wb: *graph.value(j.t_wb)?,
        velocity: *graph.value(j.velocity)?,
        bias: *graph.value(j.bias)?,
        pose_covariance: Matrix6::from_iterator(covariances[0].iter().copied()),
        velocity_covariance: Matrix3::from_iterator(covariances[1].iter().copied()),
        bias_covariance: Matrix6::from_iterator(covariances[2].iter().copied()),
    };
    let finite = state.t_wb.log().iter().all(|x| x.is_finite())
        && state.velocity.iter().all(|x| x.is_finite());
    finite.then_some(state)
}
