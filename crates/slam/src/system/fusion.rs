//! Global GPS fusion (VINS-Fusion's idea, run once over the finished map): the keyframes'
//! body poses in the ENU frame O, `T_ob`, optimised over a pose graph where Between factors
//! keep the SLAM motion between consecutive keyframes and a robust [`PositionPrior`] per
//! validated fix ties the antenna (the keyframe's pose, the SLAM motion from the keyframe to
//! the fix's time, the lever arm) to the fix's ENU position with its covariance. It runs over
//! the finished keyframes rather than inside the map (no feedback into tracking): the map
//! stays in its own world, the georeferenced trajectory is an output.
//!
//! Only fixes taken while vision tracked are used: across a vision outage there is no SLAM
//! motion to carry them to a keyframe (the frames there are the GPS fallback's own). The
//! outage's Between edge is kept but loose ([`GAP_SIGMA_FLOOR`]): the fixes on each side
//! place each stretch.

use std::path::Path;

use nalgebra::{Vector3, Vector6};
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_gnss::export::{MapFormat, write_track};
use slam_gnss::{Aligner, AlignmentConfig, AlignmentPair, EnuPosition, LocalFrame};
use slam_optim::align::umeyama_weighted;
use slam_optim::factors::{Between, PositionPrior, Prior};
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_optim::{FactorGraph, Key, RobustKernel, Solver, SolverOptions, SqrtInformation};
use slam_vio::{KeyFrameId, Map, TrackingState};

use super::gps::{MAX_PAIRING_GAP, between};
use super::trajectory::TrackedFrame;
use crate::error::{Error, Result};

/// The Between factors' σ as a fraction of the motion they measure, per axis of the rotation
/// (of its angle, rad) and of the translation (of its length, m): 6 %, loose enough that the
/// fixes bend the map's slow drift out (on the outdoor-gps drive 2 % left 0.69 m RMS, 6 %
/// 0.55 m, 10 % 0.57 m, 16 % 0.65 m, 40 % 0.91 m: the fixes' noise comes through).
const MOTION_FRACTION: f64 = 0.06;

/// The Between factors' smallest σ: rotation (rad) and translation (m), for keyframes that
/// barely moved.
const SIGMA_FLOOR: [f64; 2] = [3e-3, 0.03];

/// The σ floor of a Between factor over a stretch vision did not track, rad and m (the GPS
/// fallback's motion: metres and degrees over a 10 s outage), and its fraction of the motion.
const GAP_SIGMA_FLOOR: [f64; 2] = [0.05, 1.0];
const GAP_FRACTION: f64 = 0.1;

/// Huber's threshold on the whitened GPS residual: √χ²(3 dof, 95 %).
const GPS_HUBER: f64 = 2.796;

/// The σ of the gravity-aligned frame's tilt (the gravity direction estimated over the
/// tracked stretch, or the IMU initialisation's), rad: spread over the keyframes' rotation
/// priors, whose information adds up to it.
const TILT_SIGMA: f64 = 0.005;

/// A σ that leaves a component free, m.
const FREE: f64 = 1e3;

/// The fewest fixes the fusion runs with (an initial alignment of O and W needs three).
const MIN_FIXES: usize = 3;

/// A keyframe's body pose in the ENU frame O.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoKeyFrame {
    /// The keyframe.
    pub id: KeyFrameId,
    /// Its stamp, s.
    pub t: f64,
    /// The body (IMU) pose in O.
    pub t_ob: Se3,
}

/// The georeferenced keyframes of a run with GPS (the global fusion's output).
#[derive(Debug, Clone)]
pub struct Georeferenced {
    /// The ENU frame O: the GPS validator's reference (WGS84).
    pub frame: LocalFrame,
    /// The keyframes of the map, oldest first.
    pub keyframes: Vec<GeoKeyFrame>,
    /// The fixes fused.
    pub fixes: usize,
}

impl Georeferenced {
    /// The keyframes' body positions in O, m.
    pub fn positions(&self) -> Vec<Vector3<f64>> {
        self.keyframes.iter().map(|k| k.t_ob.translation).collect()
    }

