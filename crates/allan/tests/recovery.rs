//! Noise identification on simulated records with known parameters.

use slam_allan::{AnalysisConfig, Axis, NoiseParameters, Sensor, SimulatedImu, analyze, simulate};

fn relative_error(got: f64, truth: f64) -> f64 {
    (got - truth).abs() / truth
}

/// Compares the values read for `sensor` with the model's.
fn check(model: &SimulatedImu, sensor: Sensor, got: NoiseParameters, what: &str) {
    let (n, b, k) = (
        relative_error(got.white_noise, model.white_noise(sensor)),
        relative_error(got.bias_instability, model.bias_instability(sensor)),
        relative_error(got.random_walk, model.random_walk(sensor)),
    );
    eprintln!(
        "{what}: N {:.2} % B {:.2} % K {:.2} %  ({got:?})",
        100.0 * n,
        100.0 * b,
        100.0 * k
    );
    assert!(n < 0.05, "{what}: N off by {:.1} %", 100.0 * n);
    assert!(b < 0.30, "{what}: B off by {:.1} %", 100.0 * b);
    assert!(k < 0.25, "{what}: K off by {:.1} %", 100.0 * k);
}

/// The example's default: two hours of an ADIS16448 at 200 Hz, for several seeds.
#[test]
fn two_hours_of_an_adis16448_give_its_parameters_back() {
    let model = SimulatedImu::adis16448();
    for seed in [1, 2, 3] {
        let record = simulate(&model, 7200.0, 200.0, seed);
        let analysis = analyze(&record, &AnalysisConfig::default()).unwrap();
        assert_eq!(analysis.samples, 1_440_000);
        assert!((analysis.rate - 200.0).abs() < 1e-6);
        check(
            &model,
            Sensor::Gyroscope,
            analysis.sensor(Sensor::Gyroscope),
            &format!("seed {seed} gyroscope"),
        );
        check(
            &model,
            Sensor::Accelerometer,
            analysis.sensor(Sensor::Accelerometer),
            &format!("seed {seed} accelerometer"),
        );
        for axis in Axis::ALL {
            let a = analysis.axis(axis).unwrap();
            check(
                &model,
                axis.sensor(),
                a.noise,
                &format!("seed {seed} {}", axis.name()),
            );
        }
    }
}
