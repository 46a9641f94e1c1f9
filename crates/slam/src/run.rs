//! Today's pipeline over a whole sequence: stereo or RGB-D tracking frame after frame on the
//! caller's thread, local mapping inline after each frame (deterministic) or on its own
//! thread, the trajectory and its evaluation against the ground truth.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use slam_dataset::Trajectory;
use slam_eval::{Alignment, EvalSettings, evaluate};
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::OrbConfig;
use slam_orb::bow::Vocabulary;
use slam_vio::{
    KeyFrameId, LocalMapping, LocalMappingConfig, LoopClosing, LoopClosingConfig, LoopStats, Map,
    MapStore, MappingStats, MonocularFrontEnd, RgbdFrontEnd, StereoFrontEnd, Tracker,
    TrackerConfig, TrackingResult, TrackingState,
};

use crate::config::{Cameras, RgbdCalibration};
use crate::error::Result;
use crate::imu::ImuFeed;
use crate::mode::Mode;
use crate::report::{ImuFigures, RunReport, SkippedFrame};
use crate::sequence::{Images, Sequence};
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
    /// The sensors to use; `None`: the most capable the sequence allows, the IMU whenever
    /// there is one ([`Mode::resolve`]).
    pub mode: Option<Mode>,
    /// Loop closing's settings; `None`: no loop closing.
    pub loop_closing: Option<LoopClosingConfig>,
    /// The vocabulary of the keyframe database (loop closing, relocalisation); `None`: the
    /// built-in one ([`crate::load_vocabulary`]).
    pub vocabulary: Option<Arc<Vocabulary>>,
    /// Start from the map of this file ([`Map::load`]; made with the same vocabulary): the
    /// first frame is placed in it by relocalisation.
    pub load_map: Option<PathBuf>,
    /// Write the final map to this file ([`Map::save`]).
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
}

/// The outcome of a run.
#[derive(Debug)]
pub struct Run {
    /// The camera trajectory `T_wc` (the rectified left or the colour camera), world = the
    /// first camera frame.
    pub trajectory: Trajectory,
    /// The figures.
    pub report: RunReport,
}

