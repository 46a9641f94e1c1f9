//! Tracking on constructed frames: exact projections of known points with distinct descriptors,
//! so that what decides the outcome is the geometry, not the feature extraction.

use nalgebra::{UnitQuaternion, Vector3};
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::{LieGroup, Se3, So3};

use super::*;
use crate::pipeline;
use crate::test_scene::{self, descriptor};

const CAMERA: StereoPinhole = StereoPinhole {
    fx: 500.0,
    fy: 500.0,
    cx: 320.0,
    cy: 240.0,
    bf: 50.0,
};

/// Uniform in `[0, 1)` from a counter.
fn uniform(i: u64) -> f64 {
    (descriptor(i)[0] as f64 + descriptor(i)[1] as f64 * 256.0) / 65536.0
}

/// The frame seeing `points` from `t_cw` with depth, not yet tracked.
fn observe(id: u64, t_cw: &Se3, points: &[Vector3<f64>]) -> Frame {
    let mut frame = test_scene::observe(id, CAMERA, t_cw, points, true);
    frame.t_cw = None;
    frame
}

/// `T_cw` of a camera at `centre` turned by `yaw_deg` about its y axis.
fn camera(centre: Vector3<f64>, yaw_deg: f64) -> Se3 {
    let r = So3::from_quaternion(UnitQuaternion::from_euler_angles(
        0.0,
        yaw_deg.to_radians(),
        0.0,
    ));
    Se3::new(r, centre).inverse()
}

/// Tracks the frames of `points` seen from `poses` (the first starts the map); the results.
fn track(points: &[Vector3<f64>], poses: &[Se3], config: TrackerConfig) -> Vec<TrackingResult> {
    let (mut tracker, mut mapping) = pipeline(config, Default::default());
    poses
        .iter()
        .enumerate()
        .map(|(i, t_cw)| {
            let result = tracker.track(observe(i as u64, t_cw, points));
            mapping.run();
            result
        })
        .collect()
}

/// Points spread over the view, 3 to 20 m deep.
fn scene(n: u64) -> Vec<Vector3<f64>> {
    (0..n)
        .map(|i| {
            let z = 3.0 + 17.0 * uniform(3 * i);
            let x = (uniform(3 * i + 1) - 0.5) * 1.2 * z;
            let y = (uniform(3 * i + 2) - 0.5) * 0.9 * z;
            Vector3::new(x, y, z)
        })
        .collect()
}

#[test]
fn reference_keyframe_tracks_a_large_jump_without_motion_model() {
    let points = scene(600);
    // The second frame has no motion model; the camera moved 0.5 m and turned 8°: the points
    // moved 70 pixels and more in the image, far outside any projection window around the
    // first pose.
    let truth = camera(Vector3::new(0.2, 0.0, 0.5), 8.0);
    let results = track(&points, &[Se3::identity(), truth], TrackerConfig::default());
    assert_eq!(results[0].state, TrackingState::Ok);
    assert_eq!(results[1].state, TrackingState::Ok);
    let error = truth.between(&results[1].t_cw.unwrap());
    assert!(error.translation.norm() < 1e-3, "{error:?}");
    assert!(error.rotation.angle() < 1e-4, "{error:?}");
    assert!(results[1].inliers > 300, "{}", results[1].inliers);
}

#[test]
fn only_points_at_infinity_leave_the_position_unobservable() {
    // Points 5 to 20 km away: the rotation is seen, the 0.5 m the camera moved is not.
    let points: Vec<Vector3<f64>> = scene(600)
        .into_iter()
        .enumerate()
        .map(|(i, p)| p.normalize() * (5000.0 + 15000.0 * uniform(7919 + i as u64)))
        .collect();
    let poses = [Se3::identity(), camera(Vector3::new(0.1, 0.0, 0.5), 3.0)];
    let results = track(&points, &poses, TrackerConfig::default());
    assert_eq!(results[0].state, TrackingState::Ok);
    assert_eq!(results[1].state, TrackingState::Lost);
    assert_eq!(results[1].t_cw, None);
}

