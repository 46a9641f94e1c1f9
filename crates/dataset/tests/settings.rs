//! ORB-SLAM3's settings files as its users keep them (ignored without `SLAM_DATA_DIR`): the
//! EuRoC one gives the cameras, extrinsics and IMU of the EuRoC calibration folder.

mod common;

use common::{real_data, scratch};
use slam_dataset::{
    Error, SettingsCameras, read_camera_yaml, read_imu_yaml, read_orb_slam_settings,
};
use slam_optim::lie::LieGroup;

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn the_euroc_settings_file_gives_the_euroc_folders_calibration() {
    let settings =
        read_orb_slam_settings(real_data("settings/orbslam3_EuRoC_stereo_inertial.yaml")).unwrap();
    let mav0 = real_data("euroc/V1_01_easy_head/mav0");
    let cam0 = read_camera_yaml(mav0.join("cam0/sensor.yaml")).unwrap();
    let cam1 = read_camera_yaml(mav0.join("cam1/sensor.yaml")).unwrap();
    let imu = read_imu_yaml(mav0.join("imu0/sensor.yaml")).unwrap();
    let SettingsCameras::Stereo { left, right } = settings.cameras else {
        panic!("{:?}", settings.cameras)
    };
    // Intrinsics and distortion as written in both (the settings add k3 = 0).
    for (from_settings, from_folder) in [(left, cam0), (right, cam1)] {
        let (a, b) = (from_settings.camera.pinhole(), from_folder.camera.pinhole());
        assert_eq!((a.fx, a.fy, a.cx, a.cy), (b.fx, b.fy, b.cx, b.cy));
        assert_eq!(from_settings.camera.k1(), from_folder.camera.k1());
        assert_eq!(from_settings.resolution, from_folder.resolution);
        assert_eq!(from_settings.rate_hz, from_folder.rate_hz);
    }
    // Tbc is cam0's T_BS as written (12 digits).
    let pose_error = |a: &slam_optim::lie::Se3, b: &slam_optim::lie::Se3| {
        let d = a.inverse().compose(b);
        (d.translation.norm(), d.rotation.log().norm())
    };
    let (dt, dr) = pose_error(&left.t_bc, &cam0.t_bc);
    assert!(dt < 1e-10 && dr < 1e-10, "cam0: {dt} m, {dr} rad");
    // cam1 from LEFT.R, RIGHT.R and RIGHT.P's baseline: OpenCV's rectification of the same
    // extrinsics, so cam1's T_BS to the rectification's precision.
    let (dt, dr) = pose_error(&right.t_bc, &cam1.t_bc);
    eprintln!("cam1 from the rectification: {dt:.2e} m, {dr:.2e} rad from T_BS");
    assert!(dt < 1e-9 && dr < 1e-9, "cam1: {dt} m, {dr} rad");
    // IMU noise to the 2 digits the settings file writes (1.7e-4 for 1.6968e-4).
    let noise = settings.imu.unwrap();
    assert_eq!(noise.rate_hz, imu.rate_hz);
    let pairs = [
        (noise.noise.gyro_noise_density, imu.noise.gyro_noise_density),
        (
            noise.noise.accel_noise_density,
            imu.noise.accel_noise_density,
        ),
        (noise.noise.gyro_random_walk, imu.noise.gyro_random_walk),
        (noise.noise.accel_random_walk, imu.noise.accel_random_walk),
    ];
    for (a, b) in pairs {
        assert!((a - b).abs() <= 0.002 * b, "{a} vs {b}");
    }
    let orb = settings.orb.unwrap();
    assert_eq!(
        (
            orb.n_features,
            orb.n_levels,
            orb.ini_th_fast,
            orb.min_th_fast
        ),
        (1200, 8, 20, 7)
    );
    assert_eq!(settings.close_depth_baselines, Some(35.0));
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn the_tum_and_realsense_files_of_the_1_0_dialect_load() {
    let tum = read_orb_slam_settings(real_data("settings/orbslam3_TUM1_rgbd.yaml")).unwrap();
    let SettingsCameras::Rgbd {
        camera,
        baseline,
        depth_map_factor,
    } = tum.cameras
    else {
        panic!("{:?}", tum.cameras)
    };
    // ORB-SLAM2's bf of 40 for the Kinect: Stereo.b · fx.
    assert!((baseline * camera.camera.pinhole().fx - 40.0).abs() < 0.01);
    assert_eq!(depth_map_factor, 5000.0);
    assert_eq!(camera.camera.k1(), 0.262383);
    assert_eq!(tum.close_depth_baselines, Some(40.0));

    let realsense = read_orb_slam_settings(real_data(
        "settings/orbslam3_RealSense_D435i_stereo_inertial.yaml",
    ))
    .unwrap();
    let SettingsCameras::RectifiedStereo { left, baseline } = realsense.cameras else {
        panic!("{:?}", realsense.cameras)
    };
    assert_eq!((left.resolution, baseline), ((640, 480), 0.0499585));
    assert!(
        (left.t_bc.translation - nalgebra::Vector3::new(-0.005, -0.005, 0.0117)).norm() < 1e-12
    );
    assert_eq!(realsense.imu.map(|i| i.rate_hz), Some(200.0));
    assert_eq!(realsense.orb.map(|o| o.n_features), Some(1250));
}

#[test]
fn a_settings_file_on_disk_is_named_in_its_errors() {
    let dir = scratch("settings_errors");
    let file = dir.join("broken.yaml");
    std::fs::write(
        &file,
        "%YAML:1.0\nFile.version: \"1.0\"\nCamera.type: \"PinHole\"\nCamera1.fx:[1\n",
    )
    .unwrap();
    let e = read_orb_slam_settings(&file).unwrap_err();
    assert!(
        matches!(e, Error::Yaml { ref path, .. } if *path == file),
        "{e}"
    );
    let e = read_orb_slam_settings(dir.join("absent.yaml")).unwrap_err();
    assert!(
        matches!(e, Error::Io { .. }) && e.to_string().contains("absent.yaml"),
        "{e}"
    );
}
