//! The map's invariants under every change: observations both ways, covisibility, descriptors
//! and distances, the store's version.

use std::collections::BTreeMap;
use std::sync::Arc;

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::KeyPoint;

use super::*;
use crate::frame::Frame;

/// A frame of `n` keypoints at `x` metres along the x axis, without depth.
pub(super) fn frame(n: usize, x: f64) -> Frame {
    let kps: Vec<KeyPoint> = (0..n)
        .map(|i| KeyPoint {
            x: 10.0 + i as f32,
            y: 20.0,
            size: 31.0,
            angle: 0.0,
            response: 1.0,
            octave: (i % 3) as u32,
        })
        .collect();
    Frame {
        id: 0,
        stamp: 0.0,
        camera: StereoPinhole {
            fx: 400.0,
            fy: 400.0,
            cx: 320.0,
            cy: 240.0,
            bf: 40.0,
        },
        descriptors: (0..n).map(|i| [i as u8; 32]).collect(),
        u_right: vec![None; n],
        depth: vec![None; n],
        disparity_sigma: None,
        disparity_offset: None,
        depth_lag: 0.0,
        grid: slam_orb::FeatureGrid::new(&kps, (0.0, 640.0), (0.0, 480.0), 64, 48),
        keypoints: kps,
        bounds: [0.0, 640.0, 0.0, 480.0],
        scale_factors: (0..8).map(|l| 1.2f32.powi(l)).collect(),
        t_cw: Some(Se3::from_translation(Vector3::new(-x, 0.0, 0.0))),
        map_points: vec![None; n],
        outliers: vec![false; n],
    }
}

/// Checks every invariant the map promises.
pub(super) fn check_consistent(map: &Map) {
    let mut shared: BTreeMap<(KeyFrameId, KeyFrameId), usize> = BTreeMap::new();
    for kf in map.keyframes() {
        for (i, mp) in kf.map_points().iter().enumerate() {
            let Some(mp) = mp else { continue };
            let p = map.point(*mp).expect("a keyframe's point exists");
            assert_eq!(
                p.observations().get(&kf.id()),
                Some(&i),
                "{mp:?} in {:?}",
                kf.id()
            );
        }
    }
    for p in map.points() {
        assert!(
            !p.observations().is_empty(),
            "{:?} has no observation",
            p.id()
        );
        let mut weight = 0;
        for (kf, i) in p.observations() {
            let k = map.keyframe(*kf).expect("an observer exists");
            assert_eq!(k.map_point(*i), Some(p.id()));
            weight += k.observation_weight(*i);
            for other in p.observations().keys().filter(|o| *o != kf) {
                *shared.entry((*kf, *other)).or_default() += 1;
            }
        }
        assert_eq!(p.observation_weight(), weight);
        let mut fresh = p.clone();
        fresh.refresh(&map.keyframes);
        assert_eq!(fresh.descriptor(), p.descriptor());
        assert_eq!(fresh.normal(), p.normal());
        assert_eq!(fresh.max_distance(), p.max_distance());
    }
    let graph = map.covisibility();
    for kf in map.keyframes() {
        for (other, w) in graph.neighbours(kf.id()) {
            assert_eq!(graph.weight(other, kf.id()), w, "symmetric");
            assert_eq!(
                shared.get(&(kf.id(), other)),
                Some(&w),
                "weight = shared points"
            );
        }
        let shares_any = shared.keys().any(|(a, _)| *a == kf.id());
        assert_eq!(graph.neighbours(kf.id()).next().is_some(), shares_any);
    }
    for ((a, b), w) in &shared {
        if *w >= COVISIBILITY_THRESHOLD {
            assert_eq!(
                graph.weight(*a, *b),
                *w,
                "{a:?}-{b:?} reaches the threshold"
            );
        }
    }
}

