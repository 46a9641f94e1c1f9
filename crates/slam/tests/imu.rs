//! The IMU in a run of the simulated default (indoor-easy, seed 0, IMU included): the mode the
//! data allows, and the initialisation local mapping makes against the simulation's truth.

use slam::{
    GroundTruth, Mode, QuaternionConvention, RunSettings, Sequence, TruthFrame, guess_frame, run,
};
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_optim::lie::{LieGroup, Se3};
use slam_sim::{Scenario, Simulation};

fn simulated(preset: &str, seconds: f64) -> Sequence {
    let scenario = Scenario::preset(preset, seconds, 0).expect("preset");
    Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")))
}

#[test]
fn the_mode_is_the_most_capable_the_data_allows_and_refuses_what_it_cannot() {
    let stereo = simulated("indoor-easy", 1.0);
    assert_eq!(Mode::resolve(None, &stereo).unwrap(), Mode::StereoInertial);
    assert_eq!(
        Mode::resolve(Some(Mode::Stereo), &stereo).unwrap(),
        Mode::Stereo
    );
    for refused in [Mode::Rgbd, Mode::MonoInertial] {
        let error = Mode::resolve(Some(refused), &stereo).unwrap_err();
        assert!(error.to_string().contains(refused.name()), "{error}");
    }
    let rgbd = simulated("rgbd-easy", 1.0);
    assert_eq!(Mode::resolve(None, &rgbd).unwrap(), Mode::Rgbd);
    // One camera of either rig: the left one, the colour one.
    for sequence in [&stereo, &rgbd] {
        assert_eq!(
            Mode::resolve(Some(Mode::Mono), sequence).unwrap(),
            Mode::Mono
        );
    }
    assert!(Mode::resolve(Some(Mode::StereoInertial), &rgbd).is_err());
}

/// The simulation's body truth as poses of its left camera (`T_wc = T_wb · T_bc`), with its
/// biases: what a `--gt` file of camera poses gives.
fn camera_truth(sequence: &Sequence) -> GroundTruth {
    let rig = sequence.rig(None).expect("rig");
    let body = sequence.ground_truth().expect("a truth");
    assert_eq!(body.frame, TruthFrame::Body);
    let t_bc = rig.t_b_camera();
    let poses = body
        .trajectory
        .poses
        .iter()
        .map(|t_wb| t_wb.compose(&t_bc))
        .collect();
    let (samples, _) = sequence.imu();
    let guess = |truth: &GroundTruth| {
        guess_frame(&truth.trajectory, &samples, &Se3::identity(), &t_bc)
            .expect("samples")
            .1
    };
    let camera = GroundTruth {
        trajectory: Trajectory::stamped(body.trajectory.stamps.clone().unwrap(), poses).unwrap(),
        frame: TruthFrame::Camera,
        ..body.clone()
    };
    assert_eq!(guess(&body), TruthFrame::Body);
    assert_eq!(guess(&camera), TruthFrame::Camera);
    camera
}

/// The initialisation against a ground truth of camera poses (a wrong frame would put gravity
/// 90° off), and the check of the rig's `T_bc` rotation against the gyro: the simulation's is
/// exact, so the hand-eye rotation lands on it.
#[test]
fn stereo_inertial_initialises_gravity_and_biases_against_the_truth() {
    let sequence = simulated("indoor-easy", 12.0);
    let settings = RunSettings {
        deterministic: true,
        ground_truth: Some(camera_truth(&sequence)),
        ..RunSettings::default()
    };
    let report = run("sim".into(), &sequence, &settings, |_, _| {})
        .expect("run")
        .report;
    let imu = report.imu;
    let at = imu.imu_initialised_s.expect("initialised");
    assert!(at < 10.0, "initialised at {at} s");
    // Issue 22's figures: gravity within 0.5°, gyro bias within 10 % of the true one + 1e-4
    // rad/s (the simulated bias walks from its initial value, 0.08 rad/s, by far less than
    // that over 12 s).
    let gravity = imu.gravity_error_deg.expect("a truth");
    assert!(gravity <= 0.5, "gravity error {gravity}°");
    let gyro = imu.gyro_bias_error.expect("a truth");
    let true_gyro = slam_sim::ImuConfig::default().initial_bias.gyro.norm();
    assert!(
        gyro <= 0.1 * true_gyro + 1e-4,
        "gyro bias error {gyro} rad/s"
    );
    let ate = report.accuracy.ate_rmse.expect("a truth");
    assert!(ate < 0.02, "ATE {ate} m against the camera poses");
    assert_eq!(imu.time_offset_ms, None, "not estimated unless asked");
    let t_bc_error = imu.t_bc_rotation_error_deg.expect("rotation enough");
    assert!(
        t_bc_error < 0.5,
        "T_bc rotation {t_bc_error}° from the gyro's"
    );
    // Visual-only, the same sequence gives no initialisation and no check.
    let visual = RunSettings {
        mode: Some(Mode::Stereo),
        ..settings
    };
    let report = run("sim".into(), &sequence, &visual, |_, _| {})
        .expect("run")
        .report;
    assert_eq!(report.imu.imu_initialised_s, None);
    assert_eq!(report.imu.t_bc_rotation_error_deg, None);
}