#[test]
fn points_on_one_line_leave_the_rotation_about_it_unobservable() {
    let direction = Vector3::new(1.0, 0.2, 0.5).normalize();
    let points: Vec<Vector3<f64>> = (0..400)
        .map(|i| Vector3::new(-2.0, 0.3, 8.0) + direction * (i as f64 * 0.01))
        .collect();
    let config = TrackerConfig {
        min_init_keypoints: 100,
        ..TrackerConfig::default()
    };
    let poses = [Se3::identity(), camera(Vector3::new(0.1, 0.0, 0.3), 2.0)];
    let results = track(&points, &poses, config);
    assert_eq!(results[0].state, TrackingState::Ok);
    assert_eq!(results[1].state, TrackingState::Lost);
}

#[test]
fn reference_search_keeps_unambiguous_rotation_consistent_matches() {
    let points = scene(600);
    let (mut tracker, mut mapping) = pipeline(TrackerConfig::default(), Default::default());
    let first = observe(0, &Se3::identity(), &points);
    assert_eq!(tracker.track(first.clone()).state, TrackingState::Ok);
    mapping.run();
    let map = tracker.map().read();
    let kf = map.keyframes().next().unwrap();
    // The same keypoints again, but: keypoint 1's descriptor also on keypoint 2 (ambiguous for
    // keyframe point 1, and keypoint 2's own point finds no copy of itself), and keypoint 3
    // turned by 90° against all others.
    let mut frame = first;
    frame.descriptors[2] = frame.descriptors[1];
    frame.keypoints[3].angle = 90.0;
    frame.map_points.fill(None);
    let found = reference::search_reference_keyframe(&mut frame, kf, &map);
    assert_eq!(found, frame.len() - 3);
    for (i, mp) in frame.map_points.iter().enumerate() {
        if (1..=3).contains(&i) {
            assert_eq!(*mp, None, "keypoint {i}");
        } else {
            assert_eq!(*mp, kf.map_point(i), "keypoint {i}");
        }
    }
}

#[test]
fn viewing_keyframes_are_those_looking_at_the_place_from_nearby() {
    // Points 4 m ahead of the origin; the frame looks at them from the origin.
    let points: Vec<Vector3<f64>> = scene(200)
        .into_iter()
        .map(|p| p.normalize() * 4.0)
        .collect();
    let frame = test_scene::observe(99, CAMERA, &Se3::identity(), &points, true);
    let keyframe = |id: u64, centre: Vector3<f64>, yaw_deg: f64| {
        test_scene::observe(id, CAMERA, &camera(centre, yaw_deg), &points, true)
    };
    let mut map = Map::new();
    let mut add = |f: Frame| map.add_keyframe(&f).unwrap();
    let aligned = add(keyframe(0, Vector3::new(0.5, 0.0, 0.2), 5.0));
    let turned_away = add(keyframe(1, Vector3::zeros(), 90.0));
    let far_away = add(keyframe(2, Vector3::new(0.0, 0.0, -12.0), 0.0));
    let local = add(keyframe(3, Vector3::new(0.1, 0.0, 0.0), 0.0));
    let oblique = add(keyframe(4, Vector3::new(-0.5, 0.0, 0.0), -20.0));
    let limits = |count| ViewingKeyFrames {
        count,
        max_angle: 35f64.to_radians(),
        max_distance_depths: 1.0,
    };
    // The median depth is 4 m: the keyframe 12 m behind is too far, the one turned by 90° looks
    // elsewhere, and a keyframe already in the local map is not taken twice.
    let found = local_map::viewing_keyframes(&map, &frame, &[local], &limits(10));
    assert_eq!(found, vec![aligned, oblique], "most aligned first");
    assert!(!found.contains(&turned_away) && !found.contains(&far_away));
    assert_eq!(
        local_map::viewing_keyframes(&map, &frame, &[local], &limits(1)),
        vec![aligned]
    );
    // An untracked frame has no place to look at.
    let mut untracked = frame.clone();
    untracked.t_cw = None;
    assert!(local_map::viewing_keyframes(&map, &untracked, &[], &limits(10)).is_empty());
}

