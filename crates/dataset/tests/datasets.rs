//! Dataset readers on data the project generates (slam-sim's EuRoC and TUM writers), on
//! broken copies of it, and (ignored without `SLAM_DATA_DIR`) on the real EuRoC V1_01 head.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use slam_camera::CameraCalibration;
use slam_dataset::euroc::CameraFolder;
use slam_dataset::{Error, Euroc, Event, Trajectory, TrajectoryFormat, TumRgbd, tum};
use slam_sim::{Imaging, Scenario, Simulation, writer};

mod common;

use common::{real_data, scratch};

/// The `sensor.yaml` calibration of a camera folder the sequence must have.
fn calibration<'a>(folder: &'a Option<CameraFolder>, name: &str) -> &'a CameraCalibration {
    folder
        .as_ref()
        .and_then(|c| c.calibration.as_ref())
        .unwrap_or_else(|| panic!("{name}/sensor.yaml"))
}

fn simulate(preset: &str, seconds: f64, dir: &Path) -> Simulation {
    let scenario = Scenario::preset(preset, seconds, 3).expect("preset");
    let sim = Simulation::new(&scenario).expect("simulation");
    writer::write(&sim, dir, &mut |_, _| {}).expect("written");
    sim
}

/// One simulated EuRoC sequence shared by the tests (building a simulation takes seconds).
fn euroc_sim() -> &'static (PathBuf, Simulation) {
    static SIM: OnceLock<(PathBuf, Simulation)> = OnceLock::new();
    SIM.get_or_init(|| {
        let dir = scratch("euroc_sim");
        let sim = simulate("indoor-easy", 0.5, &dir);
        (dir, sim)
    })
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("dir");
    for entry in std::fs::read_dir(from).expect("readable") {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).expect("copied");
        }
    }
}

#[test]
fn reads_what_slam_sim_writes_as_euroc() {
    let (dir, sim) = euroc_sim();
    let seq = Euroc::open(dir).expect("opens");
    assert_eq!(seq.stereo.len(), sim.camera_stamps.len());
    assert!(seq.unpaired.is_empty());
    let stamps: Vec<i64> = seq.stereo.iter().map(|f| f.stamp_ns).collect();
    assert_eq!(stamps, sim.camera_stamps);
    let imu = seq.imu.as_ref().expect("imu0");
    assert_eq!(imu.rows.len(), sim.imu.len());
    for ((s, ns), truth) in imu.rows.iter().zip(&sim.imu_stamps).zip(&sim.imu) {
        assert_eq!(s.stamp_ns, *ns);
        assert_eq!(s.sample.gyro, truth.gyro);
        assert_eq!(s.sample.accel, truth.accel);
        assert_eq!(s.sample.t, *ns as f64 * 1e-9);
    }
    let noise = &sim.scenario.imu.noise;
    let cal = imu.calibration.as_ref().expect("imu sensor.yaml");
    assert_eq!(cal.noise.gyro_noise_density, noise.gyro_noise_density);
    assert_eq!(cal.noise.accel_random_walk, noise.accel_random_walk);
    let Imaging::Stereo(rig) = &sim.scenario.imaging else {
        panic!("stereo preset")
    };
    let cam0 = calibration(&seq.cam0, "cam0");
    let written = cam0.t_bc.matrix();
    let truth = rig.left.t_bc.matrix();
    assert!((written - truth).abs().max() < 1e-15, "{written} {truth}");
    assert_eq!(cam0.camera, rig.left.camera);
    assert_eq!(cam0.resolution, rig.left.resolution);

    // Events: every frame and sample once, in time order, IMU first at equal stamps.
    let events: Vec<Event<'_>> = seq.events().collect();
    assert_eq!(events.len(), seq.stereo.len() + imu.rows.len());
    assert!(
        events
            .windows(2)
            .all(|w| w[0].stamp_ns() <= w[1].stamp_ns())
    );
    for w in events.windows(2) {
        if w[0].stamp_ns() == w[1].stamp_ns() {
            assert!(matches!((w[0], w[1]), (Event::Imu(_), Event::Stereo(_))));
        }
    }

    // Lazy images decode to what was rendered.
    let (left, right) = seq.stereo[1].load().expect("images");
    let frame = sim.frame(1).expect("frame");
    assert_eq!(left.as_raw(), &frame.images[0]);
    assert_eq!(right.as_raw(), &frame.images[1]);

    // Ground truth at IMU rate with the simulated poses.
    let gt = seq.ground_truth.as_ref().expect("ground truth");
    assert_eq!(gt.source, "state_groundtruth_estimate0");
    assert_eq!(gt.states.len(), sim.imu.len());
    let state = sim.state(gt.states[7].stamp_ns);
    assert!((gt.states[7].position - state.position).norm() < 1e-12);
    let trajectory = gt.trajectory().expect("poses");
    assert_eq!(trajectory.len(), gt.states.len());
    // The same file read as a trajectory (17 columns, format guessed).
    let csv = dir.join("mav0/state_groundtruth_estimate0/data.csv");
    let format = TrajectoryFormat::guess(&csv).expect("guessed");
    assert_eq!(format, TrajectoryFormat::Euroc);
    assert_eq!(Trajectory::read(&csv, format).expect("read"), trajectory);
}