#[test]
fn visual_inertial_local_ba_keeps_tracking_within_a_centimetre() {
    let sequence = simulated("indoor-easy", 12.0);
    let mut settings = RunSettings {
        deterministic: true,
        ..RunSettings::default()
    };
    settings.mapping.inertial_ba = true;
    let report = run("sim".into(), &sequence, &settings, |_, _| {})
        .expect("run")
        .report;
    assert!(report.imu.imu_initialised_s.is_some());
    assert_eq!(report.lost, 0);
    let ate = report.accuracy.ate_rmse.expect("a truth");
    assert!(ate < 0.01, "ATE {ate} m");
}

/// Issue 22's outage row: a second of black frames after the initialisation, carried by the
/// IMU. Every frame of the outage has a pose from the IMU alone, vision takes over again within
/// 5 frames of the images returning, and the camera's displacement over the outage (from the
/// last frame vision tracked before it to the last IMU-only frame) is within 10 cm of the
/// truth's.
#[test]
fn a_one_second_black_outage_is_carried_by_the_imu() {
    use slam::Images;
    use slam_sim::{Outage, OutageKind};
    use slam_vio::TrackingState;

    let (start, end) = (10.0, 11.0);
    let outage = Outage {
        start,
        end,
        kind: OutageKind::Black,
    };
    let scenario = Scenario::preset("indoor-easy", 13.0, 0)
        .expect("preset")
        .with_outage(outage);
    let simulation = Simulation::new(&scenario).expect("simulation");
    let stamps = simulation.camera_stamps.clone();
    let truth: Vec<Se3> = stamps
        .iter()
        .map(|&ns| Se3::from_isometry(&simulation.camera_pose(0, ns).expect("pose")))
        .collect();
    let seconds: Vec<f64> = stamps.iter().map(|&ns| scenario.seconds(ns)).collect();
    let sequence = Sequence::Simulated(Box::new(simulation));
    assert!(matches!(sequence.images(0), Ok((_, Images::Stereo(..)))));
    let settings = RunSettings {
        deterministic: true,
        ..RunSettings::default()
    };
    let mut states = vec![None; stamps.len()];
    let run = run("sim".into(), &sequence, &settings, |i, r| {
        states[i] = r.map(|r| r.state);
    })
    .expect("run");
    let init = run.report.imu.imu_initialised_s.expect("initialised");
    assert!(init < start, "initialised at {init} s");
    let inside: Vec<usize> = (0..stamps.len())
        .filter(|&i| (start..end).contains(&seconds[i]))
        .collect();
    for &i in &inside {
        assert_eq!(states[i], Some(TrackingState::ImuOnly), "frame {i}");
    }
    let back = inside.last().expect("an outage") + 1;
    let resumed = (back..states.len())
        .find(|&i| states[i] == Some(TrackingState::Ok))
        .expect("vision resumes");
    assert!(
        resumed - back < 5,
        "vision resumed {} frames late",
        resumed - back
    );
    // The displacement over the outage, estimated and true, from the last frame before it.
    let before = inside[0] - 1;
    let last = *inside.last().expect("an outage");
    let pose_at = |i: usize| {
        let t = stamps[i] as f64 * 1e-9;
        let k = run
            .trajectory
            .stamps
            .as_ref()
            .expect("stamps")
            .iter()
            .position(|s| (s - t).abs() < 1e-6)
            .expect("a pose");
        run.trajectory.poses[k]
    };
    let moved = pose_at(before)
        .inverse()
        .compose(&pose_at(last))
        .translation;
    let truly = truth[before].inverse().compose(&truth[last]).translation;
    let error = (moved - truly).norm();
    assert!(
        error <= 0.10,
        "{error} m off after {} s on the IMU",
        seconds[last] - seconds[before]
    );
    assert_eq!(run.report.lost, 0);
    eprintln!(
        "outage: {error:.4} m off over {:.2} s ({:.3} m moved), vision back {} frames after",
        seconds[last] - seconds[before],
        truly.norm(),
        resumed - back
    );
}