/// The frame of a stereo rig whose right camera is turned by `offset / fx` (yaw): every
/// disparity measured `offset · (1 + x²)` short of the true one.
fn observe_yawed_rig(id: u64, t_cw: &Se3, points: &[Vector3<f64>], offset: f32) -> Frame {
    let mut frame = observe(id, t_cw, points);
    frame.disparity_offset = Some(0.0);
    for i in 0..frame.len() {
        let Some(ur) = frame.u_right[i] else { continue };
        let measured = frame.keypoints[i].x - ur - frame.disparity_correction(i, offset);
        frame.u_right[i] = (measured > 0.0).then(|| frame.keypoints[i].x - measured);
        frame.depth[i] = (measured > 0.0).then(|| CAMERA.bf as f32 / measured);
    }
    frame
}

/// Tracks `points` from `poses` on the yawed rig; the tracker (for its estimate) and the
/// results.
fn track_yawed_rig(
    points: &[Vector3<f64>],
    poses: &[Se3],
    offset: f32,
    config: TrackerConfig,
) -> (Tracker, Vec<TrackingResult>) {
    let (mut tracker, mut mapping) = pipeline(config, Default::default());
    let results = poses
        .iter()
        .enumerate()
        .map(|(i, t_cw)| {
            let result = tracker.track(observe_yawed_rig(i as u64, t_cw, points, offset));
            mapping.run();
            result
        })
        .collect();
    (tracker, results)
}

#[test]
fn a_yawed_stereo_rig_is_calibrated_online_and_the_trajectory_keeps_its_length() {
    // Half a pixel of disparity on 2.5 to 17 pixels (3 to 20 m at bf = 50): uncorrected, the
    // points are 3 to 20 % too far and the camera travels too far.
    let points = scene(800);
    let poses: Vec<Se3> = (0..8)
        .map(|i| {
            camera(
                Vector3::new(0.02 * i as f64, 0.0, 0.25 * i as f64),
                i as f64,
            )
        })
        .collect();
    let travelled_error = |results: &[TrackingResult]| {
        let last = results.last().and_then(|r| r.t_cw).expect("tracked");
        let truth = poses.last().unwrap();
        let (centre, true_centre) = (
            last.inverse_act(&Vector3::zeros()),
            truth.inverse_act(&Vector3::zeros()),
        );
        (centre - true_centre).norm() / true_centre.norm()
    };
    let uncorrected = TrackerConfig {
        estimate_disparity_offset: false,
        ..TrackerConfig::default()
    };
    let (_, results) = track_yawed_rig(&points, &poses, 0.5, uncorrected);
    assert!(results.iter().all(|r| r.state == TrackingState::Ok));
    let before = travelled_error(&results);
    assert!(before > 0.03, "uncorrected: {before}");
    let (tracker, results) = track_yawed_rig(&points, &poses, 0.5, TrackerConfig::default());
    assert!(results.iter().all(|r| r.state == TrackingState::Ok));
    assert!(
        (tracker.disparity_offset() - 0.5).abs() < 0.02,
        "{}",
        tracker.disparity_offset()
    );
    let after = travelled_error(&results);
    assert!(after < 0.01, "corrected: {after} (uncorrected {before})");
}

