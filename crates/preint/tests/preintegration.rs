//! Preintegration without a reference implementation: bias Jacobians against re-integration,
//! composition and stationarity laws, interval integration, and bad input.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use slam_optim::lie::{LieGroup, So3};
use slam_preint::{
    Error, ImuBias, ImuNoise, ImuSample, NavState, Preintegrated, PreintegrationParams,
};

fn params() -> PreintegrationParams {
    PreintegrationParams::new(ImuNoise::euroc())
}

/// 0.5 s of motion sampled at 200 Hz from t = 0 with a phase.
fn stream(phase: f64) -> Vec<ImuSample> {
    (0..101)
        .map(|k| {
            let t = k as f64 * 0.005;
            let u = t + phase;
            ImuSample::new(
                t,
                Vector3::new(1.1 * u.sin(), 0.7 * (1.9 * u).cos(), -0.5 + 0.3 * u),
                Vector3::new(2.0 * (1.3 * u).cos(), -1.0 + u.sin(), 9.6 + (3.0 * u).sin()),
            )
        })
        .collect()
}

fn integrate(samples: &[ImuSample], bias: ImuBias) -> Preintegrated {
    let mut p = Preintegrated::new(params(), bias);
    for w in samples.windows(2) {
        p.integrate(&w[0], w[1].t - w[0].t).unwrap();
    }
    p
}

/// Each bias Jacobian column against central differences of full re-integrations.
#[test]
fn bias_jacobians_match_reintegration() {
    let samples = stream(0.3);
    let b0 = ImuBias::new(
        Vector3::new(0.01, -0.02, 0.005),
        Vector3::new(0.1, -0.05, 0.2),
    );
    let p = integrate(&samples, b0);
    let j = p.bias_jacobians();
    let h = 1e-5;
    for axis in 0..6 {
        let mut plus = b0.to_vector();
        let mut minus = b0.to_vector();
        plus[axis] += h;
        minus[axis] -= h;
        let pp = integrate(&samples, ImuBias::from_vector(&plus));
        let pm = integrate(&samples, ImuBias::from_vector(&minus));
        let base = p.delta_rotation();
        let d_rot =
            (base.minus(&pp.delta_rotation()) - base.minus(&pm.delta_rotation())) / (2.0 * h);
        let d_pos = (pp.delta_position() - pm.delta_position()) / (2.0 * h);
        let d_vel = (pp.delta_velocity() - pm.delta_velocity()) / (2.0 * h);
        let (k, gyro) = (axis % 3, axis < 3);
        let col = |m: &Matrix3<f64>| m.column(k).into_owned();
        let (er, ep, ev) = if gyro {
            (
                col(&j.rotation_gyro),
                col(&j.position_gyro),
                col(&j.velocity_gyro),
            )
        } else {
            (
                Vector3::zeros(),
                col(&j.position_accel),
                col(&j.velocity_accel),
            )
        };
        for (name, got, want) in [("rot", er, d_rot), ("pos", ep, d_pos), ("vel", ev, d_vel)] {
            assert!(
                (got - want).amax() < 1e-6 * (1.0 + want.amax()),
                "bias axis {axis} {name}: {got} vs {want}"
            );
        }
    }
}

/// The first-order correction is close to re-integration for a small bias change, and
/// `update_bias` re-integrates exactly for a large one.
#[test]
fn correction_and_reintegration() {
    let samples = stream(1.0);
    let b0 = ImuBias::zero();
    let mut p = integrate(&samples, b0);
    // The first-order correction's error is second order in the bias change.
    let correction_error = |scale: f64| {
        let b = ImuBias::new(
            Vector3::new(1e-3, -2e-3, 1e-3) * scale,
            Vector3::new(0.01, 0.02, -0.01) * scale,
        );
        let exact = integrate(&samples, b);
        let c = p.corrected(&b);
        [
            c.rotation.minus(&exact.delta_rotation()).norm(),
            (c.position - exact.delta_position()).norm(),
            (c.velocity - exact.delta_velocity()).norm(),
        ]
    };
    let (e1, e10) = (correction_error(1.0), correction_error(0.1));
    for k in 0..3 {
        assert!(e1[k] < 1e-4 && e10[k] < e1[k] / 50.0, "{e1:?} {e10:?}");
    }
    let small = ImuBias::new(
        Vector3::new(1e-3, -2e-3, 1e-3),
        Vector3::new(0.01, 0.02, -0.01),
    );
    // The correction to the linearisation bias is the identity.
    let same = p.corrected(&b0);
    assert_eq!(same.position, p.delta_position());

    assert!(!p.update_bias(small, 0.01, 0.1));
    let large = ImuBias::new(Vector3::new(0.05, 0.0, 0.0), Vector3::zeros());
    assert!(p.update_bias(large, 0.01, 0.1));
    let exact = integrate(&samples, large);
    assert_eq!(p.bias(), &large);
    assert!((p.delta_position() - exact.delta_position()).norm() < 1e-15);
    assert!((p.covariance() - exact.covariance()).amax() < 1e-18);
}

