//! One stereo frame of slam-vio's visual odometry: rectification, left and right ORB extraction
//! (in parallel), stereo matching, and tracking against the map made from the previous frame.
//! On the real EuRoC V1_01 frames (`$SLAM_DATA_DIR/euroc/V1_01_easy_head`, frames 0 and 1) or,
//! without the data, on a simulated `indoor-easy` pair (slam-sim, no supersampling).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use image::GrayImage;
use slam_camera::{Camera, StereoRectification};
use slam_optim::lie::Se3;
use slam_vio::{StereoFrontEnd, TrackerConfig};

/// The front end and two consecutive raw pairs.
struct Input {
    front: StereoFrontEnd,
    pairs: [(f64, GrayImage, GrayImage); 2],
    source: &'static str,
}

fn real() -> Option<Input> {
    let dir = std::env::var("SLAM_DATA_DIR").ok()?;
    let seq =
        slam::dataset::Euroc::open(std::path::Path::new(&dir).join("euroc/V1_01_easy_head/mav0"))
            .ok()?;
    let cal = |c: &Option<slam::dataset::euroc::Camera>| {
        let c = c.as_ref()?.calibration.as_ref()?;
        let model = Camera::from_kalibr(
            &c.camera_model,
            &c.intrinsics,
            &c.distortion_model,
            &c.distortion_coefficients,
        )
        .ok()?;
        Some((model, c.t_bc(), (c.resolution[0], c.resolution[1])))
    };
    let ((c0, t0, size), (c1, t1, _)) = (cal(&seq.cam0)?, cal(&seq.cam1)?);
    let rect = StereoRectification::from_body_poses(&c0, &t0, &c1, &t1, size, 0.0).ok()?;
    let front = StereoFrontEnd::new(&rect, &c0, &c1, &slam_orb::OrbConfig::default()).ok()?;
    let pair = |i: usize| {
        let f = seq.stereo.get(i)?;
        let (l, r) = f.load().ok()?;
        Some((f.stamp_ns as f64 * 1e-9, l, r))
    };
    Some(Input {
        front,
        pairs: [pair(0)?, pair(1)?],
        source: "euroc",
    })
}

fn simulated() -> Input {
    let mut scenario = slam_sim::Scenario::preset("indoor-easy", 0.2, 0).expect("preset");
    scenario.supersampling = 1;
    let sim = slam_sim::Simulation::new(&scenario).expect("simulation");
    let slam_sim::Imaging::Stereo(rig) = &scenario.imaging else {
        panic!("indoor-easy is stereo");
    };
    let camera = |c: &slam_sim::Camera| {
        let k = &c.intrinsics;
        Camera::from_kalibr(
            "pinhole",
            &[k.fx, k.fy, k.cx, k.cy],
            "radial-tangential",
            &k.distortion,
        )
        .expect("simulated intrinsics")
    };
    let (l, r) = (camera(&rig.left), camera(&rig.right));
    let size = (rig.left.width as u32, rig.left.height as u32);
    let rect = StereoRectification::from_body_poses(
        &l,
        &Se3::from_isometry(&rig.left.t_bc),
        &r,
        &Se3::from_isometry(&rig.right.t_bc),
        size,
        0.0,
    )
    .expect("rectification");
    let front = StereoFrontEnd::new(&rect, &l, &r, &slam_orb::OrbConfig::default()).expect("front");
    let pair = |i: usize| {
        let f = sim.frame(i).expect("frame");
        let image = |k: usize| GrayImage::from_raw(size.0, size.1, f.images[k].clone()).unwrap();
        (scenario.seconds(f.stamp), image(0), image(1))
    };
    Input {
        front,
        pairs: [pair(0), pair(1)],
        source: "sim",
    }
}

fn bench(c: &mut Criterion) {
    let input = real().unwrap_or_else(simulated);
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
                let (mut tracker, mut inserter) = slam_vio::sequential(TrackerConfig::default());
                tracker.track(front.frame(0, *t0, l0, r0).expect("frame 0"));
                inserter.run();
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
