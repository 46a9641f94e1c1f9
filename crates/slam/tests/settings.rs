//! `--settings`: a rig and ORB settings from ORB-SLAM3's settings file or a Kalibr folder,
//! checked against the sequence; on the real EuRoC V1_01 head (ignored without
//! `SLAM_DATA_DIR`) the EuRoC settings file gives the ATE of the folder's calibration.

use std::path::PathBuf;

use slam::{
    Cameras, Error, GroundTruth, QuaternionConvention, RunSettings, Sequence, Settings, run,
};
use slam_dataset::Euroc;
use slam_sim::{Scenario, Simulation};

fn simulated(preset: &str) -> Sequence {
    let scenario = Scenario::preset(preset, 1.0, 0).expect("preset");
    Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")))
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

const RECTIFIED: &str = "%YAML:1.0\nFile.version: \"1.0\"\nCamera.type: \"Rectified\"\n\
    Camera1.fx: 400.0\nCamera1.fy: 400.0\nCamera1.cx: 376.0\nCamera1.cy: 240.0\n\
    Camera.width: 752\nCamera.height: 480\nCamera.fps: 20\nStereo.b: 0.11\nStereo.ThDepth: 40.0\n\
    ORBextractor.nFeatures: 900\nORBextractor.scaleFactor: 1.25\nORBextractor.nLevels: 6\n\
    ORBextractor.iniThFAST: 18\nORBextractor.minThFAST: 6\n";

#[test]
fn a_settings_file_sets_the_rig_orb_and_th_depth_and_must_fit_the_sequence() {
    let dir = scratch("settings_rectified");
    let file = dir.join("rectified.yaml");
    std::fs::write(&file, RECTIFIED).expect("written");
    let settings = Settings::load(&file, &simulated("indoor-easy")).expect("loads");
    assert!(matches!(
        settings.rig.cameras,
        Cameras::RectifiedStereo { baseline, .. } if baseline == 0.11
    ));
    let run = settings.apply(&RunSettings::default());
    assert_eq!(run.rig, Some(settings.rig));
    assert_eq!(
        (run.orb.n_features, run.orb.n_levels, run.orb.ini_th_fast),
        (900, 6, 18)
    );
    assert_eq!(run.tracker.close_depth_baselines, 40.0);
    // A stereo rig for RGB-D frames.
    let e = Settings::load(&file, &simulated("rgbd-easy")).unwrap_err();
    assert!(
        matches!(&e, Error::Usage(m) if m.contains("rectified.yaml")),
        "{e}"
    );
    // A NaN focal length names the file, key and value.
    std::fs::write(
        &file,
        RECTIFIED.replace("Camera1.fx: 400.0", "Camera1.fx: .nan"),
    )
    .unwrap();
    let e = Settings::load(&file, &simulated("indoor-easy"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("rectified.yaml") && e.contains("Camera1.fx = NaN"),
        "{e}"
    );
}

#[test]
fn a_kalibr_folder_gives_a_stereo_inertial_rig() {
    let dir = scratch("settings_kalibr");
    let camera = |name: &str, extrinsics: &str| {
        format!(
            "{name}:\n{extrinsics}  camera_model: pinhole\n  distortion_coeffs: [0.0, 0.0, 0.0, 0.0]\n  \
             distortion_model: radtan\n  intrinsics: [400.0, 400.0, 376.0, 240.0]\n  resolution: [752, 480]\n"
        )
    };
    let identity = |key: &str, x: f64| {
        format!(
            "  {key}:\n  - [1.0, 0.0, 0.0, {x}]\n  - [0.0, 1.0, 0.0, 0.0]\n  - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n"
        )
    };
    let camchain = camera("cam0", &identity("T_cam_imu", 0.0))
        + &camera("cam1", &identity("T_cn_cnm1", -0.11));
    std::fs::write(dir.join("camchain-imucam-room.yaml"), camchain).unwrap();
    std::fs::write(
        dir.join("imu-room.yaml"),
        "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n\
         gyroscope_noise_density: 1.7e-4\ngyroscope_random_walk: 1.9e-5\nupdate_rate: 200.0\n",
    )
    .unwrap();
    let sequence = simulated("indoor-easy");
    let settings = Settings::load(&dir, &sequence).expect("loads");
    let Cameras::Stereo { left, right } = settings.rig.cameras else {
        panic!("{:?}", settings.rig.cameras)
    };
    assert!((right.t_bc.translation.x - 0.11).abs() < 1e-12);
    // The camchain has no rate: the sequence's.
    let Cameras::Stereo {
        left: simulated, ..
    } = sequence.rig(None).unwrap().cameras
    else {
        panic!("a simulated stereo rig")
    };
    assert!(
        (left.rate_hz - simulated.rate_hz).abs() < 1e-6,
        "{}",
        left.rate_hz
    );
    assert_eq!(settings.rig.imu.map(|i| i.rate_hz), Some(200.0));
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn the_euroc_settings_file_gives_the_ate_of_the_folders_calibration() {
    let data = PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR"));
    let head = data.join("euroc/V1_01_easy_head");
    let sequence = Sequence::Euroc(Box::new(Euroc::open(head.join("mav0")).expect("opens")));
    let settings_file = data.join("settings/orbslam3_EuRoC_stereo_inertial.yaml");
    let folder = RunSettings {
        deterministic: true,
        ..RunSettings::default()
    };
    let from_file = Settings::load(&settings_file, &sequence)
        .expect("loads")
        .apply(&folder);
    let ate = |settings: &RunSettings| {
        let rig = settings.rig_of(&sequence).expect("rig");
        let truth = GroundTruth::read(
            &head.join("V101_GT_leftcam.txt"),
            &sequence,
            &rig,
            None,
            Some(QuaternionConvention::Jpl),
        )
        .expect("ground truth");
        let settings = RunSettings {
            ground_truth: Some(truth),
            ..settings.clone()
        };
        let run = run("V1_01 head".into(), &sequence, &settings, |_, _| {}).expect("runs");
        assert_eq!(run.report.tracked, sequence.len());
        run.report.accuracy.ate_rmse.expect("ATE")
    };
    let (with_folder, with_file) = (ate(&folder), ate(&from_file));
    eprintln!(
        "ATE: folder {:.6} mm, settings file {:.6} mm",
        with_folder * 1e3,
        with_file * 1e3
    );
    // The same rig to 1e-13 m; the IMU noise differs in its third digit (1.7e-4 for 1.6968e-4).
    assert!(
        (with_folder - with_file).abs() < 0.02 * with_folder,
        "{with_folder} vs {with_file}"
    );
}