#[test]
fn a_rig_that_moves_under_a_baseline_a_frame_keeps_its_calibration() {
    // 5 cm a frame on a 10 cm baseline: the pairs cannot tell an offset from the keypoints'
    // errors, and the frames stay as measured.
    let points = scene(800);
    let poses: Vec<Se3> = (0..6)
        .map(|i| camera(Vector3::new(0.0, 0.0, 0.05 * i as f64), 0.0))
        .collect();
    let (tracker, results) = track_yawed_rig(&points, &poses, 0.5, TrackerConfig::default());
    assert!(results.iter().all(|r| r.state == TrackingState::Ok));
    assert_eq!(tracker.disparity_offset(), 0.0);
}

#[test]
fn a_disparity_offset_correction_replaces_the_previous_one() {
    let points = scene(200);
    let measured = observe_yawed_rig(0, &Se3::identity(), &points, 0.5);
    let mut frame = measured.clone();
    frame.set_disparity_offset(0.5);
    frame.set_disparity_offset(-0.25);
    frame.set_disparity_offset(0.5);
    let truth = observe(0, &Se3::identity(), &points);
    let mut compared = 0;
    for i in 0..frame.len() {
        let Some(z) = frame.depth[i] else { continue };
        compared += 1;
        let true_z = truth.depth[i].unwrap();
        assert!((z - true_z).abs() < 1e-3 * true_z, "{z} {true_z}");
        let raw = frame.raw_disparity(i).unwrap();
        let measured_disparity = measured.keypoints[i].x - measured.u_right[i].unwrap();
        assert!(
            (raw - measured_disparity).abs() < 1e-3,
            "{raw} {measured_disparity}"
        );
    }
    assert!(compared > 150);
    // RGB-D frames carry no offset and are left alone.
    let mut rgbd = truth.clone();
    rgbd.set_disparity_offset(1.0);
    assert_eq!(rgbd.depth, truth.depth);
}

#[test]
fn the_motion_model_spans_a_gap_of_dropped_frames() {
    let t_cl = Se3::exp(&nalgebra::Vector6::new(0.01, -0.02, 0.005, 0.3, 0.05, 1.0));
    // At the frame rate, and within its jitter, the model is as it is.
    assert_eq!(super::motion_over(&t_cl, 0.1, 0.1), Some(t_cl));
    assert_eq!(super::motion_over(&t_cl, 0.1, 0.11), Some(t_cl));
    // Over two intervals (a frame skipped) it is the motion twice.
    let twice = t_cl.compose(&t_cl);
    let over = super::motion_over(&t_cl, 0.1, 0.2).unwrap();
    assert!((over.log() - twice.log()).norm() < 1e-12);
    // A bad interval leaves it alone rather than making it up.
    assert_eq!(super::motion_over(&t_cl, 0.0, 0.1), Some(t_cl));
    // Past a few dropped frames it predicts nothing.
    assert_eq!(super::motion_over(&t_cl, 0.05, 1.0), None);
}

/// Points of a second place: behind the cameras of [`scene`] (which the first `offset`
/// indices of a frame's point list hold), 3 to 20 m deep the other way, with descriptors of
/// their own.
fn scene_behind(offset: u64, n: u64) -> Vec<Vector3<f64>> {
    (offset..offset + n)
        .map(|i| {
            let z = 3.0 + 17.0 * uniform(3 * i);
            let x = (uniform(3 * i + 1) - 0.5) * 1.2 * z;
            let y = (uniform(3 * i + 2) - 0.5) * 0.9 * z;
            Vector3::new(x, y, -z)
        })
        .collect()
}

