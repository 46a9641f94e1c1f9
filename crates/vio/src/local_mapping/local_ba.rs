//! Local bundle adjustment (ORB-SLAM2's `Optimizer::LocalBundleAdjustment`): the new keyframe,
//! its covisible keyframes and every point they see are refined together; the other keyframes
//! that see those points hold them in place, fixed. The window is copied out of the map under a
//! read guard, optimised without the lock (tracking goes on meanwhile), and written back under
//! one short write guard, skipping what the map lost in the meantime.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use slam_optim::camera::{Information, Measurement, StereoPinhole};
use slam_optim::factors::{BodyReprojection, Reprojection};
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::robust::RobustKernel;
use slam_optim::variable::Key;
use slam_optim::{FactorGraph, Solver, SolverOptions};

use slam_preint::{BiasRandomWalkFactor, ImuFactor, ImuNoise, InertialStateKeys};

use super::LocalMappingConfig;
use super::inertial::{self, Chain};
use super::pause::MappingPause;
use super::triangulation::{CHI2_MONO, CHI2_STEREO, within_gate};
use crate::inertial::ImuInitialiser;
use crate::map::{KeyFrameId, Map, MapId, MapPointId, MapStore};

/// How a local BA ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocalBaOutcome {
    /// Nothing to optimise (no free keyframe), or the solver refused the problem.
    Skipped,
    /// Both rounds ran; the result is in the map.
    Done,
    /// A keyframe request cut it short: the values reached are in the map.
    Interrupted,
}

/// A keyframe of the window.
struct WindowKeyFrame {
    id: KeyFrameId,
    t_cw: Se3,
    camera: StereoPinhole,
    fixed: bool,
}

/// One observation of a window point by a window keyframe.
struct WindowObservation {
    keyframe: usize,
    point: usize,
    /// The keypoint of the keyframe that sees the point.
    keypoint: usize,
    measurement: Measurement,
    information: Information,
}

/// The copy of the map that local BA optimises.
struct Window {
    keyframes: Vec<WindowKeyFrame>,
    points: Vec<(MapPointId, Vector3<f64>)>,
    observations: Vec<WindowObservation>,
    /// With an initialised IMU: the newest keyframes' states and the IMU between them.
    imu: Option<WindowImu>,
}

/// The inertial part of a window: the chain, each of its keyframes' index in
/// `Window::keyframes` (all poses free but the first's), and the rig.
struct WindowImu {
    chain: Chain,
    index: Vec<usize>,
    t_bc: Se3,
    noise: ImuNoise,
}

/// Runs local BA around keyframe `kf`: `config.ba_iterations.0` iterations with a Huber
/// kernel, the observations outside the χ² gate (or behind their camera) dropped, then
/// `config.ba_iterations.1` more; the outliers of the final estimate lose their observation.
/// `interrupt`, raised by a keyframe request, stops the solver at its next iteration (the
/// values of its last accepted step are kept and written back) and skips the second round.
///
/// With `imu` and its initialisation in the map, the newest keyframes are free with their
/// velocities and biases too, tied by the IMU between them (ORB-SLAM3's `LocalInertialBA`).
pub(super) fn run(
    store: &MapStore,
    kf: KeyFrameId,
    config: &LocalMappingConfig,
    interrupt: &AtomicBool,
    imu: Option<&ImuInitialiser>,
) -> LocalBaOutcome {
    let local = covisible_window(&store.read(), kf);
    run_over(store, &local, config.ba_iterations, interrupt, imu)
}

/// Global bundle adjustment (after a loop correction, ORB-SLAM2's `RunGlobalBundleAdjustment`):
/// [`run`]'s two rounds over a copy of every keyframe (all free but the map's first) and point,
/// merged into the map as it is then ([`GlobalBa::merge`]). `stop` abandons it (a new loop
/// came, or the run ends) and leaves the map as it is: [`LocalBaOutcome::Interrupted`]. With
/// `pause` (loop closing on its own thread) local mapping is stopped around the merge.
pub(crate) fn run_global(
    store: &MapStore,
    iterations: (usize, usize),
    stop: &AtomicBool,
    pause: Option<&MappingPause>,
) -> LocalBaOutcome {
    let Some(mut global) = GlobalBa::copy(&store.read()) else {
        return LocalBaOutcome::Skipped;
    };
    if !global.optimise(iterations, stop) {
        return LocalBaOutcome::Skipped;
    }
    if stop.load(Ordering::Acquire) {
        return LocalBaOutcome::Interrupted;
    }
    let held = pause.map(|p| p.hold(stop));
    if matches!(held, Some(None)) {
        return LocalBaOutcome::Interrupted;
    }
    global.merge(&mut store.write());
    LocalBaOutcome::Done
}

