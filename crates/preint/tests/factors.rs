//! The IMU factors: analytic Jacobians against central differences, zero residual at the
//! prediction, and a small graph solved by slam-optim.

use nalgebra::{Vector3, Vector6};
use proptest::prelude::*;
use slam_optim::factor::{analytic_jacobian, numeric_jacobian};
use slam_optim::factors::Prior;
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::{Factor, FactorGraph, Solver, SqrtInformation, Values};
use slam_preint::{
    BiasPrior, BiasRandomWalkFactor, CombinedImuFactor, ImuBias, ImuFactor, ImuNoise, ImuSample,
    InertialStateKeys, NavState, Preintegrated, PreintegrationParams,
};

fn vec3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// A preintegration of 0.3 s of smooth motion at 200 Hz, linearised at `bias_hat`.
fn motion(bias_hat: ImuBias, combined: bool, phase: f64) -> Preintegrated {
    let params = PreintegrationParams::new(ImuNoise::euroc());
    let mut p = if combined {
        Preintegrated::new_combined(params, bias_hat)
    } else {
        Preintegrated::new(params, bias_hat)
    };
    for k in 0..60 {
        let t = k as f64 * 0.005 + phase;
        let s = ImuSample::new(
            t,
            Vector3::new(0.9 * t.sin(), -0.6 * (1.3 * t).cos(), 0.4),
            Vector3::new(1.2 * (0.8 * t).cos(), 0.5, 9.81 + 0.7 * (2.0 * t).sin()),
        );
        p.integrate(&s, 0.005).unwrap();
    }
    p
}

/// The keys of an inertial state inserted into `v`.
fn insert_state(
    v: &mut Values,
    t_wb: Se3,
    velocity: Vector3<f64>,
    bias: ImuBias,
) -> InertialStateKeys {
    InertialStateKeys {
        t_wb: v.insert(t_wb),
        velocity: v.insert(velocity),
        bias: v.insert(bias),
    }
}

/// Values for an IMU factor: the state at i, and the state at j near the prediction with
/// another bias.
fn values(
    p: &Preintegrated,
    xi: Vector6<f64>,
    vi: Vector3<f64>,
    noise_j: Vector6<f64>,
    bias: ImuBias,
) -> (Values, InertialStateKeys, InertialStateKeys) {
    let pose_i = Se3::exp(&xi);
    let pred = p.predict(&NavState::from_pose(&pose_i, vi), &bias);
    let pose_j = pred.pose().plus(&(noise_j * 0.05));
    let vel_j = pred.velocity + noise_j.fixed_rows::<3>(0) * 0.1;
    let bias_j = ImuBias::from_vector(&(bias.to_vector() * 1.3));
    let mut v = Values::new();
    let i = insert_state(&mut v, pose_i, vi, bias);
    let j = insert_state(&mut v, pose_j, vel_j, bias_j);
    (v, i, j)
}

fn assert_jacobians_match(f: &dyn Factor, v: &Values) {
    let an = analytic_jacobian(f, v).unwrap();
    let nu = numeric_jacobian(f, v).unwrap();
    let err = (&an - &nu).amax();
    assert!(err < 1e-5 * (1.0 + nu.amax()), "error {err:e}\n{an}\n{nu}");
}

