//! The camera trajectory of the frames tracked so far, on the map as it is now.

use std::collections::BTreeMap;

use slam_dataset::Trajectory;
use slam_optim::lie::LieGroup;
use slam_vio::{KeyFrameId, Map, TrackingResult};

use crate::error::Result;

/// A frame with a pose: its stamp (s), id and what tracking made of it.
pub(crate) type TrackedFrame = (f64, u64, TrackingResult);

/// The camera trajectory `T_wc`, as ORB-SLAM2 saves it: a frame that became a keyframe takes
/// the keyframe's pose in `map`, any other its pose relative to its reference keyframe on that
/// keyframe's pose (so local BA's and loop closing's corrections reach every frame), and a
/// frame without a reference its pose when tracked. Keyframes before `first_new` (a loaded
/// map's) are no frame's of this run. With the camera–IMU time offset estimated, the stamps
/// are on the IMU's clock (`t_camera + offset`, the map's final estimate).
pub(crate) fn trajectory(
    map: &Map,
    frames: &[TrackedFrame],
    first_new: KeyFrameId,
) -> Result<Trajectory> {
    let keyframe_of: BTreeMap<u64, KeyFrameId> = map
        .keyframes()
        .filter(|k| k.id() >= first_new)
        .map(|k| (k.frame_id(), k.id()))
        .collect();
    let offset = map
        .imu_initialisation()
        .and_then(|i| i.time_offset)
        .map(|o| o.seconds);
    let (stamps, t_wc) = frames
        .iter()
        .filter_map(|(t, id, result)| {
            let own = keyframe_of.get(id).and_then(|kf| map.keyframe_pose(*kf));
            let via_reference = || {
                let (r, t_cr) = result.reference?;
                Some(t_cr.compose(&map.keyframe_pose(r)?))
            };
            let t_cw = own.or_else(via_reference).or(result.t_cw)?;
            Some((offset.map_or(*t, |o| t + o), t_cw.inverse()))
        })
        .unzip();
    Trajectory::stamped(stamps, t_wc)
        .ok_or_else(|| crate::Error::Rig("frame stamps go backwards".into()))
}