/// A `--gt` file: camera poses are told from body poses by the accelerometer, quaternions of
/// the other convention are refused with a hint (never taken silently), and a bad file names
/// itself, the line and the value.
#[test]
fn a_ground_truth_file_is_read_in_the_frame_the_accelerometer_says() {
    let sequence = simulated("indoor-easy", 3.0);
    let rig = sequence.rig(None).expect("rig");
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join("camera_truth.csv");
    let camera = camera_truth(&sequence);
    camera
        .trajectory
        .write(&path, TrajectoryFormat::Euroc)
        .unwrap();
    let read = |path: &std::path::Path, convention| {
        GroundTruth::read(path, &sequence, &rig, None, convention)
    };
    let truth = read(&path, Some(QuaternionConvention::Hamilton)).expect("read");
    assert_eq!(truth.frame, TruthFrame::Camera);
    assert_eq!(truth.inferred_convention, None);
    assert_eq!(truth.trajectory.len(), camera.trajectory.len());
    assert!(truth.biases.is_none(), "8 columns carry no biases");
    let error = read(&path, Some(QuaternionConvention::Jpl))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("fit neither frame") && error.contains("--gt-quaternion hamilton"),
        "{error}"
    );
    // Unnamed, a file written with the transposed rotations is read as JPL's, and says so.
    let jpl = dir.join("jpl_truth.csv");
    let transposed = Trajectory {
        stamps: camera.trajectory.stamps.clone(),
        poses: camera
            .trajectory
            .poses
            .iter()
            .map(|p| Se3::new(p.rotation.inverse(), p.translation))
            .collect(),
    };
    transposed.write(&jpl, TrajectoryFormat::Euroc).unwrap();
    let truth = read(&jpl, None).expect("read as JPL");
    assert_eq!(truth.inferred_convention, Some(QuaternionConvention::Jpl));
    assert_eq!(truth.frame, TruthFrame::Camera);
    let back = truth.trajectory.poses[5]
        .rotation
        .compose(&camera.trajectory.poses[5].rotation.inverse());
    assert!(back.log().norm() < 1e-6, "the rotations read back");
    let error = read(&jpl, Some(QuaternionConvention::Hamilton))
        .unwrap_err()
        .to_string();
    assert!(error.contains("--gt-quaternion jpl"), "{error}");
    let bad = dir.join("bad_truth.txt");
    std::fs::write(&bad, "1.0 0 0 0 0 0 0 1\n2.0 0 0 x 0 0 0 1\n").unwrap();
    let error = read(&bad, None).unwrap_err().to_string();
    assert!(
        error.contains("bad_truth.txt:2") && error.contains("\"x\""),
        "{error}"
    );
    // KITTI rows need one pose per frame.
    let kitti = dir.join("short.kitti");
    Trajectory {
        stamps: None,
        poses: vec![Se3::identity(); 3],
    }
    .write(&kitti, TrajectoryFormat::Kitti)
    .unwrap();
    let error = read(&kitti, None).unwrap_err().to_string();
    assert!(error.contains("3 poses for"), "{error}");
}

/// Issue 22's time-offset row: images taken 15 ms after their stamps on the IMU's clock. With
/// `estimate_time_offset` the offset is found to within 1 ms and the trajectory, stamped on the
/// IMU's clock, is as accurate as without an offset.
#[test]
fn an_injected_camera_imu_time_offset_is_estimated_to_a_millisecond() {
    let scenario = Scenario::preset("indoor-easy", 10.0, 0)
        .expect("preset")
        .with_time_offset(0.015);
    let sequence = Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")));
    let settings = RunSettings {
        deterministic: true,
        estimate_time_offset: true,
        ..RunSettings::default()
    };
    let report = run("sim".into(), &sequence, &settings, |_, _| {})
        .expect("run")
        .report;
    let offset_ms = report.imu.time_offset_ms.expect("an estimate");
    assert!((offset_ms - 15.0).abs() <= 1.0, "offset {offset_ms} ms");
    let ate = report.accuracy.ate_rmse.expect("a truth");
    assert!(ate < 0.01, "ATE {ate} m");
}
