//! Local mapping's steps on constructed scenes: keyframes that see known points from known
//! poses, so that what each step must do is known exactly.

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::{LieGroup, Se3};
use std::sync::atomic::AtomicBool;

use super::*;
use crate::frame::Frame;
use crate::map::{Map, MapId, MapStore};
use crate::test_scene;

const CAMERA: StereoPinhole = StereoPinhole {
    fx: 400.0,
    fy: 400.0,
    cx: 320.0,
    cy: 240.0,
    bf: 40.0,
};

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

/// The frame `id` at `t_cw` seeing every point of `points` (all in view), with depth when
/// `depth`: keypoint `i` sees point `i`.
fn frame(id: u64, t_cw: Se3, points: &[Vector3<f64>], depth: bool) -> Frame {
    let frame = test_scene::observe(id, CAMERA, &t_cw, points, depth);
    assert_eq!(frame.len(), points.len(), "every point in view");
    frame
}

/// A keyframe at the origin whose keypoints see no point yet.
fn origin_keyframe(map: &mut Map, points: &[Vector3<f64>], depth: bool) -> KeyFrameId {
    add(
        map,
        frame(0, pose(0.0), points, depth),
        &vec![None; points.len()],
    )
}

/// The map's first keyframe, at the origin seeing every point with depth, and the points it
/// made (keypoint `i`: point `i`).
fn first_keyframe(map: &mut Map, points: &[Vector3<f64>]) -> (KeyFrameId, Vec<Option<MapPointId>>) {
    let k0 = origin_keyframe(map, points, true);
    let ids = (0..points.len())
        .map(|i| map.add_point(points[i], k0, i))
        .collect();
    (k0, ids)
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
    let k0 = origin_keyframe(&mut map, &points, true);
    let half = points.len() / 2;
    let ids: Vec<Option<MapPointId>> = (0..half).map(|i| map.add_point(points[i], k0, i)).collect();
    let mut seen = ids.clone();
    seen.resize(points.len(), None);
    let k1 = add(&mut map, frame(1, pose(0.5), &points, false), &seen);
    let store = MapStore::from(map);
    let made = triangulation::triangulate(&store, k1, &LocalMappingConfig::default());
    let map = store.read();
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
    let mut map = Map::new();
    let (k0, ids) = first_keyframe(&mut map, &points);
    // Keyframe 1 tracked all but point 0, which it made again (slightly off).
    let mut seen = ids.clone();
    seen[0] = None;
    let k1 = add(&mut map, frame(1, pose(0.3), &points, true), &seen);
    let twin = map
        .add_point(points[0] + Vector3::new(0.002, 0.0, 0.0), k1, 0)
        .unwrap();
    assert_eq!(map.point_count(), points.len() + 1);
    let store = MapStore::from(map);
    let fused = fusion::fuse_neighbours(&store, k1, &LocalMappingConfig::default());
    let map = store.read();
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
    let mut map = Map::new();
    let (k0, ids) = first_keyframe(&mut map, &points);
    // Keyframes 1–3 see every point; keyframe 4 sees them all too: every point of 1 is seen by
    // three others (0, 2, 3, 4), so 1 is redundant; so would be any of them but the first.
    let keyframes: Vec<KeyFrameId> = (1..5)
        .map(|k| {
            add(
                &mut map,
                frame(k, pose(0.1 * k as f64), &points, true),
                &ids,
            )
        })
        .collect();
    let current = *keyframes.last().unwrap();
    let store = MapStore::from(map);
    let culled =
        culling::cull_keyframes(&store, current, CLOSE, None, &LocalMappingConfig::default());
    let map = store.read();
    assert!(culled >= 1, "a redundant keyframe goes");
    assert!(map.keyframe(k0).is_some(), "never the first");
    assert!(map.keyframe(current).is_some(), "never the current one");
    // What is left still sees every point, through at least one keyframe each.
    assert_eq!(map.point_count(), points.len());
    // With only two other keyframes seeing its points, a keyframe stays.
    let mut lone = Map::new();
    let (_, lone_ids) = first_keyframe(&mut lone, &points);
    let l1 = add(&mut lone, frame(1, pose(0.1), &points, true), &lone_ids);
    let l2 = add(&mut lone, frame(2, pose(0.2), &points, true), &lone_ids);
    let lone = MapStore::from(lone);
    assert_eq!(
        culling::cull_keyframes(&lone, l2, CLOSE, None, &LocalMappingConfig::default()),
        0
    );
    assert!(lone.read().keyframe(l1).is_some());
}

#[test]
fn with_an_imu_a_keyframe_stays_when_its_neighbours_in_time_would_be_too_far_apart() {
    let points = wall(6);
    // The culling case above, keyframes 0.3 s apart: erasing any of 1–3 leaves 0.6 s.
    let build = |spacing: f64| {
        let mut map = Map::new();
        let (_, ids) = first_keyframe(&mut map, &points);
        let mut last = None;
        for k in 1..5 {
            let mut f = frame(k, pose(0.1 * k as f64), &points, true);
            f.stamp = spacing * k as f64;
            last = Some(add(&mut map, f, &ids));
        }
        (MapStore::from(map), last.unwrap())
    };
    let config = LocalMappingConfig::default();
    let (store, current) = build(0.3);
    assert_eq!(
        culling::cull_keyframes(&store, current, CLOSE, Some(0.5), &config),
        0
    );
    assert_eq!(store.read().keyframe_count(), 5);
    // 0.2 s apart, one can go (0.4 s between its neighbours), not two in a row.
    let (store, current) = build(0.2);
    let culled = culling::cull_keyframes(&store, current, CLOSE, Some(0.5), &config);
    assert!(culled >= 1);
    let map = store.read();
    let mut stamps: Vec<f64> = map.keyframes().map(|k| k.frame().stamp).collect();
    stamps.sort_by(f64::total_cmp);
    assert!(
        stamps.windows(2).all(|w| w[1] - w[0] <= 0.5 + 1e-12),
        "{stamps:?}"
    );
}