#[test]
fn ground_truth_from_vicon_or_leica() {
    let dir = scratch("euroc_gt_sources");
    let mav = dir.join("mav0");
    std::fs::create_dir_all(mav.join("vicon0")).expect("dir");
    std::fs::create_dir_all(mav.join("leica0")).expect("dir");
    std::fs::write(
        mav.join("leica0/data.csv"),
        "#timestamp [ns],p_x,p_y,p_z\n100,1,2,3\n200,1.5,2,3\n",
    )
    .expect("written");
    let seq = Euroc::open(&dir).expect("opens");
    let gt = seq.ground_truth.expect("leica0");
    assert_eq!(gt.source, "leica0");
    assert_eq!(gt.states.len(), 2);
    assert!(gt.states[0].rotation.is_none() && gt.trajectory().is_none());
    assert!(seq.cam0.is_none() && seq.imu.is_none());
    std::fs::write(
        mav.join("vicon0/data.csv"),
        "#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z\n100,1,2,3,1,0,0,0\n150,1,2,3,0,0,0,1\n",
    )
    .expect("written");
    let gt = Euroc::open(&dir)
        .expect("opens")
        .ground_truth
        .expect("vicon0");
    assert_eq!(gt.source, "vicon0");
    assert_eq!(gt.trajectory().map(|t| t.len()), Some(2));
    assert!((gt.states[1].rotation.expect("pose").angle() - std::f64::consts::PI).abs() < 1e-12);
    // `gt0`, the state estimate's short name, comes before Vicon and Leica.
    std::fs::create_dir_all(mav.join("gt0")).expect("dir");
    std::fs::write(
        mav.join("gt0/data.csv"),
        "#timestamp,p,q,v,bw,ba\n100,1,2,3,1,0,0,0,0.1,0,0,0.002,0.02,0.07,-0.01,0.1,0.09\n",
    )
    .expect("written");
    let gt = Euroc::open(&dir).expect("opens").ground_truth.expect("gt0");
    assert_eq!(gt.source, "gt0");
    assert_eq!(
        gt.states[0].gyro_bias,
        Some(nalgebra::Vector3::new(0.002, 0.02, 0.07))
    );
}

/// Replaces line `line` (1-based) of `file` by `text`.
fn replace_line(file: &Path, line: usize, text: &str) {
    let content = std::fs::read_to_string(file).expect("readable");
    let mut lines: Vec<&str> = content.lines().collect();
    lines[line - 1] = text;
    std::fs::write(file, lines.join("\n") + "\n").expect("writable");
}

