//! A run over a whole sequence: a [`System`] fed its frames and IMU samples one after the
//! other on the caller's thread, the trajectory evaluated against the ground truth, the
//! report.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use slam_dataset::Trajectory;
use slam_eval::{Alignment, EvalSettings, evaluate};
use slam_gnss::LocalFrame;
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::OrbConfig;
use slam_orb::bow::Vocabulary;
use slam_vio::{
    Atlas, LocalMappingConfig, LoopClosingConfig, MapId, TrackerConfig, TrackingResult,
    TrackingState,
};

use crate::config::{RgbdCalibration, Rig};
use crate::error::Result;
use crate::mode::Mode;
use crate::outage::{FrameRecord, gps_figures};
use crate::report::{GpsFigures, ImuFigures, RunReport, SkippedFrame};
use crate::sequence::{Images, Sequence};
use crate::system::{
    Depth, Execution, Finished, Georeferenced, GpsSettings, System, largest_map_frames,
};
use crate::truth::GroundTruth;

/// Settings of a run.
#[derive(Debug, Clone, Default)]
pub struct RunSettings {
    /// ORB extraction.
    pub orb: OrbConfig,
    /// Tracking.
    pub tracker: TrackerConfig,
    /// Local mapping.
    pub mapping: LocalMappingConfig,
    /// Local mapping inline after each frame (same input, same output) instead of on its own
    /// thread.
    pub deterministic: bool,
    /// The calibration of an RGB-D sequence (see [`Sequence::rig`]).
    pub rgbd: Option<RgbdCalibration>,
    /// The rig instead of the sequence's own calibration (a settings file's,
    /// [`crate::Settings`]).
    pub rig: Option<Rig>,
    /// The sensors to use; `None`: the most capable the sequence allows, the IMU whenever
    /// there is one ([`Mode::resolve`]).
    pub mode: Option<Mode>,
    /// Loop closing's settings; `None`: no loop closing.
    pub loop_closing: Option<LoopClosingConfig>,
    /// The vocabulary of the keyframe database (loop closing, relocalisation); `None`: the
    /// built-in one ([`crate::load_vocabulary`]).
    pub vocabulary: Option<Arc<Vocabulary>>,
    /// Start from the maps of this file ([`Atlas::load`]; made with the same vocabulary): the
    /// first frame is placed in the active one by relocalisation.
    pub load_map: Option<PathBuf>,
    /// Write the final atlas, every map of it, to this file ([`Atlas::save`]).
    pub save_map: Option<PathBuf>,
    /// Track against the (loaded) map without changing it: no keyframes, so local mapping and
    /// loop closing have nothing to do ([`TrackerConfig::localization_only`]).
    pub localization_only: bool,
    /// The ground truth to evaluate against instead of the sequence's own
    /// ([`GroundTruth::read`] reads a file).
    pub ground_truth: Option<GroundTruth>,
    /// Estimate the camera–IMU time offset online (an inertial mode only): the trajectory's
    /// stamps are then on the IMU's clock, `t_camera + offset` at the final estimate.
    pub estimate_time_offset: bool,
    /// Leave the sequence's GPS fixes unused (by default an inertial run uses them: the GPS
    /// fallback, [`crate::GpsSettings`]).
    pub no_gps: bool,
}

impl RunSettings {
    /// The rig of a run over `sequence`: [`Self::rig`], else the sequence's.
    pub fn rig_of(&self, sequence: &Sequence) -> Result<Rig> {
        self.rig.map_or_else(|| sequence.rig(self.rgbd), Ok)
    }
}

/// The outcome of a run.
#[derive(Debug)]
pub struct Run {
    /// The camera trajectory `T_wc` (the rectified left or the colour camera), world = the
    /// first camera frame of the frame's map (every frame's when the run made one map).
    pub trajectory: Trajectory,
    /// The map of the atlas each pose of `trajectory` is in.
    pub trajectory_maps: Vec<MapId>,
    /// The figures.
    pub report: RunReport,
    /// The keyframes georeferenced by the global GPS fusion ([`Finished::georeferenced`]).
    pub georeferenced: Option<Georeferenced>,
}

