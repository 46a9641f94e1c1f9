//! How a run bridged its vision outages: the GPS fallback's accuracy against the ground truth
//! over the frames it carried, and how soon vision tracked again once the images came back.

use slam_eval::Evaluation;
use slam_vio::TrackingState;

use crate::report::GpsFigures;
use crate::sequence::nearest_index;
use crate::system::FramePose;

/// Largest gap between a frame's stamp and the evaluated pose taken for it, s.
const MAX_STAMP_GAP: f64 = 1e-3;

/// What a run needs of a frame's [`FramePose`] for [`gps_figures`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameRecord {
    t: f64,
    state: TrackingState,
    keypoints: usize,
}

impl FrameRecord {
    /// The record of `pose`.
    pub(crate) fn of(pose: &FramePose) -> Self {
        Self {
            t: pose.t,
            state: pose.state,
            keypoints: pose.keypoints,
        }
    }
}

/// The figures over `frames` (every frame in order): the position RMS and the largest heading
/// error (about the truth world's z axis, which is up) of the frames the GPS fallback carried,
/// taken from `se3` (the SE(3)-aligned evaluation of the body trajectory against the truth),
/// and the most frames any outage took to be tracked by vision again from the first with
/// images back (at least `min_keypoints` keypoints: a black or blurred frame has few). `null`s
/// where nothing was measured.
pub(crate) fn gps_figures(
    frames: &[FrameRecord],
    se3: Option<&Evaluation>,
    min_keypoints: usize,
) -> GpsFigures {
    let gps_frames = frames
        .iter()
        .filter(|f| f.state == TrackingState::Gps)
        .count();
    let (mut sum2, mut n, mut heading) = (0.0, 0usize, None::<f64>);
    if let Some(evaluation) = se3 {
        for frame in frames.iter().filter(|f| f.state == TrackingState::Gps) {
            let Some(i) = nearest_index(&evaluation.stamps, frame.t)
                .filter(|&i| (evaluation.stamps[i] - frame.t).abs() <= MAX_STAMP_GAP)
            else {
                continue;
            };
            sum2 += evaluation.errors[i].powi(2);
            n += 1;
            let e = evaluation.aligned[i].rotation.matrix()
                * evaluation.reference[i].rotation.matrix().transpose();
            let yaw = e[(1, 0)].atan2(e[(0, 0)]).abs().to_degrees();
            heading = Some(heading.map_or(yaw, |h| h.max(yaw)));
        }
    }
    GpsFigures {
        gps_frames,
        gps_outage_rms_m: (n > 0).then(|| (sum2 / n as f64).sqrt()),
        gps_outage_heading_deg: heading,
        resumed_after_frames: resumed_after_frames(frames, min_keypoints),
        ..GpsFigures::default()
    }
}

/// The most frames with images (at least `min_keypoints` keypoints) that any stretch without
/// vision, after vision had tracked, held before vision tracked again; `None` when no such
/// stretch ended.
fn resumed_after_frames(frames: &[FrameRecord], min_keypoints: usize) -> Option<usize> {
    let (mut worst, mut tracked_before, mut waiting) = (None::<usize>, false, None::<usize>);
    for frame in frames {
        if frame.state == TrackingState::Ok {
            if let Some(frames_with_images) = waiting.take() {
                worst = Some(worst.map_or(frames_with_images, |w| w.max(frames_with_images)));
            }
            tracked_before = true;
        } else if tracked_before {
            let with_images = waiting.get_or_insert(0);
            *with_images += usize::from(frame.keypoints >= min_keypoints);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(state: TrackingState, keypoints: usize) -> FrameRecord {
        FrameRecord {
            t: 0.0,
            state,
            keypoints,
        }
    }

    /// Black frames of an outage do not count; the frames with images that vision took to
    /// come back do, the worst outage's.
    #[test]
    fn resumption_counts_the_frames_with_images_until_vision_tracks() {
        use TrackingState::{Gps, Lost, NotInitialized, Ok};
        let frames = [
            record(NotInitialized, 0),
            record(Ok, 900),
            record(Gps, 0),
            record(Gps, 0),
            record(Gps, 800),
            record(Lost, 850),
            record(Ok, 900),
            record(Gps, 0),
            record(Ok, 900),
            record(Lost, 900),
        ];
        assert_eq!(resumed_after_frames(&frames, 500), Some(2));
        assert_eq!(resumed_after_frames(&frames[..4], 500), None);
        let figures = gps_figures(&frames, None, 500);
        assert_eq!(figures.gps_frames, 4);
        assert!(figures.gps_outage_rms_m.is_none() && figures.gps_outage_heading_deg.is_none());
    }
}