#[test]
fn broken_euroc_files_are_errors_naming_file_and_line() {
    let dir = scratch("euroc_broken");
    copy_dir(&euroc_sim().0, &dir);
    let mav = dir.join("mav0");
    let imu = mav.join("imu0/data.csv");
    let original = std::fs::read_to_string(&imu).expect("imu csv");
    let line3 = original.lines().nth(2).expect("row").to_string();
    let line4 = original.lines().nth(3).expect("row").to_string();

    // A row of the IMU record whose values do not parse is one bad sample: dropped, with
    // the file, line and value listed.
    let stamp4 = line4.split(',').next().expect("stamp").to_string();
    let rows = Euroc::open(&dir)
        .expect("opens")
        .imu
        .expect("imu0")
        .rows
        .len();
    for (bad, value) in [
        (format!("{stamp4},abc,0,0,0,0,0"), "abc"),
        (format!("{stamp4},nan,0,0,0,0,0"), "nan"),
        ("1,2,3".to_string(), "found 3"),
    ] {
        replace_line(&imu, 4, &bad);
        let read = Euroc::open(&dir).expect("opens").imu.expect("imu0");
        assert_eq!(read.rows.len(), rows - 1, "{bad}");
        assert_eq!(read.skipped.len(), 1, "{bad}");
        let skipped = &read.skipped[0];
        assert_eq!((&skipped.path, skipped.line), (&imu, 4));
        assert!(skipped.reason.contains(value), "{skipped}");
    }
    // line 4 with line 3's stamp: not after the previous one
    replace_line(&imu, 4, &line3);
    match Euroc::open(&dir) {
        Err(Error::NonMonotonic { path, line, .. }) => assert_eq!((path, line), (imu.clone(), 4)),
        other => panic!("expected a non-monotonic error, got {other:?}"),
    }
    std::fs::write(&imu, &original).expect("restored");
    assert!(Euroc::open(&dir).is_ok());

    // A listed image that is not there: the sequence opens, that frame's load names it.
    let csv = mav.join("cam1/data.csv");
    let listing = std::fs::read_to_string(&csv).expect("cam1 csv");
    let row = listing.lines().nth(2).expect("row");
    let missing = mav
        .join("cam1/data")
        .join(row.split(',').nth(1).expect("name"));
    std::fs::remove_file(&missing).expect("removed");
    let seq = Euroc::open(&dir).expect("opens without one image");
    let frame = seq
        .stereo
        .iter()
        .find(|f| f.right == missing)
        .expect("the frame stays listed");
    match frame.load() {
        Err(Error::Missing { path, .. }) => assert_eq!(path, missing),
        other => panic!("expected a missing-image error, got {other:?}"),
    }
    // Empty files are empty records, not errors or panics.
    std::fs::write(&imu, "").expect("emptied");
    std::fs::write(&csv, "#timestamp [ns],filename\n").expect("emptied");
    let seq = Euroc::open(&dir).expect("opens");
    assert!(seq.stereo.is_empty());
    assert_eq!(seq.imu.map(|i| i.rows.len()), Some(0));
    assert_eq!(seq.unpaired.len(), seq.cam0.map_or(0, |c| c.rows.len()));
}

#[test]
fn reads_what_slam_sim_writes_as_tum_rgbd() {
    let dir = scratch("tum_sim");
    let sim = simulate("rgbd-easy", 0.2, &dir);
    let seq = TumRgbd::open(&dir).expect("opens");
    assert_eq!(seq.rgb.len(), sim.camera_stamps.len());
    let pairs = seq.associate(tum::DEFAULT_MAX_DIFFERENCE, 0.0);
    assert_eq!(pairs.len(), seq.rgb.len());
    assert!(pairs.iter().all(|p| p.rgb.stamp == p.depth.stamp));
    let frame = sim.frame(0).expect("frame");
    let (w, h, depth) = pairs[0].depth.load_depth().expect("depth");
    assert_eq!((w * h) as usize, frame.depths[0].len());
    for (ours, truth) in depth.iter().zip(&frame.depths[0]) {
        if *ours > 0.0 {
            assert!(
                (ours - truth).abs() <= 0.5 / 5000.0 + 1e-6,
                "{ours} vs {truth}"
            );
        }
    }
    let rgb = pairs[0].rgb.load_rgb().expect("colour");
    assert_eq!(rgb.width(), w);
    let gt = seq.ground_truth.as_ref().expect("groundtruth.txt");
    assert!(!gt.is_empty());
    assert!(seq.accelerometer.as_ref().is_some_and(|a| !a.is_empty()));

    // A missing listed image: the sequence opens, that image's load names it.
    std::fs::remove_file(&seq.rgb[1].path).expect("removed");
    let reopened = TumRgbd::open(&dir).expect("opens without one image");
    match reopened.rgb[1].load_rgb() {
        Err(Error::Missing { path, .. }) => assert_eq!(path, seq.rgb[1].path),
        other => panic!("expected a missing-image error, got {other:?}"),
    }
}