/// A global BA's copy of the map: every keyframe free but the first, every point.
pub(crate) struct GlobalBa {
    window: Window,
    /// The map copied: one set aside since (tracking started a new one) takes nothing.
    map: MapId,
}

impl GlobalBa {
    /// The copy of `map`; `None` without a keyframe to free.
    pub(crate) fn copy(map: &Map) -> Option<Self> {
        let all: BTreeSet<KeyFrameId> = map.keyframes().map(|k| k.id()).collect();
        Some(Self {
            window: window(map, &all, None)?,
            map: map.id(),
        })
    }

    /// [`run`]'s two rounds on the copy until `stop` is raised; `false` when the solver fails.
    pub(crate) fn optimise(&mut self, iterations: (usize, usize), stop: &AtomicBool) -> bool {
        two_rounds(&mut self.window, iterations, stop).is_some()
    }

    /// Writes the optimised copy into `map`, which may have grown since the copy (ORB-SLAM2's
    /// merge at the end of `RunGlobalBundleAdjustment`): the copied keyframes and points take
    /// their optimised values and lose their outlier observations ([`write_back`]); a keyframe
    /// added since moves with its spanning-tree parent (its pose relative to the parent kept),
    /// a point added since with its reference keyframe (else its first observer that moved).
    /// Tracking is told, as after a loop correction ([`Map::mark_corrected`]).
    pub(crate) fn merge(&self, map: &mut Map) {
        if map.id() != self.map {
            return;
        }
        let before: BTreeMap<KeyFrameId, Se3> =
            map.keyframes().map(|k| (k.id(), *k.t_cw())).collect();
        let mut after: BTreeMap<KeyFrameId, Se3> = self
            .window
            .keyframes
            .iter()
            .filter(|k| before.contains_key(&k.id))
            .map(|k| (k.id, k.t_cw))
            .collect();
        let mut queue: VecDeque<KeyFrameId> = after.keys().copied().collect();
        while let Some(parent) = queue.pop_front() {
            for child in map.covisibility().children(parent) {
                if after.contains_key(&child) {
                    continue;
                }
                let t_child_parent = before[&child].compose(&before[&parent].inverse());
                after.insert(child, t_child_parent.compose(&after[&parent]));
                queue.push_back(child);
            }
        }
        let copied: BTreeSet<MapPointId> = self.window.points.iter().map(|p| p.0).collect();
        let moves: Vec<(MapPointId, Vector3<f64>)> = map
            .points()
            .filter(|p| !copied.contains(&p.id()))
            .filter_map(|p| {
                let on = Some(p.reference())
                    .filter(|r| p.observations().contains_key(r))
                    .into_iter()
                    .chain(p.observations().keys().copied())
                    .find(|k| after.contains_key(k))?;
                let moved = after[&on].inverse_act(&before[&on].act(p.position()));
                Some((p.id(), moved))
            })
            .collect();
        write_back(map, &self.window);
        let copied_keyframes: BTreeSet<KeyFrameId> =
            self.window.keyframes.iter().map(|k| k.id).collect();
        for (k, t_cw) in after.iter().filter(|(k, _)| !copied_keyframes.contains(k)) {
            map.set_keyframe_pose(*k, *t_cw);
        }
        for (mp, position) in moves {
            map.set_point_position(mp, position);
        }
        map.mark_corrected();
    }
}

/// [`run`] with the keyframes `local` free, `iterations` before and after the outliers go.
fn run_over(
    store: &MapStore,
    local: &BTreeSet<KeyFrameId>,
    iterations: (usize, usize),
    interrupt: &AtomicBool,
    imu: Option<&ImuInitialiser>,
) -> LocalBaOutcome {
    let Some(mut window) = window(&store.read(), local, imu) else {
        return LocalBaOutcome::Skipped;
    };
    if two_rounds(&mut window, iterations, interrupt).is_none() {
        return LocalBaOutcome::Skipped;
    }
    let interrupted = interrupt.load(Ordering::Acquire);
    write_back(&mut store.write(), &window);
    if interrupted {
        LocalBaOutcome::Interrupted
    } else {
        LocalBaOutcome::Done
    }
}

