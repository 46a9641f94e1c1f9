//! Loop closing's budgets.
//! - Essential-graph optimisation on 1000 keyframes (< 100 ms): a drifted walk of 1000
//!   keyframes around a 20 m loop, each tied to its spanning-tree parent and to its next three
//!   keyframes (strong covisibility), closed by one loop link that moves the last keyframe back
//!   onto the first.
//! - Loop detection query and verification with 500 keyframes in the database (< 10 ms per
//!   keyframe): a synthetic map of 510 stereo keyframes 16 cm apart going once round a circle of
//!   80 m and on over its first ten places, looking out at a wall 3 m away (each point seen by
//!   about 30 keyframes), drifting (the last keyframes 5 cm and 0.6° off), whose tracker keeps
//!   only the points seen in the last 50 keyframes (the first ones are mapped again when they
//!   come back, as a drifted tracker does); the wall's 18 000 points have random descriptors,
//!   each observation a few bits off its point's, turned into bag-of-words vectors with the
//!   built-in vocabulary.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector3, Vector6};
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_orb::Descriptor;
use slam_orb::synthetic::DescriptorRng;
use slam_vio::loop_closing::optimise_essential_graph;
use slam_vio::map::image_vectors;
use slam_vio::test_scene;
use slam_vio::{KeyFrameId, LoopClosing, LoopClosingConfig, Map, MapPointId, MapStore};

const KEYFRAMES: usize = 1000;

fn essential_graph(c: &mut Criterion) {
    let step = |i: usize| {
        let turn = std::f64::consts::TAU / KEYFRAMES as f64;
        let wobble = 0.002 * (i as f64 * 0.37).sin();
        Se3::exp(&Vector6::new(wobble, turn, 0.0, 0.0, 0.0, 0.0628))
    };
    let drift = Se3::exp(&Vector6::new(0.0, 2e-4, 0.0, 1e-3, 0.0, 0.0));
    let (mut truth_wc, mut drifted_wc) = (vec![Se3::identity()], vec![Se3::identity()]);
    for i in 1..KEYFRAMES {
        truth_wc.push(truth_wc[i - 1].compose(&step(i)));
        drifted_wc.push(drifted_wc[i - 1].compose(&step(i)).compose(&drift));
    }
    let id = |i: usize| KeyFrameId(i as u64);
    let original: BTreeMap<KeyFrameId, Se3> = drifted_wc
        .iter()
        .enumerate()
        .map(|(i, t_wc)| (id(i), t_wc.inverse()))
        .collect();
    let mut initial = original.clone();
    initial.insert(id(KEYFRAMES - 1), truth_wc[KEYFRAMES - 1].inverse());
    let loop_links = BTreeSet::from([(id(0), id(KEYFRAMES - 1))]);
    let mut edges = loop_links.clone();
    for i in 0..KEYFRAMES {
        for j in i + 1..(i + 4).min(KEYFRAMES) {
            edges.insert((id(i), id(j)));
        }
    }
    let mut group = c.benchmark_group("loop_closing");
    group.sample_size(20);
    group.bench_function("essential_graph_1000_keyframes", |b| {
        b.iter(|| {
            black_box(optimise_essential_graph(
                &initial,
                &original,
                &edges,
                &loop_links,
                id(0),
            ))
        })
    });
    group.finish();
}

/// Keyframes of one round of the room.
const LAP: usize = 500;
/// Keyframes after the round, over its first places again.
const REVISIT: usize = 10;
/// Keyframes after which the tracker no longer finds a point it has not seen since.
const TRACKED_FOR: usize = 50;
/// Radius of the camera's path (80 m round), metres.
const PATH: f64 = 12.7;
/// Radius of the wall it looks at, metres.
const WALL: f64 = 15.7;