#[test]
fn recent_points_that_frames_do_not_find_are_culled() {
    let points = wall(4);
    let mut map = Map::new();
    let k0 = origin_keyframe(&mut map, &points, false);
    let ids: Vec<MapPointId> = (0..points.len())
        .filter_map(|i| map.add_point(points[i], k0, i))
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

/// A global BA optimises a copy of the map; a keyframe and a point added meanwhile (the
/// threaded mode) move with the correction of their spanning-tree parent and reference
/// keyframe: their poses relative to them are kept, while the parent itself moves.
#[test]
fn a_global_ba_moves_what_was_added_during_it_with_its_parent() {
    let near = wall(8);
    let far: Vec<Vector3<f64>> = near
        .iter()
        .map(|p| p + Vector3::new(0.0, 0.0, 1.0))
        .collect();
    let mut map = Map::new();
    let (_, near_ids) = first_keyframe(&mut map, &near);
    let both = [near.clone(), far.clone()].concat();
    let k1_ids = [near_ids, vec![None; far.len()]].concat();
    let k1 = add(&mut map, frame(1, pose(0.3), &both, true), &k1_ids);
    let far_ids: Vec<Option<MapPointId>> = (0..far.len())
        .map(|i| map.add_point(far[i], k1, near.len() + i))
        .collect();
    // k1 drifted 1 cm (a pixel) from where its observations of the near wall put it.
    let drifted = pose(0.31);
    map.set_keyframe_pose(k1, drifted);
    let mut global = local_ba::GlobalBa::copy(&map).expect("a free keyframe");
    // Meanwhile k2 joins, seeing the far wall (which only k1 sees: k1 is its parent) and one
    // point of its own.
    let t_21 = pose(0.6).compose(&pose(0.3).inverse());
    let t_2w = t_21.compose(&drifted);
    let extra = Vector3::new(0.2, 0.1, 3.0);
    let seen = [far.clone(), vec![extra]].concat();
    let k2_ids = [far_ids, vec![None]].concat();
    let k2 = add(&mut map, frame(2, t_2w, &seen, true), &k2_ids);
    let own = map.add_point(extra, k2, far.len()).expect("free keypoint");
    assert_eq!(map.covisibility().parent(k2), Some(k1));
    let own_in_k2 = t_2w.act(map.point(own).expect("made").position());
    let never = AtomicBool::new(false);
    assert!(global.optimise((5, 10), &never));
    global.merge(&mut map);
    let t_1w = map.keyframe_pose(k1).expect("kept");
    let origin = Vector3::zeros();
    let shift = (t_1w.inverse_act(&origin) - drifted.inverse_act(&origin)).norm();
    assert!(shift > 0.005, "the parent moved {shift} m");
    let t_2w_after = map.keyframe_pose(k2).expect("kept");
    let kept = t_2w_after.compose(&t_1w.inverse()).compose(&t_21.inverse());
    assert!(kept.log().norm() < 1e-9, "k2 kept its pose relative to k1");
    let own_after = t_2w_after.act(map.point(own).expect("kept").position());
    assert!(
        (own_after - own_in_k2).norm() < 1e-9,
        "the point kept its place in k2"
    );
}

/// A keyframe request still queued when tracking starts a new map (it was tracked in the map
/// set aside) is not inserted into the new one; the next map's requests are.
#[test]
fn a_request_of_a_map_set_aside_is_not_inserted_into_the_new_map() {
    let points = wall(6);
    let (sink, queue) = keyframe_channel();
    let store = Arc::new(MapStore::new());
    let config = TrackerConfig::default();
    let mut mapping = LocalMapping::new(Arc::clone(&store), queue, &config, Default::default());
    let request = |id: u64, map| KeyFrameRequest {
        frame: frame(id, pose(0.1 * id as f64), &points, true),
        first: id == 0,
        imu: Vec::new(),
        map,
        monocular_start: None,
    };
    assert!(sink.send(request(0, MapId(0))));
    assert_eq!(mapping.run().len(), 1);
    assert!(sink.send(request(1, MapId(0))));
    let new = store.write().atlas_mut().start_new_map();
    assert!(mapping.run().is_empty());
    assert_eq!(store.read().keyframe_count(), 0);
    assert_eq!(store.read().atlas().inactive()[0].keyframe_count(), 1);
    assert!(sink.send(KeyFrameRequest {
        first: true,
        ..request(2, new)
    }));
    let inserted = mapping.run();
    assert_eq!(inserted.len(), 1);
    // Ids go on from the map set aside.
    assert!(inserted[0] > KeyFrameId(0));
    assert_eq!(store.read().atlas().keyframe_count(), 2);
}