    /// Writes the keyframes to `path`, the format by its extension: `.geojson` a GeoJSON
    /// LineString, `.kml` a KML one (WGS84 both), anything else the body poses `T_ob` as a
    /// TUM trajectory in O.
    pub fn write(&self, path: &Path) -> Result<()> {
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let format = match extension.as_deref() {
            Some("geojson") => Some(MapFormat::GeoJson),
            Some("kml") => Some(MapFormat::Kml),
            _ => None,
        };
        match format {
            Some(format) => Ok(write_track(
                path,
                format,
                &self.frame,
                &self.positions(),
                "georeferenced keyframes",
            )?),
            None => {
                let stamps = self.keyframes.iter().map(|k| k.t).collect();
                let poses = self.keyframes.iter().map(|k| k.t_ob).collect();
                let trajectory = Trajectory::stamped(stamps, poses)
                    .ok_or_else(|| Error::Rig("keyframe stamps go backwards".into()))?;
                Ok(trajectory.write(path, TrajectoryFormat::Tum)?)
            }
        }
    }
}

/// A vision-tracked frame's body pose in W and the vision stretch (frames without a gap) it
/// is in.
#[derive(Debug, Clone, Copy)]
struct Tracked {
    t: f64,
    t_wb: Se3,
    stretch: usize,
}

/// Fuses `fixes` (stamps on the frames' clock, ENU in `frame`) with the keyframes of `map`:
/// `frames` are the run's posed frames with their final camera poses `t_wc` (the map's
/// world), the camera at `t_bc` and the antenna at `lever_arm` in the body; `gravity` the
/// gravity-aligned frame in W, `R_wg`, when known (then `T_ow` is the 4-DoF fit of
/// `alignment` and gravity holds the tilt), else the rigid fit. `None` when fewer
/// than [`MIN_FIXES`] fixes fall among vision-tracked frames, when they do not determine the
/// alignment, or when the solver fails.
pub(crate) fn fuse(
    map: &Map,
    frames: &[(&TrackedFrame, Se3)],
    t_bc: &Se3,
    lever_arm: &Vector3<f64>,
    fixes: &[(f64, EnuPosition)],
    frame: LocalFrame,
    (gravity, alignment): (Option<So3>, &AlignmentConfig),
) -> Option<Georeferenced> {
    let t_cb = t_bc.inverse();
    let mut tracked: Vec<Tracked> = Vec::new();
    let mut stretch = 0;
    for ((t, _, result), t_wc) in frames {
        if result.state != TrackingState::Ok {
            stretch += 1;
            continue;
        }
        if tracked.last().is_some_and(|p| t - p.t > MAX_PAIRING_GAP) {
            stretch += 1;
        }
        tracked.push(Tracked {
            t: *t,
            t_wb: t_wc.compose(&t_cb),
            stretch,
        });
    }
    let stretch_at = |t: f64| {
        let i = tracked.partition_point(|p| p.t < t);
        tracked.get(i).map(|p| p.stretch)
    };
    let mut keyframes: Vec<(KeyFrameId, f64, Se3, usize)> = map
        .keyframes()
        .filter_map(|k| {
            let s = stretch_at(k.stamp())?;
            Some((k.id(), k.stamp(), k.t_cw().inverse().compose(&t_cb), s))
        })
        .collect();
    keyframes.sort_by(|a, b| a.1.total_cmp(&b.1));
    // Each fix: its keyframe, the antenna in that keyframe's body frame, the antenna in W.
    let mut tied: Vec<Tied<'_>> = Vec::new();
    for (t, position) in fixes {
        let Some(t_wb) = interpolated(&tracked, *t) else {
            continue;
        };
        let stretch = stretch_at(*t)?;
        let Some(k) = (0..keyframes.len())
            .filter(|&k| keyframes[k].3 == stretch)
            .min_by(|&a, &b| {
                (keyframes[a].1 - t)
                    .abs()
                    .total_cmp(&(keyframes[b].1 - t).abs())
            })
        else {
            continue;
        };
        let t_kb = keyframes[k].2.inverse().compose(&t_wb);
        tied.push((k, t_kb.act(lever_arm), t_wb.act(lever_arm), position));
    }
    if tied.len() < MIN_FIXES {
        return None;
    }
    let t_ow = match gravity {
        Some(r_wg) => gravity_aligned_t_ow(&tied, r_wg, alignment)?,
        None => rigid_t_ow(&tied)?,
    };
    let mut graph = FactorGraph::new();
    let keys: Vec<Key<Se3>> = keyframes
        .iter()
        .map(|k| graph.add_variable(t_ow.compose(&k.2)))
        .collect();
    if gravity.is_some() {
        // Gravity holds each keyframe's tilt (the fixes' metres of vertical noise would tip
        // the map by degrees); the yaw is held as loosely, the fit's of every fix.
        let tilt = TILT_SIGMA * (keys.len() as f64).sqrt();
        let sigmas = Vector6::new(tilt, tilt, tilt, FREE, FREE, FREE);
        let info = SqrtInformation::from_sigmas(&sigmas, "gravity").ok()?;
        for key in &keys {
            let t_ob = *graph.value(*key)?;
            graph.add_factor(Prior::new(*key, &t_ob, info)).ok()?;
        }
    }
    for (i, pair) in keyframes.windows(2).enumerate() {
        let t_ij = pair[0].2.inverse().compose(&pair[1].2);
        let (fraction, floor) = if pair[0].3 == pair[1].3 {
            (MOTION_FRACTION, SIGMA_FLOOR)
        } else {
            (GAP_FRACTION, GAP_SIGMA_FLOOR)
        };
        let xi = t_ij.log();
        let rotation = fraction * xi.fixed_rows::<3>(0).norm() + floor[0];
        let translation = fraction * t_ij.translation.norm() + floor[1];
        let sigmas = Vector6::new(
            rotation,
            rotation,
            rotation,
            translation,
            translation,
            translation,
        );
        let info = SqrtInformation::from_sigmas(&sigmas, "keyframe motion").ok()?;
        graph
            .add_factor(Between::new(keys[i], keys[i + 1], &t_ij, info))
            .ok()?;
    }
    for (k, antenna_b, _, position) in &tied {
        let info =
            SqrtInformation::from_information(&position.covariance.try_inverse()?, "GPS fix")
                .ok()?;
        let factor = PositionPrior::new(keys[*k], *antenna_b, position.enu, info);
        graph
            .add_robust_factor(factor, RobustKernel::Huber(GPS_HUBER))
            .ok()?;
    }
    let solver = Solver::new(SolverOptions {
        max_iterations: 50,
        ..SolverOptions::default()
    });
    solver.solve(&mut graph).ok()?;
    let keyframes = keyframes
        .iter()
        .zip(&keys)
        .map(|(k, key)| {
            Some(GeoKeyFrame {
                id: k.0,
                t: k.1,
                t_ob: *graph.value(*key)?,
            })
        })
        .collect::<Option<Vec<_>>>()?;
    Some(Georeferenced {
        frame,
        keyframes,
        fixes: tied.len(),
    })
}

