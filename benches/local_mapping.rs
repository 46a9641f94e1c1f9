//! One whole local-mapping step (insertion, culling, triangulation, fusion, local BA, keyframe
//! culling) for a keyframe of a simulated `indoor-easy` sequence (no supersampling): the map
//! as it stood when tracking requested its 12th keyframe, copied for every iteration.

use std::sync::Arc;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use slam::{Images, Sequence};
use slam_vio::tracking::keyframe_channel;
use slam_vio::{KeyFrameRequest, LocalMapping, LocalMappingConfig, Map, MapStore, TrackerConfig};

/// The keyframe whose mapping is timed.
const KEYFRAME: usize = 12;

/// The map before the keyframe and its request.
fn input() -> (Map, KeyFrameRequest) {
    let mut scenario = slam_sim::Scenario::preset("indoor-easy", 10.0, 0).expect("preset");
    scenario.supersampling = 1;
    let sequence = Sequence::Simulated(Box::new(
        slam_sim::Simulation::new(&scenario).expect("simulation"),
    ));
    let front = sequence
        .rig(None)
        .expect("a stereo rig")
        .stereo_front_end(&slam_orb::OrbConfig::default())
        .expect("front end")
        .front_end;
    let (mut tracker, mut mapping) =
        slam_vio::pipeline(TrackerConfig::default(), LocalMappingConfig::default());
    let mut requests = 0;
    for i in 0..sequence.len() {
        let (stamp_ns, Images::Stereo(l, r)) = sequence.images(i).expect("frame") else {
            panic!("a stereo sequence")
        };
        let frame = front
            .frame(i as u64, stamp_ns as f64 * 1e-9, &l, &r)
            .expect("frame");
        let result = tracker.track(frame);
        if result.keyframe_requested {
            requests += 1;
            if requests == KEYFRAME {
                let map = tracker.map().read().clone();
                let frame = tracker.last_frame().expect("tracked").clone();
                let id = map.id();
                return (
                    map,
                    KeyFrameRequest {
                        frame,
                        first: false,
                        imu: Vec::new(),
                        map: id,
                        monocular_start: None,
                    },
                );
            }
        }
        mapping.run();
    }
    panic!("fewer than {KEYFRAME} keyframes")
}

fn bench(c: &mut Criterion) {
    let (map, request) = input();
    let tracker = TrackerConfig::default();
    let mut group = c.benchmark_group("local_mapping");
    group.sample_size(20);
    group.bench_function("keyframe_step_sim_indoor_easy", |b| {
        b.iter_batched(
            || {
                let (_sink, queue) = keyframe_channel();
                let store = Arc::new(MapStore::from(map.clone()));
                LocalMapping::new(store, queue, &tracker, LocalMappingConfig::default())
            },
            |mut mapping| mapping.process(&request),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