#[test]
fn a_tracker_lost_in_unmapped_space_starts_a_second_map_and_keeps_the_first() {
    let mut points = scene(600);
    points.extend(scene_behind(600, 600));
    let (mut tracker, mut mapping) = pipeline(TrackerConfig::default(), Default::default());
    let mut results = Vec::new();
    let mut first_map_keyframes = None;
    // 2.5 s mapping the first place (frames 0.1 s apart, turning 2° each: more keyframes come
    // as the view leaves the first one's), then 4 s turned round to a place the map has never seen: no frame of it can be
    // tracked in the first map.
    for i in 0..65u64 {
        let x = 0.02 * i as f64;
        let yaw = if i < 25 { 2.0 * i as f64 } else { 180.0 };
        let t_cw = camera(Vector3::new(x, 0.0, 0.0), yaw);
        results.push(tracker.track(observe(i, &t_cw, &points)));
        mapping.run();
        if i == 24 {
            let map = tracker.map().read();
            let keyframes: Vec<(KeyFrameId, Se3)> =
                map.keyframes().map(|k| (k.id(), *k.t_cw())).collect();
            assert!(keyframes.len() >= 2, "{keyframes:?}");
            first_map_keyframes = Some(keyframes);
        }
    }
    let states = states(&results);
    // Lost from frame 25 (2.5 s); relocalisation has failed for more than 3 s at frame 56.
    assert_eq!(
        states,
        format!("{}{}{}", "o".repeat(25), "L".repeat(31), "2".repeat(9)),
    );
    let map = tracker.map().read();
    let atlas = map.atlas();
    assert_eq!(atlas.map_count(), 2);
    assert_eq!(map.id(), MapId(1));
    let kept: Vec<(KeyFrameId, Se3)> = atlas.inactive()[0]
        .keyframes()
        .map(|k| (k.id(), *k.t_cw()))
        .collect();
    assert_eq!(Some(kept), first_map_keyframes);
    // Ids go on from map to map; the atlas's keyframes never drop.
    let first_new = map.keyframes().next().expect("a keyframe").id();
    assert!(atlas.inactive()[0].keyframes().all(|k| k.id() < first_new));
    assert!(results.windows(2).all(|w| w[1].keyframes >= w[0].keyframes));
    assert_eq!(results[64].keyframes, atlas.keyframe_count());
}

/// Each result as a letter: tracked in the first map `o`, in a later one `2`, else `L`.
fn states(results: &[TrackingResult]) -> String {
    results
        .iter()
        .map(|r| match (r.state, r.map.0) {
            (TrackingState::Ok, 0) => 'o',
            (TrackingState::Ok, _) => '2',
            _ => 'L',
        })
        .collect()
}

/// The same turn to an unmapped place with the pose known from outside (a GPS fallback's,
/// given to every frame from the turn on): the first frame there is lost (the tracker was
/// tracking: no prior taken), the next continues the one map at its prior, and the frames
/// after are tracked there; the first place's keyframes stay in the map.
#[test]
fn a_lost_frame_with_a_pose_prior_continues_the_map_at_that_pose() {
    let mut points = scene(600);
    points.extend(scene_behind(600, 600));
    let (mut tracker, mut mapping) = pipeline(TrackerConfig::default(), Default::default());
    let mut results = Vec::new();
    let mut first_keyframes = Vec::new();
    for i in 0..40u64 {
        let x = 0.02 * i as f64;
        let yaw = if i < 25 { 2.0 * i as f64 } else { 180.0 };
        let t_cw = camera(Vector3::new(x, 0.0, 0.0), yaw);
        if i == 25 {
            first_keyframes = tracker.map().read().keyframes().map(|k| k.id()).collect();
        }
        if i >= 25 {
            tracker.set_pose_prior(t_cw);
        }
        let result = tracker.track(observe(i, &t_cw, &points));
        if i > 25 {
            let error = result.t_cw.map(|t| t.compose(&t_cw.inverse()).log().norm());
            assert!(error.is_some_and(|e| e < 1e-3), "frame {i}: {error:?}");
        }
        results.push(result);
        mapping.run();
    }
    let states = states(&results);
    assert_eq!(states, format!("{}L{}", "o".repeat(25), "o".repeat(14)));
    let map = tracker.map().read();
    assert_eq!(map.atlas().map_count(), 1);
    assert!(first_keyframes.len() >= 2);
    assert!(first_keyframes.iter().all(|&k| map.keyframe(k).is_some()));
    assert!(map.keyframes().count() > first_keyframes.len());
}