/// Runs SLAM over `sequence`: a [`System`] given the sequence's IMU samples, then its frames
/// one after the other; `on_frame(i, result)` sees each frame's result (for a progress
/// display; `None` for a skipped frame).
///
/// Bad input is skipped, not fatal: a frame whose image is missing, does not decode or has the
/// wrong sample depth, or that the system refuses (a stamp not after the frame before it, an
/// image of the wrong size, a depth image without depth), is never given to the tracker; the run goes on with the next frame
/// and the report counts and names it ([`RunReport::skipped`]), so what was tracked before is
/// kept. A sequence whose every frame is skipped is an error (a wrong folder, not a bad frame),
/// and so is a panic of local mapping's thread ([`crate::Error::Panicked`]).
pub fn run(
    name: String,
    sequence: &Sequence,
    settings: &RunSettings,
    mut on_frame: impl FnMut(usize, Option<&TrackingResult>),
) -> Result<Run> {
    let rig = settings.rig_of(sequence)?;
    let mode = Mode::resolve(settings.mode, sequence)?;
    let mut tracker = settings.tracker.clone();
    tracker.localization_only |= settings.localization_only;
    let vocabulary = match &settings.vocabulary {
        Some(v) => Arc::clone(v),
        None => crate::load_vocabulary(None)?,
    };
    let atlas = match &settings.load_map {
        Some(file) => Some(Atlas::load(file, Some(&vocabulary))?),
        None => None,
    };
    let relocalisations = Arc::new(AtomicUsize::new(0));
    let counted = Arc::clone(&relocalisations);
    let records = Arc::new(Mutex::new(Vec::new()));
    let recorded = Arc::clone(&records);
    let (imu_samples, gravity) = sequence.imu();
    let gps = (mode.inertial() && !settings.no_gps)
        .then(|| sequence.gps())
        .flatten();
    let mut system = System::builder(rig, mode)
        .execution(if settings.deterministic {
            Execution::Sequential
        } else {
            Execution::Threaded
        })
        .orb(settings.orb.clone())
        .tracker(tracker)
        .mapping(settings.mapping.clone())
        .loop_closing(settings.loop_closing.clone())
        .vocabulary(Arc::clone(&vocabulary))
        .atlas(atlas)
        .estimate_time_offset(settings.estimate_time_offset)
        .gravity(gravity)
        .gps(
            gps.as_ref()
                .map(|(_, lever_arm)| GpsSettings::new(*lever_arm)),
        )
        .on_pose(move |pose| {
            if let Ok(mut records) = recorded.lock() {
                records.push(FrameRecord::of(pose));
            }
        })
        .on_state(move |change| {
            if change.relocalised() {
                counted.fetch_add(1, Ordering::Relaxed);
            }
        })
        .build()?;
    if mode.inertial() {
        // The system holds each sample until the frame it comes before.
        for sample in imu_samples {
            system.push_imu(sample)?;
        }
    }
    for fix in gps.into_iter().flat_map(|(fixes, _)| fixes) {
        system.push_gps(fix)?;
    }
    let t_bc = system.t_bc();
    let mono = mode == Mode::Mono;
    let timed = match (mono, sequence.is_rgbd(), settings.deterministic) {
        (true, _, true) => "ORB + undistortion + tracking + local mapping",
        (true, _, false) => "ORB + undistortion + tracking",
        (false, true, true) => "ORB + undistortion + depth + tracking + local mapping",
        (false, true, false) => "ORB + undistortion + depth + tracking",
        (false, false, true) => "rectify + 2x ORB + stereo + tracking + local mapping",
        (false, false, false) => "rectify + 2x ORB + stereo + tracking",
    };
    let (mut frame_ms, mut tracked, mut lost, mut imu_only) = (Vec::new(), 0, 0, 0);
    let mut t0 = None;
    let mut skipped = Vec::new();
    for i in 0..sequence.len() {
        let mut skip = |reason: String| {
            let stamp = sequence.stamp_ns(i).map_or(f64::NAN, |ns| ns as f64 * 1e-9);
            skipped.push(SkippedFrame {
                index: i,
                stamp,
                reason,
            });
            on_frame(i, None);
        };
        let (stamp_ns, images) = match sequence.images(i) {
            Ok(read) => read,
            Err(e) => {
                skip(e.to_string());
                continue;
            }
        };
        let t = stamp_ns as f64 * 1e-9;
        let start = Instant::now();
        let result = match &images {
            Images::Stereo(image, _) | Images::Rgbd(image, ..) if mono => {
                system.track_mono(t, image)
            }
            Images::Stereo(left, right) => system.track_stereo(t, left, right),
            Images::Rgbd(gray, depth, lag) => system.track_rgbd(
                t,
                gray,
                Depth {
                    metres: depth,
                    lag: *lag,
                },
            ),
        };
        let result = match result {
            Ok(result) => result,
            Err(e) => {
                let files: Vec<String> = sequence
                    .image_files(i)
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect();
                skip(if files.is_empty() {
                    e.to_string()
                } else {
                    format!("{}: {e}", files.join(", "))
                });
                continue;
            }
        };
        frame_ms.push(start.elapsed().as_secs_f64() * 1e3);
        match result.state {
            TrackingState::Ok => tracked += 1,
            TrackingState::Lost => lost += 1,
            // Tracked, by the IMU: vision comes back by a relocalisation.
            TrackingState::ImuOnly => {
                tracked += 1;
                imu_only += 1;
            }
            TrackingState::Gps => tracked += 1,
            TrackingState::NotInitialized => {}
        }
        if result.t_cw.is_some() {
            t0.get_or_insert(t);
        }
        on_frame(i, Some(&result));
    }
    if let Some(first) = skipped.first().filter(|_| skipped.len() == sequence.len()) {
        return Err(crate::Error::Rig(format!(
            "every frame of the sequence was skipped, the first: {first}"
        )));
    }
    let Finished {
        trajectory,
        trajectory_maps,
        map,
        mapping: stats,
        loops,
        first_keyframe,
        georeferenced,
    } = system.finish()?;
    let map = map.read();
    if let Some(file) = &settings.save_map {
        map.atlas().save(file, Some(&vocabulary))?;
    }
    let time_offset = map
        .imu_initialisation()
        .and_then(|i| i.time_offset)
        .map(|o| o.seconds);
    let truth = settings
        .ground_truth
        .clone()
        .or_else(|| sequence.ground_truth());
    let t_xc = truth.as_ref().map(|truth| truth.t_xc(&rig, &t_bc));
    let truth = truth.as_ref().zip(t_xc.as_ref());
    let evaluated = largest_map_frames(map.atlas(), &trajectory, &trajectory_maps);
    let evaluations = truth.map_or((None, None), |(truth, t_xc)| {
        evaluation(truth, &evaluated, t_xc)
    });
    let gps = {
        let records = records
            .lock()
            .map_or_else(|e| e.into_inner().clone(), |r| r.clone());
        let geo_rmse_m = georeferenced
            .as_ref()
            .zip(truth)
            .zip(sequence.enu_truth())
            .and_then(|((geo, (truth, t_xc)), enu)| {
                geo_rmse(geo, truth, &t_xc.compose(&t_bc.inverse()), enu)
            });
        GpsFigures {
            geo_rmse_m,
            ..gps_figures(
                &records,
                evaluations.0.as_ref(),
                settings.tracker.min_init_keypoints,
            )
        }
    };
    let t0 = t0.unwrap_or(0.0);
    let imu_figures = ImuFigures {
        t_bc_rotation_error_deg: mode
            .inertial()
            .then(|| {
                crate::imu::t_bc_rotation_error_deg(&map, sequence, &rig, &t_bc, first_keyframe)
            })
            .flatten(),
        time_offset_ms: time_offset.map(|s| s * 1e3),
        ..crate::imu::figures(&map, truth, &trajectory, t0)
    };
    let map_size = (map.atlas().keyframe_count(), map.atlas().point_count());
    let report = RunReport::new(
        name,
        frame_ms,
        (tracked, lost),
        map_size,
        evaluations,
        timed,
    )
    .with_mapping(&stats)
    .with_loops(loops.as_ref(), t0)
    .with_relocalisations(relocalisations.load(Ordering::Relaxed))
    .with_maps(map.atlas().map_count())
    .with_imu_only_frames(imu_only)
    .with_skipped(
        skipped,
        mode.inertial()
            .then(|| sequence.skipped_imu_rows().to_vec()),
    )
    .with_imu(imu_figures)
    .with_gps(gps);
    Ok(Run {
        trajectory,
        trajectory_maps,
        report,
        georeferenced,
    })
}

