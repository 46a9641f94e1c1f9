//! Loading IMU noise from EuRoC's sensor.yaml and Kalibr's imu.yaml.

use slam_preint::{Error, ImuNoise};

/// The layout of EuRoC's `imu0/sensor.yaml` (OpenCV directive line, `T_BS` matrix).
const EUROC: &str = "%YAML:1.0
sensor_type: imu
comment: VI-Sensor IMU (ADIS16448)
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200
gyroscope_noise_density: 1.6968e-04     # [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 1.9393e-05       # [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 2.0000e-3  # [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 3.0000e-3    # [ m / s^3 / sqrt(Hz) ]
";

/// Kalibr's `imu.yaml`: the parameters under the IMU's name.
const KALIBR: &str = "imu0:
  T_i_b:
    - [1.0, 0.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0, 0.0]
    - [0.0, 0.0, 1.0, 0.0]
    - [0.0, 0.0, 0.0, 1.0]
  accelerometer_noise_density: 0.006
  accelerometer_random_walk: 0.0002
  gyroscope_noise_density: 0.0004
  gyroscope_random_walk: 4.0e-06
  model: calibrated
  rostopic: /imu0
  time_offset: 0.0
  update_rate: 200.0
";

#[test]
fn euroc_sensor_yaml() {
    assert_eq!(ImuNoise::from_yaml_str(EUROC).unwrap(), ImuNoise::euroc());
}

#[test]
fn kalibr_imu_yaml() {
    let n = ImuNoise::from_yaml_str(KALIBR).unwrap();
    assert_eq!(n, ImuNoise::new(4e-4, 6e-3, 4e-6, 2e-4).unwrap());
    // The flat layout of imu_utils / slam-allan.
    let flat = KALIBR.replace("imu0:\n", "").replace("\n  ", "\n");
    assert_eq!(ImuNoise::from_yaml_str(flat.trim_start()).unwrap(), n);
}

#[test]
fn bad_yaml_names_the_file() {
    let dir = std::env::temp_dir().join(format!("slam-preint-yaml-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("imu.yaml");
    std::fs::write(&path, "gyroscope_noise_density: [1, 2\n").unwrap();
    let e = ImuNoise::from_yaml_file(&path).unwrap_err();
    assert!(
        matches!(&e, Error::Yaml { path: p, .. } if p == &path),
        "{e}"
    );
    assert!(e.to_string().contains("imu.yaml"), "{e}");
    std::fs::write(&path, "gyroscope_noise_density: 1e-3\n").unwrap();
    let e = ImuNoise::from_yaml_file(&path).unwrap_err();
    assert!(e.to_string().contains("accelerometer_noise_density"), "{e}");
    std::fs::write(&path, EUROC.replace("2.0000e-3", "-2.0e-3")).unwrap();
    assert!(matches!(
        ImuNoise::from_yaml_file(&path),
        Err(Error::InvalidNoise {
            name: "accelerometer_noise_density",
            ..
        })
    ));
    assert!(matches!(
        ImuNoise::from_yaml_file(dir.join("missing.yaml")),
        Err(Error::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn reads_the_euroc_file() {
    let dir = std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR is set");
    let path = format!("{dir}/euroc/V1_01_easy_head/mav0/imu0/sensor.yaml");
    assert_eq!(ImuNoise::from_yaml_file(path).unwrap(), ImuNoise::euroc());
}