#[test]
fn associate_py_rule() {
    // Greedy by difference, one-to-one, strict tolerance: 1.0 takes 1.01 (diff 0.01) before
    // 1.03 could; 2.0 has nothing within 0.02; 3.0 takes 3.015.
    let rgb = [1.0, 1.02, 2.0, 3.0];
    let depth = [1.01, 1.03, 2.02, 3.015];
    let pairs = tum::associate_nearest(&rgb, &depth, 0.02, 0.0);
    assert_eq!(pairs, vec![(0, 0), (1, 1), (3, 3)]);
    // an offset added to the second list
    let shifted: Vec<f64> = depth.iter().map(|d| d - 0.5).collect();
    assert_eq!(tum::associate_nearest(&rgb, &shifted, 0.02, 0.5), pairs);
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn real_euroc_v1_01_head() {
    let root = real_data("euroc/V1_01_easy_head");
    let seq = Euroc::open(&root).expect("opens");
    assert_eq!(seq.stereo.len(), 95);
    assert_eq!(seq.stereo[0].stamp_ns, 1403715273262142976);
    // cam1/data.csv of this cut-down copy lists four rows past the last image of cam0.
    assert_eq!(seq.unpaired.len(), 4);
    assert!(seq.unpaired.iter().all(|u| u.camera == 1 && u.line >= 97));
    let imu = seq.imu.as_ref().expect("imu0");
    assert_eq!(imu.rows.len(), 29120);
    assert!(imu.rows.windows(2).all(|w| w[0].stamp_ns < w[1].stamp_ns));
    assert_eq!(imu.rows[0].sample.gyro.y, 0.017453292519943295);
    assert_eq!(
        Some(imu.rows[0].sample.accel.x),
        "9.0874956666666655".parse().ok()
    );
    let cal = imu.calibration.as_ref().expect("imu yaml");
    assert_eq!(cal.rate_hz, 200.0);
    assert_eq!(cal.noise, slam_preint::ImuNoise::euroc());
    let cam0 = calibration(&seq.cam0, "cam0");
    let euroc_cam0 = slam_camera::Camera::from_kalibr(
        "pinhole",
        &[458.654, 457.296, 367.215, 248.375],
        "radial-tangential",
        &[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
    )
    .expect("cam0 model");
    assert_eq!(cam0.camera, euroc_cam0);
    assert_eq!(cam0.resolution, (752, 480));
    assert_eq!(cam0.rate_hz, 20.0);
    // The rotation is re-orthonormalised (to 1e-12 here); the translation is as written.
    let t_bc0 = cam0.t_bc.matrix();
    assert!((t_bc0[(0, 0)] - 0.0148655429818).abs() < 1e-9);
    assert!((t_bc0[(2, 0)] + 0.0257744366974).abs() < 1e-9);
    assert_eq!(cam0.t_bc.translation.y, -0.064676986768);
    let cam1 = calibration(&seq.cam1, "cam1");
    let k1 = cam1.camera.pinhole();
    assert_eq!(
        [k1.fx, k1.fy, k1.cx, k1.cy],
        [457.587, 456.134, 379.999, 255.238]
    );
    assert_eq!(cam1.t_bc.translation.y, 0.0453689425024);
    // baseline of the rig, as published with ORB-SLAM2's settings (≈ 0.1101 m)
    let baseline = (cam0.t_bc.translation - cam1.t_bc.translation).norm();
    assert!((baseline - 0.1101).abs() < 5e-4, "{baseline}");
    // No ground truth data.csv in this copy.
    assert!(seq.ground_truth.is_none());
    let (left, right) = seq.stereo[94].load().expect("last frame");
    assert_eq!((left.width(), left.height()), (752, 480));
    assert_eq!(right.dimensions(), left.dimensions());
    assert_eq!(seq.events().count(), 95 + 29120);
}
