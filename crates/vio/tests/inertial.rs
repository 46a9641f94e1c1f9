//! IMU initialisation on constructed data: slam-sim's trajectories give exact poses and
//! velocities, its IMU synthesis the samples with known biases; the world is turned away from
//! the gravity-aligned frame so that the gravity direction is something to find.

use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_preint::{ImuBias, ImuNoise, PreintegrationParams};
use slam_sim::{ImuConfig, Trajectory, camera::euroc_cam0, trajectory::euroc_mounting};
use slam_vio::inertial::{
    InertialEstimate, InertialInitConfig, InertialKeyFrame, InertialWindow, Refusal, initialise,
};

/// EuRoC-sized biases, as slam-sim's default IMU has them.
fn euroc_bias() -> ImuBias {
    ImuConfig::default().initial_bias
}

/// The IMU without white noise or random walk, biased by `bias`.
fn noise_free(bias: ImuBias) -> ImuConfig {
    ImuConfig {
        initial_bias: bias,
        ..ImuConfig::ideal()
    }
}

/// What a window was made of.
struct Truth {
    r_wg: So3,
    scale: f64,
    velocities: Vec<Vector3<f64>>,
    bias: ImuBias,
}

/// Keyframes every `step` s over `[t0, t0 + span]` of `trajectory`, in a world `W` turned by
/// `r_wg` from the simulation's gravity-aligned one; with `scale`, camera poses (EuRoC's cam0
/// `T_bc`) whose positions are divided by it, as a monocular map would have them.
fn window(
    trajectory: &Trajectory,
    imu: &ImuConfig,
    t0: f64,
    (span, step): (f64, f64),
    scale: Option<f64>,
    seed: u64,
) -> (InertialWindow, Truth) {
    let r_wg = So3::exp(&Vector3::new(0.2, -0.15, 0.7));
    let t_wg = Se3::new(r_wg, Vector3::new(0.5, -1.0, 0.2));
    let times: Vec<f64> = (0..=((span + 0.2) * imu.rate_hz).round() as usize)
        .map(|k| t0 - 0.1 + k as f64 / imu.rate_hz)
        .collect();
    let record = slam_sim::imu::synthesize(trajectory, imu, &times, seed);
    let t_bc = euroc_cam0().t_bc;
    let n = (span / step).round() as usize + 1;
    let (mut keyframes, mut velocities) = (Vec::new(), Vec::new());
    for k in 0..n {
        let t = t0 + step * k as f64;
        let state = trajectory.state(t);
        let t_wb = t_wg.compose(&Se3::from_isometry(&state.t_wb()));
        velocities.push(r_wg.act(&state.velocity));
        keyframes.push(match scale {
            None => InertialKeyFrame::from_body_pose(t, &t_wb),
            Some(s) => {
                let t_wc = t_wb.compose(&t_bc);
                let visual = Se3::new(t_wc.rotation, t_wc.translation / s);
                InertialKeyFrame::from_camera_pose(t, &visual, &t_bc)
            }
        });
    }
    let params = PreintegrationParams::new(ImuNoise::euroc()).with_gravity(imu.gravity);
    let bias = record.biases[record.biases.len() / 2];
    let window =
        InertialWindow::preintegrate(keyframes, &record.samples, params, ImuBias::zero()).unwrap();
    let truth = Truth {
        r_wg,
        scale: scale.unwrap_or(1.0),
        velocities,
        bias,
    };
    (window, truth)
}

/// Angle between the estimated and the true gravity direction, degrees.
fn gravity_error_deg(e: &InertialEstimate, truth: &Truth) -> f64 {
    let z = Vector3::z();
    e.r_wg.act(&z).angle(&truth.r_wg.act(&z)).to_degrees()
}

/// RMS of the velocity errors, m/s.
fn velocity_rms(e: &InertialEstimate, truth: &Truth) -> f64 {
    let sum: f64 = e
        .velocities
        .iter()
        .zip(&truth.velocities)
        .map(|(a, b)| (a - b).norm_squared())
        .sum();
    (sum / truth.velocities.len() as f64).sqrt()
}

fn report(what: &str, e: &InertialEstimate, truth: &Truth) {
    eprintln!(
        "{what}: gravity {:.4}° (σ {:.4}°), scale {:.5} (true {}), v rms {:.2e} m/s, \
         bg err {:.2e}, ba err {:.2e}, passes {}, χ²/dof {:.2}",
        gravity_error_deg(e, truth),
        e.gravity_sigma.to_degrees(),
        e.scale,
        truth.scale,
        velocity_rms(e, truth),
        (e.bias.gyro - truth.bias.gyro).norm(),
        (e.bias.accel - truth.bias.accel).norm(),
        e.passes,
        e.variance_factor
    );
}

#[test]
fn exact_imu_gives_back_gravity_velocities_and_biases_with_the_scale_fixed() {
    let (mut w, truth) = window(
        &Trajectory::indoor_easy(0),
        &noise_free(euroc_bias()),
        1.0,
        (3.0, 0.25),
        None,
        0,
    );
    let e = initialise(&mut w, &InertialInitConfig::stereo()).unwrap();
    report("exact, stereo", &e, &truth);
    assert_eq!(e.scale, 1.0);
    // The accelerometer prior pulls the bias, and with it the tilt, a little towards zero:
    // the error stays inside the posterior σ.
    assert!(gravity_error_deg(&e, &truth) < e.gravity_sigma.to_degrees().min(0.03));
    assert!(velocity_rms(&e, &truth) < 1e-3);
    assert!((e.bias.gyro - truth.bias.gyro).norm() < 1e-5);
    assert!((e.bias.accel - truth.bias.accel).norm() < 0.01);
}