/// `iterations.0` iterations on the observations within the χ² gate, then, unless
/// `interrupt` is raised, `iterations.1` more on those still within it; `None` when the
/// solver fails.
fn two_rounds(
    window: &mut Window,
    iterations: (usize, usize),
    interrupt: &AtomicBool,
) -> Option<()> {
    let mut inliers: Vec<bool> = window
        .observations
        .iter()
        .map(|o| chi2_ok(window, o))
        .collect();
    optimise(window, &inliers, iterations.0, interrupt)?;
    if !interrupt.load(Ordering::Acquire) {
        for (inlier, o) in inliers.iter_mut().zip(&window.observations) {
            *inlier = *inlier && chi2_ok(window, o);
        }
        optimise(window, &inliers, iterations.1, interrupt)?;
    }
    Some(())
}

/// `kf` and its covisible keyframes: the free keyframes of its local BA.
fn covisible_window(map: &Map, kf: KeyFrameId) -> BTreeSet<KeyFrameId> {
    let mut window = map.covisibility().neighbourhood(kf);
    window.retain(|k| map.keyframe(*k).is_some());
    window
}

/// The window of the keyframes `local`: they free (the map's first keyframe always fixed),
/// their points, and the other keyframes that see those points fixed. `None` without a free
/// keyframe.
fn window(map: &Map, local: &BTreeSet<KeyFrameId>, imu: Option<&ImuInitialiser>) -> Option<Window> {
    let first = map.keyframes().next().map(|k| k.id());
    if local.iter().all(|k| Some(*k) == first) {
        return None;
    }
    let point_ids: BTreeSet<MapPointId> = local
        .iter()
        .filter_map(|k| map.keyframe(*k))
        .flat_map(|k| k.map_points().iter().flatten().copied())
        .collect();
    let mut index: BTreeMap<KeyFrameId, usize> = BTreeMap::new();
    let mut keyframes = Vec::new();
    let mut points = Vec::new();
    let mut observations = Vec::new();
    for mp in point_ids {
        let Some(point) = map.point(mp) else { continue };
        let p = points.len();
        points.push((mp, *point.position()));
        for (&observer, &keypoint) in point.observations() {
            let Some(keyframe) = map.keyframe(observer) else {
                continue;
            };
            let k = *index.entry(observer).or_insert_with(|| {
                keyframes.push(WindowKeyFrame {
                    id: observer,
                    t_cw: *keyframe.t_cw(),
                    camera: *keyframe.camera(),
                    fixed: !local.contains(&observer) || Some(observer) == first,
                });
                keyframes.len() - 1
            });
            let (measurement, information) = keyframe.frame().measurement(keypoint);
            observations.push(WindowObservation {
                keyframe: k,
                point: p,
                keypoint,
                measurement,
                information,
            });
        }
    }
    let imu = imu.and_then(|imu| {
        let chain = Chain::of(map, imu)?;
        let mut index = Vec::new();
        for (k, (id, _)) in chain.keyframes.iter().enumerate() {
            let i = match keyframes.iter().position(|w| w.id == *id) {
                Some(i) => i,
                None => {
                    keyframes.push(WindowKeyFrame {
                        id: *id,
                        t_cw: *map.keyframe(*id)?.t_cw(),
                        camera: *map.keyframe(*id)?.camera(),
                        fixed: true,
                    });
                    keyframes.len() - 1
                }
            };
            keyframes[i].fixed = k == 0 || Some(*id) == first;
            index.push(i);
        }
        Some(WindowImu {
            chain,
            index,
            t_bc: *imu.t_bc(),
            noise: *imu.noise(),
        })
    });
    Some(Window {
        keyframes,
        points,
        observations,
        imu,
    })
}

/// Whether observation `o` is in front of its camera and within the χ² gate.
fn chi2_ok(window: &Window, o: &WindowObservation) -> bool {
    let kf = &window.keyframes[o.keyframe];
    let position = &window.points[o.point].1;
    within_gate(
        &kf.camera,
        &kf.t_cw,
        position,
        &o.measurement,
        o.information,
    )
}

