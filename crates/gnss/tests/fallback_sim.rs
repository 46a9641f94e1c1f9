//! The GPS fallback on slam-sim's outdoor scenario: T_wo aligned while "tracking" (the true
//! antenna positions with 5 cm of VIO noise against the validated fixes), then a 10 s vision
//! outage from a perturbed tracked state, with 5 Hz GPS (1 m horizontal noise, outliers,
//! dropouts) and EuRoC's ADIS16448 IMU.

use nalgebra::Vector3;
use slam_gnss::align::{Aligner, AlignmentConfig, AlignmentPair};
use slam_gnss::eskf::{FallbackFilter, FilterConfig, InitialSigmas};
use slam_gnss::fallback::{GpsFallback, GpsOutcome};
use slam_gnss::{LocalFrame, ValidationConfig, Validator};
use slam_optim::lie::{LieGroup, So3};
use slam_preint::{ImuBias, NavState};
use slam_sim::{Scenario, Simulation};

const OUTAGE_START: f64 = 24.0;
const OUTAGE: f64 = 10.0;

struct Setup {
    sim: Simulation,
    frame: LocalFrame,
    filter: FallbackFilter,
}

/// Alignment before the outage, and the filter started from a perturbed true state.
fn setup(seed: u64) -> Setup {
    let scenario = Scenario::preset("outdoor-gps", 60.0, seed).unwrap();
    let sim = Simulation::new(&scenario).unwrap();
    let g = scenario.gps.clone().unwrap();
    let frame = LocalFrame::new(g.reference).unwrap();

    // Tracking: pairs (VIO antenna position, validated fix) over the 24 s before the outage.
    let mut validator = Validator::with_reference(ValidationConfig::default(), frame);
    let mut aligner = Aligner::new(AlignmentConfig::default());
    for (i, (_, f)) in sim
        .gps
        .iter()
        .enumerate()
        .filter(|(_, (_, f))| f.t < OUTAGE_START)
    {
        let s = scenario.trajectory.state(f.t);
        let vio_noise = Vector3::new(
            (i as f64 * 1.3).sin(),
            (i as f64 * 0.7).cos(),
            (i as f64 * 2.1).sin(),
        ) * 0.05;
        let slam = s.position + s.rotation * g.antenna + vio_noise;
        if let Ok(v) = validator.check(f, None) {
            aligner
                .push(AlignmentPair {
                    t: f.t,
                    slam,
                    enu: v.position.enu,
                    weight: 1.0 / (1.0 + 0.05f64.powi(2)),
                })
                .unwrap();
        }
    }
    let alignment = aligner.estimate().unwrap();
    assert!(alignment.observable, "{alignment:?}");
    // The true T_wo maps the simulator's true antenna ENU onto its world positions: fitted to
    // its data, and equal to the inverse of its configured T_ow (rotation and translation).
    let truth_pairs: Vec<AlignmentPair> = sim
        .gps
        .iter()
        .zip(&sim.gps_truth)
        .map(|((_, f), truth)| {
            let s = scenario.trajectory.state(f.t);
            AlignmentPair {
                t: f.t,
                slam: s.position + s.rotation * g.antenna,
                enu: truth.antenna_enu,
                weight: 1.0,
            }
        })
        .collect();
    let truth = slam_gnss::align::align_6dof_or_7dof(&truth_pairs, false, 10, 0.01).unwrap();
    assert!(truth.rms < 1e-6, "{truth:?}");
    let configured = g.t_ow.inverse();
    assert!(
        (truth.t_wo.to_isometry().translation.vector - configured.translation.vector).norm() < 1e-6
    );
    assert!(
        truth
            .t_wo
            .to_isometry()
            .rotation
            .angle_to(&configured.rotation)
            < 1e-9
    );
    let err = truth.t_wo.minus(&alignment.t_wo);
    assert!(
        err[2].abs() < 3.0 * alignment.rotation_sigma
            && alignment
                .t_wo
                .translation
                .metric_distance(&truth.t_wo.translation)
                < 1.0,
        "alignment error {err}"
    );

    // The last tracked state: truth at the outage start with VIO-sized errors.
    let start = sim.imu.iter().position(|s| s.t >= OUTAGE_START).unwrap();
    let t0 = sim.imu[start].t;
    let truth = scenario.trajectory.state(t0);
    let rotation = So3::from_quaternion(truth.rotation)
        .compose(&So3::exp(&Vector3::new(0.003, -0.003, 0.005)));
    let state = NavState::new(
        rotation,
        truth.position + Vector3::new(0.05, -0.05, 0.03),
        truth.velocity + Vector3::new(0.03, -0.02, 0.01),
    );
    let true_bias = &sim.imu_biases[start];
    let bias = ImuBias::new(
        true_bias.gyro + Vector3::new(2e-4, -2e-4, 3e-4),
        true_bias.accel + Vector3::new(0.02, -0.02, 0.03),
    );
    let config = FilterConfig {
        lever_arm: g.antenna,
        gravity: scenario.imu.gravity,
        ..FilterConfig::new(alignment.t_wo)
    };
    let filter = FallbackFilter::new(
        config,
        t0,
        state,
        bias,
        InitialSigmas::default().covariance(),
    )
    .unwrap();
    Setup { sim, frame, filter }
}