/// Keyframe a with 40 points; b sees the first 20 of them, c the first 10.
pub(super) fn three_keyframes(map: &mut Map) -> ([KeyFrameId; 3], Vec<MapPointId>) {
    let a = map.add_keyframe(&frame(40, 0.0)).unwrap();
    let points: Vec<MapPointId> = (0..40)
        .map(|i| {
            map.add_point(Vector3::new(i as f64 * 0.1, 0.0, 3.0), a, i)
                .unwrap()
        })
        .collect();
    let mut fb = frame(40, 0.5);
    for (i, p) in points.iter().take(20).enumerate() {
        fb.map_points[i] = Some(*p);
    }
    let b = map.add_keyframe(&fb).unwrap();
    let mut fc = frame(40, 1.0);
    for (i, p) in points.iter().take(10).enumerate() {
        fc.map_points[i] = Some(*p);
    }
    let c = map.add_keyframe(&fc).unwrap();
    ([a, b, c], points)
}

#[test]
fn insertion_builds_covisibility_tree_and_point_statistics() {
    let mut map = Map::new();
    let ([a, b, c], points) = three_keyframes(&mut map);
    check_consistent(&map);
    let graph = map.covisibility();
    assert_eq!(graph.weight(b, a), 20);
    assert_eq!(graph.parent(b), Some(a));
    // c shares 10 with a and b: below the threshold, so only the best edge (a, lower id).
    assert_eq!(graph.neighbours(c).count(), 1);
    assert_eq!(graph.parent(c), Some(a));
    assert_eq!(graph.children(a).collect::<Vec<_>>(), vec![b, c]);
    assert_eq!(graph.best_covisible(a, 1), vec![b]);
    let p0 = map.point(points[0]).unwrap();
    assert_eq!(p0.observations().len(), 3);
    assert_eq!(p0.observation_weight(), 3); // monocular observations weigh 1
    // The normal points from the centres (x = 0, 0.5, 1) towards (0, 0, 3).
    assert!(p0.normal().z > 0.9 && p0.normal().x < 0.0);
    assert!(p0.max_distance() > p0.min_distance() && p0.min_distance() > 0.0);
    assert_eq!(map.latest_keyframe().map(KeyFrame::id), Some(c));
}

#[test]
fn erasing_a_keyframe_keeps_the_map_consistent_and_its_frames_placed() {
    let mut map = Map::new();
    let ([a, b, c], points) = three_keyframes(&mut map);
    // d, child of b (it shares most with b), sees points 0..20 as b does.
    let mut fd = frame(40, 1.5);
    for (i, p) in points.iter().take(20).enumerate() {
        fd.map_points[i] = Some(*p);
    }
    let d = map.add_keyframe(&fd).unwrap();
    let t_bw = *map.keyframe(b).unwrap().t_cw();
    assert!(map.erase_keyframe(b));
    assert!(!map.erase_keyframe(b));
    check_consistent(&map);
    assert!(map.keyframe(b).is_none());
    assert_eq!(map.point_count(), points.len(), "a still sees every point");
    // b's child went to a keyframe it shares points with.
    assert!(
        map.covisibility()
            .parent(d)
            .is_some_and(|p| p == a || p == c)
    );
    // b's pose is still known through its parent, and follows when the parent moves.
    let close = |x: &Se3, y: &Se3| (x.inverse().compose(y)).log().norm() < 1e-12;
    assert!(close(&map.keyframe_pose(b).unwrap(), &t_bw));
    let moved = Se3::from_translation(Vector3::new(0.0, 0.1, 0.0));
    let t_aw = *map.keyframe(a).unwrap().t_cw();
    assert!(map.set_keyframe_pose(a, moved.compose(&t_aw)));
    let expected = t_bw.compose(&t_aw.inverse()).compose(&moved.compose(&t_aw));
    assert!(close(&map.keyframe_pose(b).unwrap(), &expected));
}

