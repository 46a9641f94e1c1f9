//! The camera trajectory of the frames tracked so far, on the map as it is now.

use std::collections::BTreeMap;

use slam_dataset::Trajectory;
use slam_optim::lie::{LieGroup, Se3};
use slam_vio::{Atlas, KeyFrameId, Map, MapId, TrackingResult};

use crate::error::Result;

/// A frame with a pose: its stamp (s), id and what tracking made of it.
pub(crate) type TrackedFrame = (f64, u64, TrackingResult);

/// The camera trajectory `T_wc`, as ORB-SLAM2 saves it: a frame that became a keyframe takes
/// the keyframe's pose, any other its pose relative to its reference keyframe on that
/// keyframe's pose (so local BA's and loop closing's corrections reach every frame), and a
/// frame without a reference its pose when tracked; each in the world of the atlas's map it
/// was tracked in (keyframe ids are unique over the atlas), or of the map that one was merged
/// into, which comes with it. Keyframes
/// before `first_new` (a loaded map's) are no frame's of this run. With the camera–IMU time
/// offset estimated, the stamps are on the IMU's clock (`t_camera + offset`, the active map's
/// final estimate).
pub(crate) fn trajectory(
    atlas: &Atlas,
    frames: &[TrackedFrame],
    first_new: KeyFrameId,
) -> Result<(Trajectory, Vec<MapId>)> {
    let keyframe_of: BTreeMap<u64, KeyFrameId> = atlas
        .maps()
        .flat_map(Map::keyframes)
        .filter(|k| k.id() >= first_new)
        .map(|k| (k.frame_id(), k.id()))
        .collect();
    let offset = atlas
        .active()
        .imu_initialisation()
        .and_then(|i| i.time_offset)
        .map(|o| o.seconds);
    let (posed, maps): (Vec<(f64, Se3)>, Vec<MapId>) = frames
        .iter()
        .filter_map(|(t, id, result)| {
            let own = keyframe_of.get(id).and_then(|kf| atlas.keyframe_pose(*kf));
            let via_reference = || {
                let (r, t_cr) = result.reference?;
                Some(t_cr.compose(&atlas.keyframe_pose(r)?))
            };
            // A frame of a map merged since is in the world of the map it went into.
            let (map, t_into_map) = atlas.resolve(result.map);
            let tracked = || Some(result.t_cw?.compose(&t_into_map.inverse()));
            let t_cw = own.or_else(via_reference).or_else(tracked)?;
            Some(((offset.map_or(*t, |o| t + o), t_cw.inverse()), map))
        })
        .unzip();
    let (stamps, t_wc) = posed.into_iter().unzip();
    let trajectory = Trajectory::stamped(stamps, t_wc)
        .ok_or_else(|| crate::Error::Rig("frame stamps go backwards".into()))?;
    Ok((trajectory, maps))
}

/// The poses of `trajectory` in the map with the most keyframes, what is evaluated against the
/// ground truth (ORB-SLAM3 saves that map's trajectory): the maps are in worlds of their own.
pub(crate) fn largest_map_frames(
    atlas: &Atlas,
    trajectory: &Trajectory,
    maps: &[MapId],
) -> Trajectory {
    let Some(largest) = atlas.maps().max_by_key(|m| m.keyframe_count()).map(Map::id) else {
        return trajectory.clone();
    };
    if maps.iter().all(|m| *m == largest) {
        return trajectory.clone();
    }
    let kept: Vec<usize> = (0..maps.len()).filter(|&i| maps[i] == largest).collect();
    Trajectory {
        stamps: trajectory
            .stamps
            .as_ref()
            .map(|stamps| kept.iter().map(|&i| stamps[i]).collect()),
        poses: kept.iter().map(|&i| trajectory.poses[i]).collect(),
    }
}