/// The synthetic map of the module's doc, with the keyframe database filled.
fn revisiting_map() -> Map {
    let mut rng = DescriptorRng::new(7);
    let mut uniform =
        |lo: f64, hi: f64| lo + (hi - lo) * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    // Points on a round wall 3 m high (y down) 3 m outside the path.
    let world: Vec<Vector3<f64>> = (0..18_000)
        .map(|_| {
            let (angle, height) = (uniform(0.0, std::f64::consts::TAU), uniform(-1.5, 1.5));
            Vector3::new(WALL * angle.sin(), height, WALL * angle.cos())
        })
        .collect();
    // Which world point a keypoint of `test_scene::observe` sees, by its descriptor.
    let point_of: HashMap<Descriptor, usize> = (0..world.len())
        .map(|k| (test_scene::descriptor(k as u64), k))
        .collect();
    let vocabulary = slam::load_vocabulary(None).expect("built-in vocabulary");
    let mut noise = DescriptorRng::new(11);
    let mut map = Map::new();
    // Per world point: its map point and the keyframe that saw it last.
    let mut mapped: HashMap<usize, (MapPointId, usize)> = HashMap::new();
    for i in 0..LAP + REVISIT {
        let a = std::f64::consts::TAU * i as f64 / LAP as f64;
        let rotation = So3::exp(&Vector3::new(0.0, a, 0.0));
        let t_wc = Se3::new(rotation, rotation.act(&Vector3::new(0.0, 0.0, PATH)));
        // The tracker's estimate drifts steadily: 5 cm and 0.6° after one round.
        let s = i as f64 / LAP as f64;
        let drift = Se3::exp(&Vector6::new(0.0, 0.01 * s, 0.0, 0.05 * s, 0.0, 0.0));
        let t_cw_estimate = t_wc.compose(&drift).inverse();
        let mut frame =
            test_scene::observe(i as u64, test_scene::CAMERA, &t_wc.inverse(), &world, true);
        let seen: Vec<usize> = frame.descriptors.iter().map(|d| point_of[d]).collect();
        for d in &mut frame.descriptors {
            *d = noise.near(d, 3);
        }
        frame.t_cw = Some(t_cw_estimate);
        frame.map_points = seen
            .iter()
            .map(|k| {
                let tracked = mapped.get(k).filter(|(_, last)| i - last <= TRACKED_FOR);
                tracked.map(|(mp, _)| *mp)
            })
            .collect();
        let kf = map.add_keyframe(&frame).expect("posed");
        for (index, k) in seen.into_iter().enumerate() {
            let mp = match frame.map_points[index] {
                Some(mp) => mp,
                None => {
                    let in_camera = frame.point_in_camera(index).expect("depth");
                    let position = t_cw_estimate.inverse_act(&in_camera);
                    map.add_point(position, kf, index).expect("free keypoint")
                }
            };
            mapped.insert(k, (mp, i));
        }
        let (bow, features) = image_vectors(&vocabulary, &frame.descriptors);
        map.add_to_database(kf, bow, features, vocabulary.scoring());
    }
    map
}

fn detection(c: &mut Criterion) {
    let map = Arc::new(MapStore::from(revisiting_map()));
    let keyframes: Vec<KeyFrameId> = map.read().keyframes().map(|k| k.id()).collect();
    let mut loop_closing = LoopClosing::new(Arc::clone(&map), LoopClosingConfig::default());
    // The keyframes before the last build up the detection's consistency.
    let (last, before) = keyframes.split_last().expect("keyframes");
    for kf in &before[before.len() - 2 * REVISIT..] {
        loop_closing.find_loop(*kf);
    }
    let found = loop_closing.find_loop(*last);
    eprintln!(
        "{} keyframes in the database, {} points; keyframe {last:?} closes a loop with {found:?}",
        keyframes.len(),
        map.read().point_count()
    );
    let mut group = c.benchmark_group("loop_closing");
    group.sample_size(20);
    group.bench_function("detection_and_verification_510_keyframes", |b| {
        b.iter(|| black_box(loop_closing.find_loop(*last)))
    });
    group.finish();
}

criterion_group!(benches, essential_graph, detection);
criterion_main!(benches);