#[test]
fn adding_and_erasing_observations_keeps_the_map_consistent() {
    let mut map = Map::new();
    let ([a, b, c], points) = three_keyframes(&mut map);
    // c sees five more of a's points: 15 shared with a, an edge above the threshold now.
    for (i, p) in points.iter().enumerate().take(15).skip(10) {
        assert!(map.add_observation(*p, c, i));
        check_consistent(&map);
    }
    assert_eq!(map.covisibility().weight(a, c), 15);
    // Refused: a keypoint that has a point, a point c sees already, a missing keyframe.
    assert!(!map.add_observation(points[20], c, 0));
    assert!(!map.add_observation(points[0], c, 30));
    assert!(!map.add_observation(points[0], KeyFrameId(99), 0));
    check_consistent(&map);
    // Erasing observations: both sides and the weights follow; the last one erases the point.
    map.erase_observation(points[0], c);
    assert_eq!(map.keyframe(c).unwrap().map_point(0), None);
    assert_eq!(map.covisibility().weight(a, c), 14);
    check_consistent(&map);
    map.erase_observation(points[0], b);
    check_consistent(&map);
    map.erase_observation(points[0], a);
    assert!(map.point(points[0]).is_none());
    check_consistent(&map);
    // b loses all it shares: no edge left, and c's fallback edge stays on a.
    for p in &points[1..20] {
        map.erase_observation(*p, b);
    }
    check_consistent(&map);
    assert_eq!(map.covisibility().neighbours(b).count(), 0);
    assert_eq!(
        map.covisibility().neighbours(c).collect::<Vec<_>>(),
        vec![(a, 14)]
    );
}

#[test]
fn erasing_and_replacing_points_keeps_the_map_consistent() {
    let mut map = Map::new();
    let ([a, b, c], points) = three_keyframes(&mut map);
    map.erase_point(points[1]);
    assert_eq!(map.keyframe(b).unwrap().map_point(1), None);
    assert_eq!(map.point_count(), 39);
    assert_eq!(map.covisibility().weight(a, b), 19);
    check_consistent(&map);
    // Point 30 (seen by a only) replaced by point 2 (seen by a, b, c): a sees point 2 already,
    // so its match of point 30 goes; the counts move over.
    let found = map.point(points[2]).unwrap().found();
    assert!(map.replace_point(points[30], points[2]));
    assert!(map.point(points[30]).is_none());
    assert_eq!(map.keyframe(a).unwrap().map_point(30), None);
    assert_eq!(map.point(points[2]).unwrap().found(), found + 1);
    check_consistent(&map);
    // Point 25 (a only) into a new point seen by c at keypoint 35: a now sees it, shares one
    // more point with c.
    let mut fd = frame(40, 1.5);
    fd.map_points[0] = Some(points[0]);
    let d = map.add_keyframe(&fd).unwrap();
    let q = map.add_point(Vector3::new(0.5, 0.2, 3.0), d, 35).unwrap();
    assert!(map.add_observation(q, c, 35));
    let before = map.covisibility().weight(a, c);
    assert!(map.replace_point(points[25], q));
    assert_eq!(map.keyframe(a).unwrap().map_point(25), Some(q));
    assert_eq!(map.covisibility().weight(a, c), before + 1);
    check_consistent(&map);
    assert!(!map.replace_point(q, q));
    assert!(!map.replace_point(points[25], q));
}

#[test]
fn medoid_is_the_central_descriptor() {
    let mut map = Map::new();
    // Two equal descriptors next to a third one bit away and a far one: the medoid is the
    // pair's.
    let mut descs = [[0u8; 32]; 4];
    descs[1][0] = 0b1;
    descs[2][0] = 0b1;
    descs[3] = [0xF0; 32];
    let mut ids = Vec::new();
    for (k, d) in descs.iter().enumerate() {
        let mut f = frame(1, k as f64);
        f.descriptors[0] = *d;
        ids.push(map.add_keyframe(&f).unwrap());
    }
    let p = map
        .add_point(Vector3::new(0.0, 0.0, 2.0), ids[0], 0)
        .unwrap();
    for id in &ids[1..] {
        assert!(map.add_observation(p, *id, 0));
    }
    assert_eq!(map.point(p).unwrap().descriptor(), &descs[1]);
    assert!(map.add_point(Vector3::zeros(), KeyFrameId(99), 0).is_none());
    assert!(
        map.add_point(Vector3::zeros(), ids[0], 0).is_none(),
        "keypoint taken"
    );
    check_consistent(&map);
}

