//! One stereo frame of slam-vio's visual odometry: rectification, left and right ORB extraction
//! (in parallel), stereo matching, and tracking against the map made from the previous frame.
//! On the real EuRoC V1_01 frames (`$SLAM_DATA_DIR/euroc/V1_01_easy_head`, frames 0 and 1) or,
//! without the data, on a simulated `indoor-easy` pair (slam-sim, no supersampling).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use image::GrayImage;
use slam::{Images, Sequence};
use slam_vio::{StereoFrontEnd, TrackerConfig};

/// The front end and two consecutive raw pairs.
struct Input {
    front: StereoFrontEnd,
    pairs: [(f64, GrayImage, GrayImage); 2],
    source: &'static str,
}

/// The real EuRoC head when `SLAM_DATA_DIR` has it, else a simulated pair.
fn input() -> Input {
    let euroc = std::env::var("SLAM_DATA_DIR").ok().and_then(|dir| {
        slam_dataset::Euroc::open(std::path::Path::new(&dir).join("euroc/V1_01_easy_head/mav0"))
            .ok()
    });
    let (sequence, source) = match euroc {
        Some(seq) => (Sequence::Euroc(Box::new(seq)), "euroc"),
        None => {
            let mut scenario = slam_sim::Scenario::preset("indoor-easy", 0.2, 0).expect("preset");
            scenario.supersampling = 1;
            let sim = slam_sim::Simulation::new(&scenario).expect("simulation");
            (Sequence::Simulated(Box::new(sim)), "sim")
        }
    };
    let rig = sequence.rig(None).expect("a stereo rig");
    let front = rig
        .stereo_front_end(&slam_orb::OrbConfig::default())
        .expect("front end")
        .front_end;
    let pair = |i: usize| match sequence.images(i).expect("frame") {
        (stamp_ns, Images::Stereo(l, r)) => (stamp_ns as f64 * 1e-9, l, r),
        _ => panic!("a stereo sequence"),
    };
    Input {
        front,
        pairs: [pair(0), pair(1)],
        source,
    }
}

fn bench(c: &mut Criterion) {
    let input = input();
    let front = &input.front;
    let [(t0, l0, r0), (t1, l1, r1)] = &input.pairs;
    c.bench_function(&format!("vio_stereo_front_end_{}", input.source), |b| {
        b.iter(|| front.frame(1, *t1, std::hint::black_box(l1), r1))
    });
    // Tracking needs the map of the previous frame: a fresh tracker per iteration, started on
    // frame 0 outside the timing.
    c.bench_function(&format!("vio_stereo_frame_tracked_{}", input.source), |b| {
        b.iter_batched(
            || {
                let (mut tracker, mut mapping) =
                    slam_vio::pipeline(TrackerConfig::default(), Default::default());
                tracker.track(front.frame(0, *t0, l0, r0).expect("frame 0"));
                mapping.run();
                tracker
            },
            |mut tracker| {
                let frame = front.frame(1, *t1, l1, r1).expect("frame 1");
                tracker.track(frame)
            },
            BatchSize::LargeInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
