//! Local mapping's steps on constructed scenes: keyframes that see known points from known
//! poses, so that what each step must do is known exactly.

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, FeatureGrid, KeyPoint};

use super::*;
use crate::frame::Frame;
use crate::map::Map;

const CAMERA: StereoPinhole = StereoPinhole {
    fx: 400.0,
    fy: 400.0,
    cx: 320.0,
    cy: 240.0,
    bf: 40.0,
};

/// The descriptor of world point `i`: far (Hamming ≥ 64) from every other point's.
fn descriptor(i: usize) -> Descriptor {
    let mut state = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    std::array::from_fn(|_| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state as u8
    })
}

/// A grid of world points on a wall 4 m ahead of the origin, `n × n`, 2 m wide.
fn wall(n: usize) -> Vec<Vector3<f64>> {
    (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let s = 2.0 / (n - 1) as f64;
            Vector3::new(
                -1.0 + i as f64 * s,
                -0.75 + j as f64 * s * 0.75,
                4.0 + 0.3 * (i % 3) as f64,
            )
        })
        .collect()
}

/// Close depth in baselines for keyframe culling: the whole wall (4–4.6 m, baseline 0.1 m) counts.
const CLOSE: f64 = 100.0;

/// A camera at `x` metres along the world x axis.
fn pose(x: f64) -> Se3 {
    Se3::from_translation(Vector3::new(-x, 0.0, 0.0))
}

/// The frame `id` at `t_cw` seeing `points` (those listed in `visible`) as exact keypoints
/// on level 0, each with its point's descriptor; with depth when `depth`.
fn frame(id: u64, t_cw: Se3, points: &[Vector3<f64>], visible: &[usize], depth: bool) -> Frame {
    let mut keypoints = Vec::new();
    let mut descriptors = Vec::new();
    let mut u_right = Vec::new();
    let mut depths = Vec::new();
    for &i in visible {
        let pc = t_cw.act(&points[i]);
        let u = CAMERA.fx * pc.x / pc.z + CAMERA.cx;
        let v = CAMERA.fy * pc.y / pc.z + CAMERA.cy;
        keypoints.push(KeyPoint {
            x: u as f32,
            y: v as f32,
            size: 31.0,
            angle: 0.0,
            response: 1.0,
            octave: 0,
        });
        descriptors.push(descriptor(i));
        u_right.push(depth.then(|| (u - CAMERA.bf / pc.z) as f32));
        depths.push(depth.then_some(pc.z as f32));
    }
    let n = keypoints.len();
    Frame {
        id,
        stamp: id as f64 * 0.1,
        camera: CAMERA,
        grid: FeatureGrid::new(&keypoints, (0.0, 640.0), (0.0, 480.0), 64, 48),
        keypoints,
        descriptors,
        u_right,
        depth: depths,
        bounds: [0.0, 640.0, 0.0, 480.0],
        scale_factors: (0..8).map(|l| 1.2f32.powi(l)).collect(),
        t_cw: Some(t_cw),
        map_points: vec![None; n],
        outliers: vec![false; n],
    }
}

/// Adds `frame` as a keyframe whose keypoint `k` sees `ids[k]` where given.
fn add(map: &mut Map, mut frame: Frame, ids: &[Option<MapPointId>]) -> KeyFrameId {
    frame.map_points.copy_from_slice(ids);
    map.add_keyframe(&frame).expect("tracked frame")
}

#[test]
fn a_point_seen_from_known_poses_is_triangulated_at_its_true_position() {
    let points = wall(8);
    let mut map = Map::new();
    // Keyframe 0 sees all with depth; keyframe 1, 0.5 m to the right, sees the first half
    // through keyframe 0's points and the second half as keypoints without depth or point.
    let all: Vec<usize> = (0..points.len()).collect();
    let k0 = add(
        &mut map,
        frame(0, pose(0.0), &points, &all, true),
        &vec![None; all.len()],
    );
    let half = points.len() / 2;
    let ids: Vec<Option<MapPointId>> = (0..half).map(|i| map.add_point(points[i], k0, i)).collect();
    let mut seen = ids.clone();
    seen.resize(points.len(), None);
    let k1 = add(&mut map, frame(1, pose(0.5), &points, &all, false), &seen);
    let made = triangulation::triangulate(&mut map, k1, &LocalMappingConfig::default());
    assert_eq!(
        made.len(),
        points.len() - half,
        "one point per free keypoint pair"
    );
    for mp in made {
        let p = map.point(mp).unwrap();
        let truth = points[*p.observations().get(&k1).unwrap()];
        // Keypoints are f32 pixels: 1e-5 px of rounding, about 1e-6 m here.
        assert!(
            (p.position() - truth).norm() < 1e-4,
            "{} vs {truth}",
            p.position()
        );
        for (kf, index) in p.observations() {
            let keyframe = map.keyframe(*kf).unwrap();
            assert!(triangulation::reprojects(keyframe, *index, p.position()));
        }
    }
}