fn vec3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Predicting over [a, c] equals predicting over [a, b] then [b, c] when b is a sample time.
    #[test]
    fn prediction_composes(phase in 0.0..5.0f64, split in 1usize..99, w in vec3(3.0), v in vec3(2.0)) {
        let samples = stream(phase);
        let bias = ImuBias::new(Vector3::new(0.002, 0.001, -0.003), Vector3::new(0.02, -0.01, 0.03));
        let whole = integrate(&samples, bias);
        let first = integrate(&samples[..=split], bias);
        let second = integrate(&samples[split..], bias);
        let s0 = NavState::new(So3::exp(&w), Vector3::new(1.0, 2.0, 3.0), v);
        let direct = whole.predict(&s0, &bias);
        let chained = second.predict(&first.predict(&s0, &bias), &bias);
        prop_assert!(direct.rotation.minus(&chained.rotation).norm() < 1e-12);
        prop_assert!((direct.position - chained.position).norm() < 1e-10);
        prop_assert!((direct.velocity - chained.velocity).norm() < 1e-10);
    }

    /// An IMU at rest reads −g in its own frame (plus its bias): the state stays put whatever
    /// the attitude, and the covariance stays symmetric positive semi-definite.
    #[test]
    fn stationary_imu_stays(w in vec3(3.0), bg in vec3(0.01), ba in vec3(0.1)) {
        let r = So3::exp(&w);
        let bias = ImuBias::new(bg, ba);
        let reading = ImuSample::new(0.0, bg, r.inverse_act(&Vector3::new(0.0, 0.0, 9.81)) + ba);
        let mut p = Preintegrated::new(params(), bias);
        for _ in 0..200 {
            p.integrate(&reading, 0.005).unwrap();
        }
        let s0 = NavState::new(r, Vector3::new(1.0, 2.0, 3.0), Vector3::zeros());
        let s1 = p.predict(&s0, &bias);
        prop_assert!(s1.rotation.minus(&r).norm() < 1e-12);
        prop_assert!((s1.position - s0.position).norm() < 1e-12);
        prop_assert!(s1.velocity.norm() < 1e-12);
        let c = p.covariance();
        prop_assert!((c - c.transpose()).amax() < 1e-20);
        prop_assert!(c.symmetric_eigenvalues().min() > -1e-18);
    }
}

/// Interval integration: pieces at every sample inside, boundary readings interpolated, and the
/// ORB-SLAM3 mean-of-ends rule (a linear reading is integrated exactly).
#[test]
fn integrate_between_interpolates_the_boundaries() {
    // Readings linear in time: gyro zero, accel (c0 + c1 t) along x, so Δv = ∫ a dt exactly.
    let samples: Vec<_> = (0..20)
        .map(|k| {
            let t = 0.01 * k as f64;
            ImuSample::new(t, Vector3::zeros(), Vector3::new(1.0 + 5.0 * t, 0.0, 0.0))
        })
        .collect();
    let mut p = Preintegrated::new(params(), ImuBias::zero());
    let (a, b) = (0.0234, 0.1517);
    p.integrate_between(&samples, a, b).unwrap();
    // Sample times inside (a, b): 0.03 ... 0.15, 13 of them, so 14 pieces.
    assert_eq!(p.len(), 14);
    assert!((p.dt() - (b - a)).abs() < 1e-15);
    let exact = (b - a) + 2.5 * (b * b - a * a);
    assert!((p.delta_velocity().x - exact).abs() < 1e-14);
    // Before the first and after the last sample the readings are held.
    let mut q = Preintegrated::new(params(), ImuBias::zero());
    q.integrate_between(&samples, -0.05, 0.0).unwrap();
    assert!((q.delta_velocity().x - 0.05).abs() < 1e-15);
    assert_eq!(q.len(), 1);
}

#[test]
fn bad_input_is_an_error() {
    let mut p = Preintegrated::new(params(), ImuBias::zero());
    let ok = ImuSample::new(0.0, Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81));
    assert!(matches!(
        p.integrate(&ok, 0.0),
        Err(Error::EmptyInterval { .. })
    ));
    assert!(matches!(
        p.integrate(&ok, -1e-3),
        Err(Error::EmptyInterval { .. })
    ));
    assert!(matches!(
        p.integrate(&ok, f64::NAN),
        Err(Error::NonFinite { .. })
    ));
    let nan = ImuSample::new(0.0, Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    assert!(matches!(
        p.integrate(&nan, 0.005),
        Err(Error::NonFinite { .. })
    ));
    let inf = ImuSample::new(0.0, Vector3::zeros(), Vector3::new(0.0, f64::INFINITY, 0.0));
    assert!(matches!(
        p.integrate(&inf, 0.005),
        Err(Error::NonFinite { .. })
    ));
    assert!(p.is_empty(), "failed steps leave the state unchanged");

    let samples = stream(0.0);
    assert!(matches!(
        p.integrate_between(&samples, 0.2, 0.2),
        Err(Error::EmptyInterval { .. })
    ));
    assert!(matches!(
        p.integrate_between(&samples, 0.3, 0.2),
        Err(Error::EmptyInterval { .. })
    ));
    assert!(matches!(
        p.integrate_between(&[], 0.0, 0.2),
        Err(Error::NoSamples { .. })
    ));
    assert!(matches!(
        p.integrate_between(&samples, f64::NAN, 0.2),
        Err(Error::NonFinite { .. })
    ));
    let mut unordered = samples.clone();
    unordered.swap(10, 11);
    let e = p.integrate_between(&unordered, 0.0, 0.2).unwrap_err();
    assert!(
        matches!(e, Error::NonIncreasingTimestamp { index: 11, .. }),
        "{e}"
    );
    let mut repeated = samples.clone();
    repeated[5].t = repeated[4].t;
    assert!(matches!(
        p.integrate_between(&repeated, 0.0, 0.2),
        Err(Error::NonIncreasingTimestamp { index: 5, .. })
    ));
    let mut bad = samples;
    bad[7].accel.y = f64::NAN;
    let e = p.integrate_between(&bad, 0.0, 0.2).unwrap_err();
    assert!(e.to_string().contains("sample 7"), "{e}");
    assert!(p.is_empty());
}
