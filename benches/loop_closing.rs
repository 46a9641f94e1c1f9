//! Loop closing's essential-graph optimisation on 1000 keyframes (the budget: < 100 ms): a
//! drifted walk of 1000 keyframes around a 20 m loop, each tied to its spanning-tree parent
//! and to its next three keyframes (strong covisibility), closed by one loop link that moves
//! the last keyframe back onto the first.

use std::collections::{BTreeMap, BTreeSet};
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector6;
use slam_optim::lie::{LieGroup, Se3};
use slam_vio::KeyFrameId;
use slam_vio::loop_closing::optimise_essential_graph;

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

criterion_group!(benches, essential_graph);
criterion_main!(benches);