/// Heading error (about world z) of an estimated rotation, rad.
fn heading_error(estimate: &So3, truth: &nalgebra::UnitQuaternion<f64>) -> f64 {
    let e = estimate.matrix() * truth.to_rotation_matrix().matrix().transpose();
    e[(1, 0)].atan2(e[(0, 0)])
}

#[test]
fn ten_second_outage_with_gps_stays_within_a_metre_and_a_half() {
    for seed in [1, 7] {
        let Setup { sim, frame, filter } = setup(seed);
        let t0 = filter.time();
        let mut fallback = GpsFallback::new(
            Validator::with_reference(ValidationConfig::default(), frame),
            filter,
        )
        .unwrap();
        let mut fixes = sim
            .gps
            .iter()
            .zip(&sim.gps_truth)
            .map(|((_, f), truth)| (f, truth))
            .filter(|(f, _)| f.t > t0 && f.t <= t0 + OUTAGE)
            .peekable();
        let (mut sum2, mut n, mut worst_heading, mut outliers_used) = (0.0, 0usize, 0.0f64, 0);
        for s in sim.imu.iter().filter(|s| s.t >= t0 && s.t <= t0 + OUTAGE) {
            while let Some((f, truth)) = fixes.next_if(|(f, _)| f.t <= s.t) {
                if let GpsOutcome::Accepted { .. } = fallback.gps(f).unwrap()
                    && truth.outlier
                {
                    outliers_used += 1;
                }
            }
            fallback.imu(s).unwrap();
            let truth = sim.scenario.trajectory.state(s.t);
            let est = fallback.estimate();
            sum2 += (est.t_wb.translation - truth.position).norm_squared();
            n += 1;
            worst_heading =
                worst_heading.max(heading_error(&est.t_wb.rotation, &truth.rotation).abs());
        }
        let rms = (sum2 / n as f64).sqrt();
        let (accepted, rejected) = fallback.counts();
        println!(
            "seed {seed}: RMS {rms:.3} m, heading {:.3} deg, {accepted} fixes used, {rejected} rejected",
            worst_heading.to_degrees()
        );
        assert!(n > 1900 && accepted > 40, "{n} samples, {accepted} fixes");
        assert!(rms <= 1.5, "position RMS {rms} m");
        assert!(
            worst_heading.to_degrees() <= 2.0,
            "heading {} deg",
            worst_heading.to_degrees()
        );
        assert_eq!(
            outliers_used, 0,
            "a 20 m outlier passed the innovation gate"
        );
        // The reported uncertainty stays bounded with GPS.
        let sigma = fallback
            .estimate()
            .covariance
            .fixed_view::<3, 3>(3, 3)
            .trace()
            .sqrt();
        assert!(sigma < 1.5, "position sigma {sigma}");
    }
}

#[test]
fn without_gps_the_covariance_grows_and_covers_the_error() {
    let Setup { sim, filter, .. } = setup(3);
    let mut filter = filter;
    let t0 = filter.time();
    let mut sigmas = Vec::new();
    let mut next_mark = t0 + 1.0;
    for s in sim.imu.iter().filter(|s| s.t >= t0 && s.t <= t0 + OUTAGE) {
        filter.propagate(s).unwrap();
        if s.t >= next_mark {
            let est = filter.estimate();
            let sigma = est.covariance.fixed_view::<3, 3>(3, 3).trace().sqrt();
            let err = (est.t_wb.translation - sim.scenario.trajectory.state(s.t).position).norm();
            sigmas.push((sigma, err));
            next_mark += 1.0;
        }
    }
    assert!(sigmas.len() >= 9);
    for w in sigmas.windows(2) {
        assert!(w[1].0 > w[0].0, "sigma must grow: {sigmas:?}");
    }
    let (first, last) = (sigmas[0], *sigmas.last().unwrap());
    assert!(last.0 > 5.0 * first.0, "{sigmas:?}");
    // No false confidence: the error stays within 3 sigma of the reported uncertainty.
    for (sigma, err) in &sigmas {
        assert!(
            err <= &(3.0 * sigma),
            "error {err} m with sigma {sigma} m: {sigmas:?}"
        );
    }
}