#[test]
fn the_store_counts_writes_and_is_shared_by_threads() {
    let store = Arc::new(MapStore::new());
    assert_eq!(store.version(), 0);
    let other = Arc::clone(&store);
    std::thread::spawn(move || {
        other.write().add_keyframe(&frame(3, 0.0));
    })
    .join()
    .unwrap();
    assert_eq!(store.version(), 1);
    assert_eq!(store.read().keyframe_count(), 1);
    assert_eq!(store.version(), 1, "reading is not a write");
    let mut map = store.write();
    let kf = map.latest_keyframe().unwrap().id();
    map.add_point(Vector3::new(0.0, 0.0, 1.0), kf, 0);
    drop(map);
    assert_eq!(store.version(), 2);
    // Tracking's statistics are counted under a read guard, without a write.
    let map = store.read();
    let p = map.points().next().unwrap().id();
    map.mark_visible(p);
    map.mark_found(p);
    assert_eq!(
        (
            map.point(p).unwrap().visible(),
            map.point(p).unwrap().found()
        ),
        (2, 2)
    );
    drop(map);
    assert_eq!(store.version(), 2);
}

#[test]
fn a_new_disparity_offset_slides_points_along_their_rays_beyond_the_tolerance_only() {
    // A stereo keyframe at the origin: keypoint i has a disparity of 8 pixels (5 m), with no
    // correction yet.
    let mut f = frame(3, 0.0);
    for i in 0..f.len() {
        f.u_right[i] = Some(f.keypoints[i].x - 8.0);
        f.depth[i] = Some(5.0);
    }
    f.disparity_offset = Some(0.0);
    let mut map = Map::new();
    let kf = map.add_keyframe(&f).unwrap();
    let ids: Vec<MapPointId> = (0..f.len())
        .filter_map(|i| map.add_point(f.point_in_world(i).unwrap(), kf, i))
        .collect();
    let depth = |map: &Map, id: MapPointId| map.point(id).unwrap().position().z;
    let expected = |offset: f32, i: usize| {
        let disparity = 8.0 + f.disparity_correction(i, offset);
        40.0 / f64::from(disparity)
    };
    map.set_disparity_offset(1.0, 0.1);
    for (i, &id) in ids.iter().enumerate() {
        assert!((depth(&map, id) - expected(1.0, i)).abs() < 1e-5, "{i}");
        // Along the ray: the pixel it projects to is unchanged.
        let p = map.point(id).unwrap().position();
        let u = 400.0 * p.x / p.z + 320.0;
        assert!((u - f64::from(f.keypoints[i].x)).abs() < 1e-3);
    }
    // Within the tolerance: nothing moves.
    map.set_disparity_offset(1.05, 0.1);
    for (i, &id) in ids.iter().enumerate() {
        assert!((depth(&map, id) - expected(1.0, i)).abs() < 1e-5);
    }
    // Beyond it: the points take the new correction (from the raw disparity, not stacked).
    map.set_disparity_offset(1.5, 0.1);
    for (i, &id) in ids.iter().enumerate() {
        assert!((depth(&map, id) - expected(1.5, i)).abs() < 1e-5);
    }
    check_consistent(&map);
}

