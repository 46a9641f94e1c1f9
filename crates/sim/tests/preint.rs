//! The noise-free IMU integrated with slam-preint reproduces the ground-truth relative pose and
//! velocity over 1 s.
//!
//! slam-preint integrates like GTSAM (each reading and the rotation before the step held over
//! `dt`), a first-order scheme: at the sim's 200 Hz the prediction is off by ~1e-3 over 1 s on
//! these trajectories, and the error halves exactly with each doubling of the rate. The test
//! checks that first-order convergence towards the ground truth (a wrong sign, frame or gravity
//! in the sim would leave an error that does not vanish), and that Richardson extrapolation of
//! the predictions at 200, 400, 800 and 1600 Hz (the samples the sim synthesises at those rates,
//! unmodified) lands on the ground truth to 1e-6.

use nalgebra::{UnitQuaternion, Vector3};
use slam_optim::lie::So3;
use slam_preint::{ImuBias, ImuNoise, NavState, Preintegrated, PreintegrationParams};
use slam_sim::imu::{self, ImuConfig};
use slam_sim::{State, Trajectory};

/// The rates the IMU is synthesised at: the sim's default and three doublings.
const RATES: [f64; 4] = [200.0, 400.0, 800.0, 1600.0];

/// A prediction relative to the start state, in the body frame at the start: the rotation
/// `R_0ᵀ R_1`, and `R_0ᵀ p_1`, `R_0ᵀ v_1`.
#[derive(Debug, Clone, Copy)]
struct Relative {
    rotation: UnitQuaternion<f64>,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

fn relative(
    s0: &State,
    rotation: UnitQuaternion<f64>,
    p: Vector3<f64>,
    v: Vector3<f64>,
) -> Relative {
    let r0 = s0.rotation.inverse();
    Relative {
        rotation: r0 * rotation,
        position: r0 * p,
        velocity: r0 * v,
    }
}

/// `[rotation (rad), position (m), velocity (m/s)]` errors of `a` against `b`.
fn errors(a: &Relative, b: &Relative) -> [f64; 3] {
    [
        a.rotation.angle_to(&b.rotation),
        (a.position - b.position).norm(),
        (a.velocity - b.velocity).norm(),
    ]
}

/// Preintegrates the sim's noise-free IMU at `rate` over `[t0, t0 + 1)` (sample k held over
/// `[t_k, t_k + dt)`) and predicts the state at `t0 + 1` from the true state at `t0`.
fn predict(traj: &Trajectory, t0: f64, rate: f64) -> Relative {
    let config = ImuConfig {
        rate_hz: rate,
        ..ImuConfig::ideal()
    };
    let n = rate.round() as usize;
    let dt = 1.0 / rate;
    let times: Vec<f64> = (0..n).map(|k| t0 + k as f64 * dt).collect();
    let samples = imu::synthesize(traj, &config, &times, 1).samples;
    let params = PreintegrationParams::new(ImuNoise::euroc()).with_gravity(config.gravity);
    let mut pim = Preintegrated::new(params, ImuBias::zero());
    for s in &samples {
        pim.integrate_raw(&s.gyro, &s.accel, dt).unwrap();
    }
    assert!((pim.dt() - 1.0).abs() < 1e-12);
    let s0 = traj.state(t0);
    let start = NavState::new(So3::from_quaternion(s0.rotation), s0.position, s0.velocity);
    let end = pim.predict(&start, &ImuBias::zero());
    relative(&s0, *end.rotation.quaternion(), end.position, end.velocity)
}

/// Richardson extrapolation to `dt → 0` of a first-order method's results at step sizes
/// `h, h/2, h/4, …`: each column removes the next power of `h`. The rotation is extrapolated in
/// the tangent space at the finest result.
fn extrapolate(results: &[Relative]) -> Relative {
    let finest = results[results.len() - 1];
    let chart = |r: &Relative| {
        let phi = (finest.rotation.inverse() * r.rotation).scaled_axis();
        [phi, r.position, r.velocity]
    };
    let mut column: Vec<[Vector3<f64>; 3]> = results.iter().map(chart).collect();
    for j in 1..results.len() {
        let factor = 1.0 / ((1u32 << j) - 1) as f64;
        column = column
            .windows(2)
            .map(|w| std::array::from_fn(|i| w[1][i] + (w[1][i] - w[0][i]) * factor))
            .collect();
    }
    let [phi, position, velocity] = column[0];
    Relative {
        rotation: finest.rotation * UnitQuaternion::from_scaled_axis(phi),
        position,
        velocity,
    }
}

#[test]
fn noise_free_imu_preintegrated_reproduces_the_ground_truth_over_one_second() {
    for (name, traj) in [
        ("easy", Trajectory::indoor_easy(9)),
        ("difficult", Trajectory::indoor_difficult(9)),
        ("outdoor", Trajectory::outdoor_loop(9)),
        ("loop", Trajectory::indoor_loop(9, 0.3)),
    ] {
        for t0 in [0.0, 7.35, 41.2] {
            let (s0, s1) = (traj.state(t0), traj.state(t0 + 1.0));
            let truth = relative(&s0, s1.rotation, s1.position, s1.velocity);
            let results: Vec<Relative> = RATES.iter().map(|&r| predict(&traj, t0, r)).collect();
            let raw: Vec<[f64; 3]> = results.iter().map(|r| errors(r, &truth)).collect();
            // At 200 Hz: the first-order discretisation error, small but far above 1e-6.
            assert!(
                raw[0].iter().all(|&e| e < 5e-2),
                "{name} t0 {t0}: {:?}",
                raw[0]
            );
            // It halves with each doubling of the rate: it converges to the ground truth.
            for w in raw.windows(2) {
                for i in 0..3 {
                    let ratio = w[0][i] / w[1][i];
                    assert!(
                        w[0][i] < 1e-9 || (1.9..2.1).contains(&ratio),
                        "{name} t0 {t0} component {i}: {:?} -> {:?}",
                        w[0],
                        w[1]
                    );
                }
            }
            let limit = errors(&extrapolate(&results), &truth);
            assert!(
                limit.iter().all(|&e| e < 1e-6),
                "{name} t0 {t0}: extrapolated {limit:?}, raw {raw:?}"
            );
        }
    }
}