/// A fix tied to a keyframe: the keyframe's index, the antenna in its body frame, the
/// antenna in W, the fix.
type Tied<'a> = (usize, Vector3<f64>, Vector3<f64>, &'a EnuPosition);

/// `T_ow` from the antenna positions and `R_wg` (the gravity-aligned frame in W): slam-gnss's
/// 4-DoF fit (yaw and translation, its outlier gate) over every fix.
fn gravity_aligned_t_ow(tied: &[Tied<'_>], r_wg: So3, alignment: &AlignmentConfig) -> Option<Se3> {
    let mut aligner = Aligner::new(AlignmentConfig {
        window: f64::INFINITY,
        max_pairs: usize::MAX,
        ..alignment.clone()
    });
    for (t, (_, _, slam, fix)) in tied.iter().enumerate().map(|(i, f)| (i as f64, f)) {
        aligner
            .push(AlignmentPair {
                t,
                slam: r_wg.inverse_act(slam),
                enu: fix.enu,
                weight: fix.covariance[(0, 0)].recip(),
            })
            .ok()?;
    }
    let fit = aligner.estimate().ok()?;
    Some(
        Se3::new(r_wg, Vector3::zeros())
            .compose(&fit.t_wo)
            .inverse(),
    )
}

/// `T_ow` from the antenna positions alone: the rigid fit weighted by the horizontal
/// information (the tilt as well determined as the fixes' spread allows).
fn rigid_t_ow(tied: &[Tied<'_>]) -> Option<Se3> {
    let slam: Vec<Vector3<f64>> = tied.iter().map(|f| f.2).collect();
    let enu: Vec<Vector3<f64>> = tied.iter().map(|f| f.3.enu).collect();
    let weights: Vec<f64> = tied
        .iter()
        .map(|f| f.3.covariance[(0, 0)].recip())
        .collect();
    let fit = umeyama_weighted(&slam, &enu, &weights, false).ok()?;
    (fit.rank >= 2).then(|| Se3::new(fit.transform.rotation, fit.transform.translation))
}

/// The body pose at `t` between the two vision-tracked frames of one stretch around it.
fn interpolated(tracked: &[Tracked], t: f64) -> Option<Se3> {
    let after = tracked.partition_point(|p| p.t < t);
    let b = tracked.get(after)?;
    let a = tracked.get(after.checked_sub(1)?)?;
    if a.stretch != b.stretch || b.t - a.t > MAX_PAIRING_GAP || b.t <= a.t {
        return None;
    }
    Some(between(&a.t_wb, &b.t_wb, (t - a.t) / (b.t - a.t)))
}