/// Runs visual odometry over `sequence`; `on_frame(i, result)` sees each frame's result (for
/// a progress display; `None` for a skipped frame).
///
/// Bad input is skipped, not fatal: a frame whose image is missing, does not decode or has the
/// wrong sample depth, or that the front end refuses (an image of the wrong size, a depth
/// image without depth), is never given to the tracker; the run goes on with the next frame
/// and the report counts and names it ([`RunReport::skipped`]), so what was tracked before is
/// kept. A sequence whose every frame is skipped is an error (a wrong folder, not a bad frame),
/// and so is a panic of local mapping's thread ([`crate::Error::Panicked`]).
pub fn run(
    name: String,
    sequence: &Sequence,
    settings: &RunSettings,
    mut on_frame: impl FnMut(usize, Option<&TrackingResult>),
) -> Result<Run> {
    let rig = sequence.rig(settings.rgbd)?;
    let mode = Mode::resolve(settings.mode, sequence)?;
    let mut tracker_config = settings.tracker.clone();
    if mode.inertial() {
        tracker_config
            .imu_keyframe_interval
            .get_or_insert(crate::imu::KEYFRAME_INTERVAL);
    }
    tracker_config.localization_only |= settings.localization_only;
    let vocabulary = match &settings.vocabulary {
        Some(v) => Arc::clone(v),
        None => crate::load_vocabulary(None)?,
    };
    let map = match &settings.load_map {
        Some(file) => Map::load(file, Some(&vocabulary))?,
        None => Map::new(),
    };
    // The frames of this run that became keyframes take the keyframes' final poses; those of
    // a loaded map came from another run.
    let first_new_keyframe = KeyFrameId(map.latest_keyframe().map_or(0, |k| k.id().0 + 1));
    let store = Arc::new(MapStore::from(map));
    let (sink, queue) = slam_vio::tracking::keyframe_channel();
    let local_mapping = LocalMapping::new(
        Arc::clone(&store),
        queue,
        &tracker_config,
        settings.mapping.clone(),
    );
    let mut tracker = Tracker::new(tracker_config, store, sink);
    let (front_end, t_bc) = match (&rig.cameras, mode) {
        (_, Mode::Mono) => {
            let (front_end, t_bc) = rig.mono_front_end(&settings.orb)?;
            (FrontEnd::Mono(front_end), t_bc)
        }
        (Cameras::Rgbd { camera, .. }, _) => (
            FrontEnd::Rgbd(rig.rgbd_front_end(&settings.orb)?),
            camera.t_bc,
        ),
        _ => {
            let setup = rig.stereo_front_end(&settings.orb)?;
            (FrontEnd::Stereo(Box::new(setup.front_end)), setup.t_bc)
        }
    };
    let timed = front_end.timed(settings.deterministic);
    if settings.estimate_time_offset && !mode.inertial() {
        return Err(crate::Error::Rig(format!(
            "the time offset is the camera's to the IMU: mode {mode:?} has none"
        )));
    }
    // With the offset estimated, a frame's IMU interval may end after its stamp.
    let imu_ahead = if settings.estimate_time_offset {
        slam_vio::inertial::MAX_TIME_OFFSET
    } else {
        0.0
    };
    let (mut imu, local_mapping) = if mode.inertial() {
        let (feed, mut initialiser) = ImuFeed::new(sequence, &rig, &t_bc)?;
        tracker = tracker.with_imu(*initialiser.params(), *initialiser.t_bc());
        if settings.estimate_time_offset {
            initialiser = initialiser.with_time_offset_estimation();
        }
        (Some(feed), local_mapping.with_imu(initialiser))
    } else {
        (None, local_mapping)
    };
    tracker = tracker.with_vocabulary(Arc::clone(&vocabulary));
    let local_mapping = local_mapping.with_vocabulary(Arc::clone(&vocabulary));
    // Loop closing corrects by SE3: a monocular map's scale drift needs Sim3, not built yet.
    let loop_closing = settings
        .loop_closing
        .as_ref()
        .filter(|_| mode != Mode::Mono);
    let local_mapping = match loop_closing {
        Some(config) => {
            let map = Arc::clone(local_mapping.map());
            local_mapping.with_loop_closing(LoopClosing::new(map, config.clone()))
        }
        None => local_mapping,
    };
    let mut mapping = Mapping::start(local_mapping, settings.deterministic)?;
    let mut frames: Vec<(f64, u64, TrackingResult)> = Vec::new();
    let (mut frame_ms, mut tracked, mut lost) = (Vec::new(), 0, 0);
    let (mut relocalisations, mut was_lost, mut imu_only) = (0, false, 0);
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
        if let Some(imu) = imu.as_mut() {
            imu.feed_until(t + imu_ahead, &mut tracker);
        }
        let start = Instant::now();
        let frame = match (&images, &front_end) {
            (Images::Stereo(l, r), FrontEnd::Stereo(front)) => front.frame(i as u64, t, l, r),
            (Images::Rgbd(g, d, lag), FrontEnd::Rgbd(front)) => {
                front.frame(i as u64, t, g, d).map(|mut frame| {
                    frame.depth_lag = *lag;
                    frame
                })
            }
            (Images::Stereo(image, _) | Images::Rgbd(image, ..), FrontEnd::Mono(front)) => {
                front.frame(i as u64, t, image)
            }
            _ => return Err(crate::Error::Rig("images do not fit the rig".into())),
        };
        let frame = match frame {
            Ok(frame) => frame,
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
        let result = tracker.track(frame);
        mapping.after_frame();
        frame_ms.push(start.elapsed().as_secs_f64() * 1e3);
        match result.state {
            TrackingState::Ok => {
                tracked += 1;
                relocalisations += usize::from(was_lost);
                was_lost = false;
            }
            TrackingState::Lost => {
                lost += 1;
                was_lost = true;
            }
            // Tracked, by the IMU: vision comes back by a relocalisation.
            TrackingState::ImuOnly => {
                tracked += 1;
                imu_only += 1;
                was_lost = true;
            }
            TrackingState::NotInitialized => {}
        }
        on_frame(i, Some(&result));
        if result.t_cw.is_some() {
            frames.push((t, i as u64, result));
        }
    }
    if let Some(first) = skipped.first().filter(|_| skipped.len() == sequence.len()) {
        return Err(crate::Error::Rig(format!(
            "every frame of the sequence was skipped, the first: {first}"
        )));
    }
    let (stats, loops) = mapping.finish()?;
    let map = tracker.map().read();
    if let Some(file) = &settings.save_map {
        map.save(file, Some(&vocabulary))?;
    }
    let time_offset = map
        .imu_initialisation()
        .and_then(|i| i.time_offset)
        .map(|o| o.seconds);
    let mut trajectory = final_trajectory(&map, &frames, first_new_keyframe)?;
    if let Some(offset) = time_offset {
        trajectory
            .stamps
            .iter_mut()
            .flatten()
            .for_each(|t| *t += offset);
    }
    let truth = settings
        .ground_truth
        .clone()
        .or_else(|| sequence.ground_truth());
    let t_xc = truth.as_ref().map(|truth| truth.t_xc(&rig, &t_bc));
    let truth = truth.as_ref().zip(t_xc.as_ref());
    let evaluations = truth.map_or((None, None), |(truth, t_xc)| {
        evaluation(truth, &trajectory, t_xc)
    });
    let t0 = frames.first().map_or(0.0, |f| f.0);
    let imu_figures = ImuFigures {
        t_bc_rotation_error_deg: mode
            .inertial()
            .then(|| {
                crate::imu::t_bc_rotation_error_deg(&map, sequence, &rig, &t_bc, first_new_keyframe)
            })
            .flatten(),
        time_offset_ms: time_offset.map(|s| s * 1e3),
        ..crate::imu::figures(&map, truth, &trajectory, t0)
    };
    let map_size = (map.keyframe_count(), map.point_count());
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
    .with_relocalisations(relocalisations)
    .with_imu_only_frames(imu_only)
    .with_skipped(
        skipped,
        mode.inertial()
            .then(|| sequence.skipped_imu_rows().to_vec()),
    )
    .with_imu(imu_figures);
    Ok(Run { trajectory, report })
}