#[test]
fn the_keyframe_database_follows_the_keyframes_and_the_map_keeps_loop_edges() {
    use slam_orb::bow::{BowVector, FeatureVector, Scoring};
    let mut map = Map::new();
    let ([a, b, c], _) = three_keyframes(&mut map);
    let bow = |words: &[u32]| BowVector::from_pairs(words.iter().map(|&w| (w, 1.0)).collect());
    let scoring = Scoring::L1;
    assert!(map.add_to_database(a, bow(&[1, 2, 3]), FeatureVector::default(), scoring));
    assert!(map.add_to_database(b, bow(&[3, 4]), FeatureVector::default(), scoring));
    assert!(map.add_to_database(c, bow(&[7]), FeatureVector::default(), scoring));
    assert!(!map.add_to_database(KeyFrameId(99), bow(&[1]), FeatureVector::default(), scoring));
    let database = map.database().expect("made by the first addition");
    let found: Vec<KeyFrameId> = database
        .query(&bow(&[3]), |_| true)
        .iter()
        .map(|c| c.keyframe)
        .collect();
    assert_eq!(found.len(), 2);
    assert!(found.contains(&a) && found.contains(&b));
    let others: Vec<KeyFrameId> = database
        .query(&bow(&[3]), |k| k != a)
        .iter()
        .map(|c| c.keyframe)
        .collect();
    assert_eq!(others, vec![b]);
    map.erase_keyframe(b);
    let database = map.database().expect("kept");
    assert_eq!(database.len(), 2);
    assert!(!database.contains(b));
    assert!(database.query(&bow(&[4]), |_| true).is_empty());
    map.add_loop_edge(c, a);
    assert!(map.has_loop_edge(a) && map.has_loop_edge(c));
    assert_eq!(map.loop_edges().collect::<Vec<_>>(), vec![(a, c)]);
    check_consistent(&map);
}

/// A merge moves the active map's keyframes and points into the old map's world, keeps every
/// id and observation, leaves one consistent map active under the old map's id, and
/// `resolve` takes the merged map's id to the old one with the transform.
#[test]
fn merging_the_active_map_moves_it_into_the_old_world() {
    let mut atlas = Atlas::from(Map::new());
    let ([old_kf, ..], _) = three_keyframes(atlas.active_mut());
    let new_id = atlas.start_new_map();
    let ([new_kf, ..], new_points) = three_keyframes(atlas.active_mut());
    let before = atlas.active().clone();
    let t_old_new = Se3::exp(&nalgebra::Vector6::new(0.1, -0.2, 0.3, 1.0, 2.0, -0.5));
    assert!(!atlas.merge_active_into(MapId(7), &t_old_new, (new_kf, old_kf)));
    assert_eq!(atlas.map_count(), 2);
    assert!(atlas.merge_active_into(MapId(0), &t_old_new, (new_kf, old_kf)));
    assert_eq!(atlas.map_count(), 1);
    let merged = atlas.active();
    assert_eq!(merged.id(), MapId(0));
    assert_eq!(merged.keyframe_count(), 6);
    check_consistent(merged);
    for kf in before.keyframes() {
        let centre = |t_cw: &Se3| t_cw.inverse().translation;
        let moved = merged.keyframe(kf.id()).expect("kept").t_cw();
        let expected = t_old_new.act(&centre(kf.t_cw()));
        assert!((centre(moved) - expected).norm() < 1e-12);
    }
    for mp in new_points {
        let (was, now) = (before.point(mp).unwrap(), merged.point(mp).unwrap());
        assert!((now.position() - t_old_new.act(was.position())).norm() < 1e-12);
        assert_eq!(now.observations(), was.observations());
    }
    assert!(merged.corrections() > before.corrections());
    let (into, t) = atlas.resolve(new_id);
    assert_eq!(into, MapId(0));
    assert!((t.log() - t_old_new.log()).norm() < 1e-12);
    assert_eq!(atlas.resolve(MapId(0)).0, MapId(0));
    assert_eq!(atlas.merges().len(), 1);
}
