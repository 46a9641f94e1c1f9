//! Today's pipeline over a whole sequence, frame after frame on the caller's thread: stereo or
//! RGB-D visual odometry, the trajectory and its evaluation against the ground truth.

use std::time::Instant;

use slam_dataset::Trajectory;
use slam_eval::{Alignment, EvalSettings, evaluate};
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::OrbConfig;
use slam_vio::{TrackerConfig, TrackingResult, TrackingState};

use crate::config::Cameras;
use crate::error::Result;
use crate::report::RunReport;
use crate::sequence::{Images, Sequence, TruthFrame};

/// Settings of a run.
#[derive(Debug, Clone, Default)]
pub struct RunSettings {
    /// ORB extraction.
    pub orb: OrbConfig,
    /// Tracking.
    pub tracker: TrackerConfig,
    /// The camera model and `bf` of an RGB-D sequence (see [`Sequence::rig`]).
    pub rgbd: Option<(slam_camera::Camera, f64)>,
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
/// a progress display; `None` for a rejected frame). A frame the front end rejects (a depth image without depth, an image
/// of the wrong size) counts as lost; an image that cannot be read stops the run.
pub fn run(
    name: String,
    sequence: &Sequence,
    settings: &RunSettings,
    mut on_frame: impl FnMut(usize, Option<&TrackingResult>),
) -> Result<Run> {
    let rig = sequence.rig(settings.rgbd)?;
    let (mut tracker, mut inserter) = slam_vio::sequential(settings.tracker.clone());
    let (stereo, rgbd, t_bc, timed) = match rig.cameras {
        Cameras::Rgbd { .. } => (
            None,
            Some(rig.rgbd_front_end(&settings.orb)?),
            Se3::identity(),
            "ORB + undistortion + depth + tracking",
        ),
        _ => {
            let setup = rig.stereo_front_end(&settings.orb)?;
            (
                Some(setup.front_end),
                None,
                setup.t_bc,
                "rectify + 2x ORB + stereo + tracking",
            )
        }
    };
    let (mut stamps, mut t_wc) = (Vec::new(), Vec::new());
    let (mut frame_ms, mut tracked, mut lost) = (Vec::new(), 0, 0);
    for i in 0..sequence.len() {
        let (stamp_ns, images) = sequence.images(i)?;
        let t = stamp_ns as f64 * 1e-9;
        let start = Instant::now();
        let frame = match (&images, &stereo, &rgbd) {
            (Images::Stereo(l, r), Some(front), _) => front.frame(i as u64, t, l, r),
            (Images::Rgbd(g, d), _, Some(front)) => front.frame(i as u64, t, g, d),
            _ => return Err(crate::Error::Rig("images do not fit the rig".into())),
        };
        let result = frame.ok().map(|frame| {
            let result = tracker.track(frame);
            inserter.run();
            result
        });
        frame_ms.push(start.elapsed().as_secs_f64() * 1e3);
        match result.as_ref().map_or(TrackingState::Lost, |r| r.state) {
            TrackingState::Ok => tracked += 1,
            TrackingState::Lost => lost += 1,
            TrackingState::NotInitialized => {}
        }
        if let Some(t_cw) = result.as_ref().and_then(|r| r.t_cw) {
            stamps.push(t);
            t_wc.push(t_cw.inverse());
        }
        on_frame(i, result.as_ref());
    }
    let trajectory = Trajectory::stamped(stamps, t_wc)
        .ok_or_else(|| crate::Error::Rig("frame stamps go backwards".into()))?;
    let evaluations = evaluation(sequence, &trajectory, &t_bc);
    let map_size = {
        let map = tracker.map().read();
        (map.keyframe_count(), map.point_count())
    };
    let report = RunReport::new(
        name,
        frame_ms,
        (tracked, lost),
        map_size,
        evaluations,
        timed,
    );
    Ok(Run { trajectory, report })
}

/// SE(3)- and Sim(3)-aligned evaluations of the camera trajectory against the ground truth,
/// in the ground truth's frame (camera poses moved to the body by `t_bc`).
fn evaluation(
    sequence: &Sequence,
    trajectory: &Trajectory,
    t_bc: &Se3,
) -> (Option<slam_eval::Evaluation>, Option<slam_eval::Evaluation>) {
    let Some((truth, frame)) = sequence.ground_truth() else {
        return (None, None);
    };
    let estimate = match frame {
        TruthFrame::Camera => trajectory.clone(),
        TruthFrame::Body => {
            let t_cb = t_bc.inverse();
            let t_wb = trajectory
                .poses
                .iter()
                .map(|t_wc| t_wc.compose(&t_cb))
                .collect();
            Trajectory {
                stamps: trajectory.stamps.clone(),
                poses: t_wb,
            }
        }
    };
    let with = |align| {
        let settings = EvalSettings {
            align,
            ..EvalSettings::default()
        };
        evaluate(&truth, &estimate, &settings).ok()
    };
    (with(Alignment::Se3), with(Alignment::Sim3))
}