/// The front end of the run's mode.
enum FrontEnd {
    Stereo(Box<StereoFrontEnd>),
    Rgbd(RgbdFrontEnd),
    Mono(MonocularFrontEnd),
}

impl FrontEnd {
    /// What a frame's time covers.
    fn timed(&self, deterministic: bool) -> &'static str {
        match (self, deterministic) {
            (Self::Stereo(_), false) => "rectify + 2x ORB + stereo + tracking",
            (Self::Stereo(_), true) => "rectify + 2x ORB + stereo + tracking + local mapping",
            (Self::Rgbd(_), false) => "ORB + undistortion + depth + tracking",
            (Self::Rgbd(_), true) => "ORB + undistortion + depth + tracking + local mapping",
            (Self::Mono(_), false) => "ORB + undistortion + tracking",
            (Self::Mono(_), true) => "ORB + undistortion + tracking + local mapping",
        }
    }
}

/// Local mapping inline after each frame, or on its own thread.
enum Mapping {
    Sequential(Box<LocalMapping>),
    Threaded(slam_vio::LocalMappingThread),
}

impl Mapping {
    fn start(local_mapping: LocalMapping, deterministic: bool) -> Result<Self> {
        Ok(if deterministic {
            Self::Sequential(Box::new(local_mapping))
        } else {
            let thread = local_mapping
                .spawn()
                .map_err(|e| crate::Error::Rig(format!("cannot start local mapping: {e}")))?;
            Self::Threaded(thread)
        })
    }

    fn after_frame(&mut self) {
        if let Self::Sequential(m) = self {
            m.run();
        }
    }

    /// Maps what is left and returns the statistics of local mapping and loop closing; an
    /// error if its thread panicked.
    fn finish(self) -> Result<(MappingStats, Option<LoopStats>)> {
        let stats = |m: &LocalMapping| {
            let loops = m.loop_closing().map(|l| l.stats().clone());
            (m.stats().clone(), loops)
        };
        match self {
            Self::Sequential(m) => Ok(stats(&m)),
            Self::Threaded(t) => t
                .finish()
                .map(|m| stats(&m))
                .ok_or(crate::Error::Panicked("local mapping")),
        }
    }
}

/// The camera trajectory `T_wc` at the end of the run, as ORB-SLAM2 saves it: a frame that
/// became a keyframe takes the keyframe's final pose, any other its pose relative to its
/// reference keyframe on that keyframe's final pose (so local BA's corrections reach every
/// frame), and a frame without a reference its pose when tracked. Keyframes before
/// `first_new` (a loaded map's) are no frame's of this run.
fn final_trajectory(
    map: &Map,
    frames: &[(f64, u64, TrackingResult)],
    first_new: KeyFrameId,
) -> Result<Trajectory> {
    let keyframe_of: BTreeMap<u64, KeyFrameId> = map
        .keyframes()
        .filter(|k| k.id() >= first_new)
        .map(|k| (k.frame_id(), k.id()))
        .collect();
    let (stamps, t_wc) = frames
        .iter()
        .filter_map(|(t, id, result)| {
            let own = keyframe_of.get(id).and_then(|kf| map.keyframe_pose(*kf));
            let via_reference = || {
                let (r, t_cr) = result.reference?;
                Some(t_cr.compose(&map.keyframe_pose(r)?))
            };
            let t_cw = own.or_else(via_reference).or(result.t_cw)?;
            Some((*t, t_cw.inverse()))
        })
        .unzip();
    Trajectory::stamped(stamps, t_wc)
        .ok_or_else(|| crate::Error::Rig("frame stamps go backwards".into()))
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
