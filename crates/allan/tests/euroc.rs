//! The real EuRoC IMU files of `SLAM_DATA_DIR` (the MAV is moving in them, so only reading,
//! timing and the absence of failures are checked, not the noise values).

use slam_allan::{AnalysisConfig, Axis, ImuRecord, analyze, kalibr_yaml};
use slam_dataset::imu::read_csv;
use std::path::PathBuf;

fn imu_csv(sequence: &str) -> PathBuf {
    let dir = std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR");
    PathBuf::from(dir)
        .join("euroc")
        .join(sequence)
        .join("mav0/imu0/data.csv")
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn euroc_imu_files_read_and_analyse() {
    for (sequence, lines) in [("V1_01_easy_head", 29_120), ("V1_02_medium_imu_gt", 7_999)] {
        let record = ImuRecord::from_samples(&read_csv(imu_csv(sequence)).unwrap()).unwrap();
        assert_eq!(
            record.len() + record.duplicates().len(),
            lines,
            "{sequence}"
        );
        let timing = record.timing().unwrap();
        assert!(
            (timing.rate - 200.0).abs() < 0.1,
            "{sequence}: {} Hz",
            timing.rate
        );
        assert!(timing.missing_fraction() < 0.01, "{sequence}: {timing:?}");
        // First row of V1_01: 1403715273262142976 ns, w_x = -0.0020943951023931952 rad/s.
        if sequence == "V1_01_easy_head" {
            assert!((record.stamps()[0] - 1_403_715_273.262_143).abs() < 1e-6);
            assert_eq!(record.axis(Axis::GyrX)[0], -0.002_094_395_102_393_195_2);
        }
        let analysis = analyze(&record, &AnalysisConfig::default()).unwrap();
        for axis in &analysis.axes {
            assert!(
                axis.adev.points.len() >= 10,
                "{sequence} {}",
                axis.axis.name()
            );
            assert!(axis.noise.white_noise > 0.0 && axis.noise.white_noise.is_finite());
        }
        assert!(kalibr_yaml(&analysis, "/imu0").contains("update_rate:                 200.0"));
    }
}