fn bias_strategy() -> impl Strategy<Value = ImuBias> {
    (vec3(0.02), vec3(0.2)).prop_map(|(g, a)| ImuBias::new(g, a))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Both IMU factors, on the same random states: the plain one, and the combined one (the
    /// preintegration made with the bias-drift covariance) with its extra bias key.
    #[test]
    fn imu_factor_jacobians(
        w in vec3(2.0), t in vec3(3.0), vi in vec3(2.0), nj in vec3(1.0), mj in vec3(1.0),
        hat in bias_strategy(), b in bias_strategy(), phase in 0.0..3.0f64, combined: bool,
    ) {
        let p = motion(hat, combined, phase);
        let xi = Vector6::new(w.x, w.y, w.z, t.x, t.y, t.z);
        let noise_j = Vector6::new(nj.x, nj.y, nj.z, mj.x, mj.y, mj.z);
        let (v, i, j) = values(&p, xi, vi, noise_j, b);
        if combined {
            let f = CombinedImuFactor::new(&i, &j, &p).unwrap();
            assert_jacobians_match(&f, &v);
        } else {
            let f = ImuFactor::new(&i, &j, &p).unwrap();
            assert_jacobians_match(&f, &v);
        }
    }

    #[test]
    fn bias_random_walk_jacobians(a in bias_strategy(), b in bias_strategy(), dt in 0.01..2.0f64) {
        let mut v = Values::new();
        let (ka, kb) = (v.insert(a), v.insert(b));
        let f = BiasRandomWalkFactor::new(ka, kb, &ImuNoise::euroc(), dt).unwrap();
        assert_jacobians_match(&f, &v);
    }

    /// The prior's residual is the whitened difference to its mean, its Jacobian the numeric one.
    #[test]
    fn bias_prior_jacobian_and_residual(a in bias_strategy(), b in bias_strategy(), sigma in 1e-3..1.0f64) {
        let mut v = Values::new();
        let ka = v.insert(a);
        let covariance = nalgebra::Matrix6::identity() * (sigma * sigma);
        let f = BiasPrior::new(ka, &b, &covariance).unwrap();
        assert_jacobians_match(&f, &v);
        let mut r = [0.0; 6];
        f.evaluate(&slam_optim::Vars::new(&v, f.keys()), &mut r, None).unwrap();
        let expected = (a.to_vector() - b.to_vector()) / sigma;
        prop_assert!(r.iter().zip(expected.iter()).all(|(x, e)| (x - e).abs() < 1e-9 * (1.0 + e.abs())));
    }

    /// At the predicted state the residual vanishes (for any bias variable, since the
    /// prediction corrects with the same first-order model).
    #[test]
    fn zero_residual_at_prediction(w in vec3(2.0), vi in vec3(2.0), hat in bias_strategy(), b in bias_strategy()) {
        let p = motion(hat, true, 0.5);
        let pose_i = Se3::exp(&Vector6::new(w.x, w.y, w.z, 1.0, -2.0, 0.5));
        let pred = p.predict(&NavState::from_pose(&pose_i, vi), &b);
        let mut v = Values::new();
        let i = insert_state(&mut v, pose_i, vi, b);
        let j = insert_state(&mut v, pred.pose(), pred.velocity, b);
        let f = CombinedImuFactor::new(&i, &j, &p).unwrap();
        let mut r = [0.0; 15];
        f.evaluate(&slam_optim::Vars::new(&v, f.keys()), &mut r, None).unwrap();
        prop_assert!(r.iter().all(|x| x.abs() < 1e-6), "{r:?}");
    }
}

/// Pose, velocity and bias at i fixed by priors; the IMU factor alone moves the state at j from
/// a wrong start to the prediction.
#[test]
fn graph_recovers_the_predicted_state() {
    let bias = ImuBias::new(
        Vector3::new(0.003, -0.002, 0.001),
        Vector3::new(0.05, 0.02, -0.04),
    );
    let p = motion(bias, false, 0.2);
    let pose_i = Se3::exp(&Vector6::new(0.1, -0.2, 0.3, 1.0, 2.0, 3.0));
    let vel_i = Vector3::new(0.5, -0.3, 0.1);
    let pred = p.predict(&NavState::from_pose(&pose_i, vel_i), &bias);

    let mut g = FactorGraph::new();
    let xi = g.add_variable(pose_i);
    let vi = g.add_variable(vel_i);
    let xj = g.add_variable(
        pred.pose()
            .plus(&Vector6::new(0.05, -0.03, 0.02, 0.3, -0.2, 0.1)),
    );
    let vj = g.add_variable(pred.velocity + Vector3::new(0.2, 0.1, -0.3));
    let bi = g.add_variable(bias);
    let state_i = InertialStateKeys {
        t_wb: xi,
        velocity: vi,
        bias: bi,
    };
    // The bias at j does not enter the factor.
    let state_j = InertialStateKeys {
        t_wb: xj,
        velocity: vj,
        bias: bi,
    };
    let tight6 = SqrtInformation::from_sigmas(&Vector6::repeat(1e-6), "prior").unwrap();
    let tight3 = SqrtInformation::from_sigmas(&Vector3::repeat(1e-6), "prior").unwrap();
    g.add_factor(Prior::new(xi, &pose_i, tight6)).unwrap();
    g.add_factor(Prior::new(vi, &vel_i, tight3)).unwrap();
    g.fix(bi);
    g.add_factor(ImuFactor::new(&state_i, &state_j, &p).unwrap())
        .unwrap();
    let summary = Solver::default().solve(&mut g).unwrap();
    assert!(summary.final_cost < 1e-10, "{summary:?}");
    let got = g.value(xj).unwrap();
    assert!(got.minus(&pred.pose()).norm() < 1e-6);
    assert!((g.value(vj).unwrap() - pred.velocity).norm() < 1e-6);
}

#[test]
fn factors_reject_degenerate_noise() {
    let mut v = Values::new();
    let (a, b) = (v.insert(ImuBias::zero()), v.insert(ImuBias::zero()));
    let still = ImuNoise::new(1e-3, 1e-2, 0.0, 1e-3).unwrap();
    assert!(BiasRandomWalkFactor::new(a, b, &still, 1.0).is_err());
    assert!(BiasRandomWalkFactor::new(a, b, &ImuNoise::euroc(), 0.0).is_err());
    // Nothing integrated: zero covariance, no noise model.
    let empty = Preintegrated::new(
        PreintegrationParams::new(ImuNoise::euroc()),
        ImuBias::zero(),
    );
    let i = insert_state(&mut v, Se3::identity(), Vector3::zeros(), ImuBias::zero());
    let j = insert_state(&mut v, Se3::identity(), Vector3::zeros(), ImuBias::zero());
    assert!(ImuFactor::new(&i, &j, &empty).is_err());
    // A 9×9 preintegration has no 15×15 covariance.
    let plain = motion(ImuBias::zero(), false, 0.0);
    assert!(CombinedImuFactor::new(&i, &j, &plain).is_err());
}