/// The position RMS of the georeferenced keyframes' bodies against the truth's, m: the truth
/// (poses of its frame X, `t_xb` the body in X) taken to its ENU frame by `enu` (the frame
/// and `T_ow`) and from there, through WGS84, to the fusion's ENU frame. `None` when no
/// keyframe has a truth pose.
fn geo_rmse(
    georeferenced: &Georeferenced,
    truth: &GroundTruth,
    t_xb: &Se3,
    (truth_frame, t_ow): (LocalFrame, Se3),
) -> Option<f64> {
    let errors: Vec<f64> = georeferenced
        .keyframes
        .iter()
        .filter_map(|k| {
            let p_w = truth.pose_at(k.t)?.compose(t_xb).translation;
            let g = truth_frame.enu_to_geodetic(&t_ow.act(&p_w));
            Some((georeferenced.frame.geodetic_to_enu(&g) - k.t_ob.translation).norm_squared())
        })
        .collect();
    (!errors.is_empty()).then(|| (errors.iter().sum::<f64>() / errors.len() as f64).sqrt())
}

/// SE(3)- and Sim(3)-aligned evaluations of the camera trajectory against the ground truth.
/// The SE(3) one in the ground truth's frame (camera poses `T_wc` moved to
/// `T_wx = T_wc · T_xc⁻¹`); the Sim(3) one in the camera's (the truth moved to
/// `T_wc = T_wx · T_xc`): a trajectory whose scale is unknown (monocular) cannot be moved by
/// the metric `T_xc` before its scale is found, the truth can.
fn evaluation(
    truth: &GroundTruth,
    trajectory: &Trajectory,
    t_xc: &Se3,
) -> (Option<slam_eval::Evaluation>, Option<slam_eval::Evaluation>) {
    let moved = |t: &Trajectory, by: &Se3| Trajectory {
        stamps: t.stamps.clone(),
        poses: t.poses.iter().map(|pose| pose.compose(by)).collect(),
    };
    let with = |truth: &Trajectory, estimate: &Trajectory, align| {
        let settings = EvalSettings {
            align,
            ..EvalSettings::default()
        };
        evaluate(truth, estimate, &settings).ok()
    };
    let in_truth_frame = moved(trajectory, &t_xc.inverse());
    let truth_of_camera = moved(&truth.trajectory, t_xc);
    (
        with(&truth.trajectory, &in_truth_frame, Alignment::Se3),
        with(&truth_of_camera, trajectory, Alignment::Sim3),
    )
}