#[test]
fn a_duplicated_point_is_fused() {
    let points = wall(6);
    let all: Vec<usize> = (0..points.len()).collect();
    let mut map = Map::new();
    let k0 = add(
        &mut map,
        frame(0, pose(0.0), &points, &all, true),
        &vec![None; all.len()],
    );
    let ids: Vec<Option<MapPointId>> = all
        .iter()
        .map(|&i| map.add_point(points[i], k0, i))
        .collect();
    // Keyframe 1 tracked all but point 0, which it made again (slightly off).
    let mut seen = ids.clone();
    seen[0] = None;
    let k1 = add(&mut map, frame(1, pose(0.3), &points, &all, true), &seen);
    let twin = map
        .add_point(points[0] + Vector3::new(0.002, 0.0, 0.0), k1, 0)
        .unwrap();
    assert_eq!(map.point_count(), points.len() + 1);
    let fused = fusion::fuse_neighbours(&mut map, k1, &LocalMappingConfig::default());
    assert_eq!(fused, 1);
    assert_eq!(map.point_count(), points.len());
    let survivor = map.keyframe(k1).unwrap().map_point(0).unwrap();
    assert_eq!(map.keyframe(k0).unwrap().map_point(0), Some(survivor));
    assert!(survivor == twin || Some(survivor) == ids[0]);
    assert_eq!(map.point(survivor).unwrap().observations().len(), 2);
}

#[test]
fn a_keyframe_whose_points_three_others_see_is_culled() {
    let points = wall(6);
    let all: Vec<usize> = (0..points.len()).collect();
    let mut map = Map::new();
    let k0 = add(
        &mut map,
        frame(0, pose(0.0), &points, &all, true),
        &vec![None; all.len()],
    );
    let ids: Vec<Option<MapPointId>> = all
        .iter()
        .map(|&i| map.add_point(points[i], k0, i))
        .collect();
    // Keyframes 1–3 see every point; keyframe 4 sees them all too: every point of 1 is seen by
    // three others (0, 2, 3, 4), so 1 is redundant; so would be any of them but the first.
    let keyframes: Vec<KeyFrameId> = (1..5)
        .map(|k| {
            add(
                &mut map,
                frame(k, pose(0.1 * k as f64), &points, &all, true),
                &ids,
            )
        })
        .collect();
    let current = *keyframes.last().unwrap();
    let culled = culling::cull_keyframes(&mut map, current, CLOSE, &LocalMappingConfig::default());
    assert!(culled >= 1, "a redundant keyframe goes");
    assert!(map.keyframe(k0).is_some(), "never the first");
    assert!(map.keyframe(current).is_some(), "never the current one");
    // What is left still sees every point, through at least one keyframe each.
    assert_eq!(map.point_count(), points.len());
    // With only two other keyframes seeing its points, a keyframe stays.
    let mut lone = Map::new();
    let l0 = add(
        &mut lone,
        frame(0, pose(0.0), &points, &all, true),
        &vec![None; all.len()],
    );
    let lone_ids: Vec<Option<MapPointId>> = all
        .iter()
        .map(|&i| lone.add_point(points[i], l0, i))
        .collect();
    let l1 = add(
        &mut lone,
        frame(1, pose(0.1), &points, &all, true),
        &lone_ids,
    );
    let l2 = add(
        &mut lone,
        frame(2, pose(0.2), &points, &all, true),
        &lone_ids,
    );
    assert_eq!(
        culling::cull_keyframes(&mut lone, l2, CLOSE, &LocalMappingConfig::default()),
        0
    );
    assert!(lone.keyframe(l1).is_some());
}

#[test]
fn recent_points_that_frames_do_not_find_are_culled() {
    let points = wall(4);
    let all: Vec<usize> = (0..points.len()).collect();
    let mut map = Map::new();
    let k0 = add(
        &mut map,
        frame(0, pose(0.0), &points, &all, false),
        &vec![None; all.len()],
    );
    let ids: Vec<MapPointId> = all
        .iter()
        .filter_map(|&i| map.add_point(points[i], k0, i))
        .collect();
    // Point 0 was predicted in view by 10 frames and found by none; the others were found.
    for _ in 0..10 {
        map.mark_visible(ids[0]);
    }
    let mut recent = ids.clone();
    let erased = culling::cull_recent_points(&mut map, k0, &mut recent);
    assert_eq!(erased, 1);
    assert!(map.point(ids[0]).is_none());
    assert_eq!(recent.len(), ids.len() - 1);
    // Two keyframes later, points still seen by one monocular observation go too.
    let erased = culling::cull_recent_points(&mut map, KeyFrameId(k0.0 + 2), &mut recent);
    assert_eq!(erased, ids.len() - 1);
    assert_eq!(map.point_count(), 0);
}