/// Monocular holds the accelerometer bias at zero (ORB-SLAM3's prior), so the IMU has none.
#[test]
fn exact_imu_gives_back_the_scale_of_a_monocular_map() {
    let bias = ImuBias::new(euroc_bias().gyro, Vector3::zeros());
    let (mut w, truth) = window(
        &Trajectory::indoor_easy(3),
        &noise_free(bias),
        2.0,
        (3.0, 0.25),
        Some(2.7),
        0,
    );
    let e = initialise(&mut w, &InertialInitConfig::monocular()).unwrap_or_else(|r| panic!("{r}"));
    report("exact, monocular", &e, &truth);
    assert!((e.scale / truth.scale - 1.0).abs() < 2e-3);
    assert!(gravity_error_deg(&e, &truth) < 0.05);
    assert!(velocity_rms(&e, &truth) < 2e-3);
    assert!((e.bias.gyro - truth.bias.gyro).norm() < 1e-5);
}

#[test]
fn noisy_imu_meets_the_issue_tolerances() {
    for seed in [0, 3, 7] {
        let imu = ImuConfig::default();
        let (mut w, truth) = window(
            &Trajectory::indoor_easy(seed),
            &imu,
            1.0,
            (3.0, 0.25),
            None,
            seed,
        );
        let e = initialise(&mut w, &InertialInitConfig::stereo()).unwrap();
        report(&format!("noisy, seed {seed}"), &e, &truth);
        assert!(gravity_error_deg(&e, &truth) < 0.5);
        assert!((e.bias.gyro - truth.bias.gyro).norm() < 0.1 * truth.bias.gyro.norm() + 1e-4);
        assert!(velocity_rms(&e, &truth) < 0.03);
    }
}

#[test]
fn a_static_window_gives_gravity_and_gyro_bias_and_zero_velocities() {
    let still = Trajectory::stationary([0.5, -0.3, 1.0], [0.4, 0.05, -0.03], euroc_mounting());
    let (mut w, truth) = window(&still, &ImuConfig::default(), 1.0, (3.0, 0.25), None, 1);
    let e = initialise(&mut w, &InertialInitConfig::stereo()).unwrap();
    report("static", &e, &truth);
    assert!(e.at_rest);
    // Without rotation the horizontal accelerometer bias and the tilt are one: the gravity
    // direction is off by about |b_a⊥| / g, which the posterior σ says.
    let ba_world = truth
        .r_wg
        .act(&w.keyframes()[0].rotation().act(&truth.bias.accel));
    let up = truth.r_wg.act(&Vector3::z());
    let ambiguity = (ba_world - up * ba_world.dot(&up)).norm() / 9.81;
    assert!(gravity_error_deg(&e, &truth) < ambiguity.to_degrees() + 0.05);
    assert!(e.gravity_sigma.to_degrees() < 1.0);
    assert!((e.bias.gyro - truth.bias.gyro).norm() < 0.1 * truth.bias.gyro.norm() + 1e-4);
    assert!(velocity_rms(&e, &truth) < 0.01);
}

#[test]
fn short_windows_unexcited_scales_and_bad_input_are_refused() {
    let easy = Trajectory::indoor_easy(0);
    let imu = ImuConfig::default();
    let stereo = InertialInitConfig::stereo();
    let (mut nine, _) = window(&easy, &imu, 1.0, (2.0, 0.25), None, 0);
    assert!(matches!(
        initialise(&mut nine, &stereo),
        Err(Refusal::TooFewKeyFrames { got: 9, min: 10 })
    ));
    let (mut short, _) = window(&easy, &imu, 1.0, (1.5, 0.1), None, 0);
    assert!(matches!(
        initialise(&mut short, &stereo),
        Err(Refusal::TooShort { .. })
    ));
    // At rest a monocular map's scale is unobservable.
    let still = Trajectory::stationary([0.0, 0.0, 1.0], [0.0; 3], euroc_mounting());
    let (mut rest, _) = window(&still, &imu, 1.0, (3.0, 0.25), Some(2.0), 0);
    let refusal = initialise(&mut rest, &InertialInitConfig::monocular()).unwrap_err();
    eprintln!("{refusal}");
    assert!(matches!(
        refusal,
        Refusal::NotExcited { log_scale_sigma: Some(s), .. } if s > 0.02
    ));
    // Inconsistent input: preintegrations that do not match the keyframes, a NaN pose, a NaN
    // IMU reading.
    let (w, _) = window(&easy, &imu, 1.0, (3.0, 0.25), None, 0);
    let mut keyframes = w.keyframes().to_vec();
    let pims = w.preintegrations().to_vec();
    assert!(matches!(
        InertialWindow::new(keyframes[1..].to_vec(), pims.clone()),
        Err(Refusal::InvalidWindow(_))
    ));
    keyframes[3] = InertialKeyFrame::from_body_pose(
        keyframes[3].t(),
        &Se3::from_translation(Vector3::new(f64::NAN, 0.0, 0.0)),
    );
    assert!(matches!(
        InertialWindow::new(keyframes, pims),
        Err(Refusal::InvalidWindow(_))
    ));
    let mut samples: Vec<_> = (0..800)
        .map(|k| {
            slam_preint::ImuSample::new(k as f64 * 0.005, Vector3::zeros(), Vector3::z() * 9.81)
        })
        .collect();
    samples[300].accel.x = f64::NAN;
    let still_keyframes = (0..13)
        .map(|k| InertialKeyFrame::from_body_pose(0.25 * k as f64, &Se3::identity()))
        .collect();
    let params = PreintegrationParams::new(ImuNoise::euroc());
    assert!(matches!(
        InertialWindow::preintegrate(still_keyframes, &samples, params, ImuBias::zero()),
        Err(Refusal::Preintegration(_))
    ));
}