/// `iterations` of Levenberg-Marquardt on the `inliers` of the window, Huber kernels at the
/// χ² gates, until `stop` is raised; the window takes the result. `None` when the solver fails.
fn optimise(
    window: &mut Window,
    inliers: &[bool],
    iterations: usize,
    stop: &AtomicBool,
) -> Option<()> {
    let mut graph = FactorGraph::new();
    // With the IMU the poses are the bodies' (`T_wb`), which the IMU factors tie together.
    let t_bc = window.imu.as_ref().map(|imu| imu.t_bc);
    let poses: Vec<Key<Se3>> = window
        .keyframes
        .iter()
        .map(|k| {
            let pose = t_bc.map_or(k.t_cw, |t_bc| inertial::t_wb(&k.t_cw, &t_bc));
            let key = graph.add_variable(pose);
            if k.fixed {
                graph.fix(key);
            }
            key
        })
        .collect();
    let states = match &window.imu {
        Some(imu) => Some(add_imu(&mut graph, imu, &poses)?),
        None => None,
    };
    let points = graph.add_eliminated_variables(window.points.iter().map(|&(_, p)| p));
    for (o, _) in window.observations.iter().zip(inliers).filter(|(_, i)| **i) {
        let camera = window.keyframes[o.keyframe].camera;
        let gate = match o.measurement {
            Measurement::Mono(_) => CHI2_MONO,
            Measurement::Stereo(_) => CHI2_STEREO,
        };
        let (pose, point) = (poses[o.keyframe], points[o.point]);
        let huber = RobustKernel::Huber(gate.sqrt());
        match &t_bc {
            Some(t_bc) => {
                let factor =
                    BodyReprojection::new(pose, point, t_bc, camera, o.measurement, o.information);
                graph.add_robust_factor(factor, huber).ok()?
            }
            None => {
                let factor = Reprojection::new(pose, point, camera, o.measurement, o.information);
                graph.add_robust_factor(factor, huber).ok()?
            }
        };
    }
    let solver = Solver::new(SolverOptions {
        max_iterations: iterations,
        ..SolverOptions::default()
    });
    solver.solve_with_stop(&mut graph, stop).ok()?;
    for (k, key) in window.keyframes.iter_mut().zip(&poses) {
        let pose = *graph.value(*key)?;
        k.t_cw = t_bc.map_or(pose, |t_bc| pose.compose(&t_bc).inverse());
    }
    for (p, key) in window.points.iter_mut().zip(&points) {
        p.1 = *graph.value(*key)?;
    }
    if let (Some(imu), Some(states)) = (window.imu.as_mut(), states) {
        for ((_, state), keys) in imu.chain.keyframes.iter_mut().zip(&states) {
            state.velocity = *graph.value(keys.velocity)?;
            state.bias = *graph.value(keys.bias)?;
        }
    }
    Some(())
}

/// The chain's velocities and biases as variables on the window's `poses`, and the IMU and
/// bias random-walk factors between consecutive keyframes. The first keyframe's pose is fixed
/// but not its velocity and bias: measured on the simulated indoor-easy seeds 0, 3, 7
/// (sequential), fixing them too gives an ATE of 3.4 / 11.1 / 12.1 mm, leaving them free
/// 5.3 / 7.2 / 9.3 mm.
fn add_imu(
    graph: &mut FactorGraph,
    imu: &WindowImu,
    poses: &[Key<Se3>],
) -> Option<Vec<InertialStateKeys>> {
    let keys: Vec<InertialStateKeys> = imu
        .chain
        .keyframes
        .iter()
        .zip(&imu.index)
        .map(|((_, state), &i)| InertialStateKeys {
            t_wb: poses[i],
            velocity: graph.add_variable(state.velocity),
            bias: graph.add_variable(state.bias),
        })
        .collect();
    for (pim, pair) in imu.chain.preintegrations.iter().zip(keys.windows(2)) {
        let (i, j) = (&pair[0], &pair[1]);
        graph.add_factor(ImuFactor::new(i, j, pim).ok()?).ok()?;
        let walk = BiasRandomWalkFactor::new(i.bias, j.bias, &imu.noise, pim.dt()).ok()?;
        graph.add_factor(walk).ok()?;
    }
    Some(keys)
}

/// Writes the window's free poses and points into the map, and erases the observations that
/// are outliers of the final estimate; what the map lost meanwhile is skipped.
fn write_back(map: &mut Map, window: &Window) {
    for k in window.keyframes.iter().filter(|k| !k.fixed) {
        map.set_keyframe_pose(k.id, k.t_cw);
    }
    if let Some(imu) = &window.imu {
        for (id, state) in &imu.chain.keyframes {
            map.set_keyframe_imu(*id, *state);
        }
    }
    for o in &window.observations {
        if chi2_ok(window, o) {
            continue;
        }
        let kf = window.keyframes[o.keyframe].id;
        let mp = window.points[o.point].0;
        let still = map
            .point(mp)
            .is_some_and(|p| p.observations().get(&kf) == Some(&o.keypoint));
        if still {
            map.erase_observation(mp, kf);
        }
    }
    for (mp, position) in &window.points {
        map.set_point_position(*mp, *position);
    }
}
