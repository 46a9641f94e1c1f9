//! The record-level API: bad input, serial/parallel agreement, the output files.

use nalgebra::Vector3;
use slam_preint::ImuSample;

use slam_allan::{
    AnalysisConfig, Axis, Error, ImuRecord, Sensor, SimulatedImu, TauSpec, allan_deviation,
    analyze, imu_utils_yaml, kalibr_yaml, simulate,
};

fn short_record() -> ImuRecord {
    simulate(&SimulatedImu::adis16448(), 120.0, 200.0, 11)
}

#[test]
fn nan_samples_name_their_axis_and_index() {
    let good = short_record();
    let mut bad = ImuRecord::new();
    for k in 0..good.len() {
        let mut sample = good.sample(k).unwrap();
        if k == 1234 {
            sample.accel.y = f64::NAN;
        }
        bad.push(&sample).unwrap();
    }
    match analyze(&bad, &AnalysisConfig::default()) {
        Err(Error::NonFinite { axis, index, .. }) => {
            assert_eq!((axis.as_str(), index), ("acc_y", 1234))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn records_with_long_gaps_or_too_few_samples_are_refused() {
    let good = short_record();
    let mut holey = ImuRecord::new();
    for k in 0..good.len() {
        // Drop 5 % of the samples in one hole.
        if !(10_000..11_200).contains(&k) {
            holey.push(&good.sample(k).unwrap()).unwrap();
        }
    }
    let timing = holey.timing().unwrap();
    assert_eq!(timing.gaps.len(), 1);
    assert_eq!(timing.missing_samples(), 1200);
    match analyze(&holey, &AnalysisConfig::default()) {
        Err(Error::NonUniform { first_gap_at, .. }) => {
            assert!((first_gap_at - 9999.0 / 200.0).abs() < 1e-9)
        }
        other => panic!("{other:?}"),
    }
    // Accepted when the caller allows it.
    let lenient = AnalysisConfig {
        max_missing_fraction: 0.1,
        ..Default::default()
    };
    assert!(analyze(&holey, &lenient).is_ok());

    let at_rest = |t: f64| ImuSample::new(t, Vector3::zeros(), Vector3::zeros());
    let mut tiny = ImuRecord::new();
    tiny.push(&at_rest(0.0)).unwrap();
    assert!(matches!(
        analyze(&tiny, &AnalysisConfig::default()),
        Err(Error::TooShort { .. })
    ));
    tiny.push(&at_rest(0.005)).unwrap();
    assert!(matches!(
        analyze(&tiny, &AnalysisConfig::default()),
        Err(Error::TooShort { .. })
    ));
}

#[test]
fn averaging_times_longer_than_the_record_are_omitted() {
    let record = short_record(); // 120 s
    let config = AnalysisConfig {
        taus: TauSpec::Seconds(vec![0.1, 1.0, 10.0, 59.0, 61.0, 1000.0]),
        ..Default::default()
    };
    let analysis = analyze(&record, &config).unwrap();
    for axis in &analysis.axes {
        let taus = axis.adev.taus();
        assert_eq!(taus.len(), 4, "{taus:?}");
        assert!((taus[3] - 59.0).abs() < 1e-9);
    }
}

/// Each τ is summed by one thread in a fixed order, so computing the τ together (on the pool)
/// and one at a time gives the same bits.
#[test]
fn all_taus_at_once_equal_each_tau_alone() {
    let record = simulate(&SimulatedImu::adis16448(), 600.0, 200.0, 3);
    let y = record.axis(Axis::GyrZ);
    let together = allan_deviation(y, 200.0, &TauSpec::PerDecade(10)).unwrap();
    for p in &together.points {
        let alone = allan_deviation(y, 200.0, &TauSpec::Seconds(vec![p.tau])).unwrap();
        assert_eq!(alone.points.len(), 1);
        assert_eq!(
            alone.points[0].adev.to_bits(),
            p.adev.to_bits(),
            "τ {}",
            p.tau
        );
    }
    // And the simulation itself does not depend on the thread count: axes use their own streams.
    let again = simulate(&SimulatedImu::adis16448(), 600.0, 200.0, 3);
    assert_eq!(record, again);
    assert_ne!(record.axis(Axis::GyrX), record.axis(Axis::GyrY));
}

#[derive(serde::Deserialize)]
struct KalibrImu {
    accelerometer_noise_density: f64,
    accelerometer_random_walk: f64,
    gyroscope_noise_density: f64,
    gyroscope_random_walk: f64,
    rostopic: String,
    update_rate: f64,
}

#[test]
fn kalibr_and_imu_utils_files_carry_the_fitted_values() {
    let analysis = analyze(&short_record(), &AnalysisConfig::default()).unwrap();
    let (gyr, acc) = (
        analysis.sensor(Sensor::Gyroscope),
        analysis.sensor(Sensor::Accelerometer),
    );
    let kalibr: KalibrImu =
        serde_saphyr::from_str(&kalibr_yaml(&analysis, "/mavros/imu/data")).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b;
    assert!(close(kalibr.gyroscope_noise_density, gyr.white_noise));
    assert!(close(kalibr.gyroscope_random_walk, gyr.random_walk));
    assert!(close(kalibr.accelerometer_noise_density, acc.white_noise));
    assert!(close(kalibr.accelerometer_random_walk, acc.random_walk));
    assert_eq!(kalibr.rostopic, "/mavros/imu/data");
    assert_eq!(kalibr.update_rate, 200.0);

    let text = imu_utils_yaml(&analysis, "adis16448");
    assert!(text.starts_with("%YAML:1.0\n---\ntype: IMU\nname: adis16448\n"));
    // The avg-axis block is the mean of the three axis blocks.
    let values = |key: &str| -> Vec<f64> {
        text.lines()
            .filter_map(|l| l.trim().strip_prefix(key))
            .map(|v| v.trim().parse::<f64>().unwrap())
            .collect()
    };
    for key in ["gyr_n:", "gyr_w:", "acc_n:", "acc_w:"] {
        let v = values(key);
        assert_eq!(v.len(), 4, "{key}");
        assert!(close(v[0], (v[1] + v[2] + v[3]) / 3.0), "{key} {v:?}");
    }
    assert!(close(values("gyr_n:")[0], gyr.white_noise));
}

#[cfg(feature = "plot")]
#[test]
fn plots_are_written_as_png_and_svg() {
    let analysis = analyze(&short_record(), &AnalysisConfig::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("slam-allan-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (png, svg) = (dir.join("allan.png"), dir.join("allan.svg"));
    slam_allan::write_plot(&analysis, &png).unwrap();
    slam_allan::write_plot(&analysis, &svg).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(
        bytes.len() > 20_000,
        "a plot with curves and text, not a blank image"
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("Gyroscope Allan deviation") && text.contains("acc_z"));
    assert!(text.matches("<polyline").count() >= 6);
    assert!(matches!(
        slam_allan::write_plot(&analysis, dir.join("missing-dir/allan.png")),
        Err(Error::Plot { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(feature = "serde")]
#[test]
fn an_analysis_survives_json() {
    let analysis = analyze(&short_record(), &AnalysisConfig::default()).unwrap();
    let json = serde_json::to_string(&analysis).unwrap();
    let back: slam_allan::ImuAnalysis = serde_json::from_str(&json).unwrap();
    assert_eq!(back, analysis);
}
