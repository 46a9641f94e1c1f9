//! IMU synthesis from the trajectory's exact derivatives, with Kalibr's noise model.
//!
//! The ideal measurements are the angular rate `ω_b` and the specific force
//! `f_b = R_wbᵀ (a_w − g)` in the IMU (= body) frame. Noise follows Kalibr's discretisation of the
//! continuous densities: white noise `σ_d = σ / √Δt` per sample, bias random walk
//! `b_{k+1} = b_k + σ_b √Δt · N(0, 1)`.

use nalgebra::Vector3;
use rand_distr::{Distribution, StandardNormal};
use slam_preint::{ImuBias, ImuNoise, ImuSample};

use crate::error::{Result, check_positive};
use crate::rng::{Stream, rng};
use crate::trajectory::{State, Trajectory};

/// IMU settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuConfig {
    /// Sample rate, Hz (EuRoC: 200).
    pub rate_hz: f64,
    /// Noise densities.
    pub noise: ImuNoise,
    /// The biases at the start.
    pub initial_bias: ImuBias,
    /// Gravity in the world frame, m/s².
    pub gravity: Vector3<f64>,
}

impl Default for ImuConfig {
    /// 200 Hz, ADIS16448 noise, biases of the size EuRoC's ground truth shows, g = 9.81 down.
    fn default() -> Self {
        ImuConfig {
            rate_hz: 200.0,
            noise: ImuNoise::euroc(),
            initial_bias: ImuBias::new(
                Vector3::new(-0.002, 0.021, 0.076),
                Vector3::new(-0.013, 0.103, 0.093),
            ),
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }
}

impl ImuConfig {
    /// Noise-free and bias-free: the exact kinematics.
    pub fn ideal() -> Self {
        ImuConfig {
            noise: ImuNoise {
                gyro_noise_density: 0.0,
                accel_noise_density: 0.0,
                gyro_random_walk: 0.0,
                accel_random_walk: 0.0,
            },
            initial_bias: ImuBias::zero(),
            ..Self::default()
        }
    }

    /// Checks rates and densities.
    pub fn validate(&self) -> Result<()> {
        check_positive("imu.rate_hz", self.rate_hz)?;
        self.noise
            .validate()
            .map_err(|e| crate::Error::InvalidConfig {
                what: "imu.noise",
                value: e.to_string(),
            })?;
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !(finite(&self.initial_bias.gyro)
            && finite(&self.initial_bias.accel)
            && finite(&self.gravity))
        {
            return Err(crate::Error::InvalidConfig {
                what: "imu biases / gravity",
                value: "non-finite".into(),
            });
        }
        Ok(())
    }
}

/// The IMU record of a simulation: the measurements and, per sample, the true biases that went
/// into it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ImuRecord {
    /// The measurements.
    pub samples: Vec<ImuSample>,
    /// The true biases of each sample.
    pub biases: Vec<ImuBias>,
}

/// The exact angular rate and specific force of a state: `(ω_b, R_wbᵀ (a_w − g))`.
pub fn ideal_measurement(state: &State, gravity: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (
        state.angular_velocity,
        state.rotation.inverse() * (state.acceleration - gravity),
    )
}

/// Synthesises the samples at times `times` (seconds, increasing, spaced `1 / rate_hz`),
/// deterministic in `seed`.
pub fn synthesize(
    trajectory: &Trajectory,
    config: &ImuConfig,
    times: &[f64],
    seed: u64,
) -> ImuRecord {
    let mut rng = rng(seed, Stream::Imu, 0);
    let dt = 1.0 / config.rate_hz;
    let n = &config.noise;
    let (wg, wa) = (
        n.gyro_noise_density / dt.sqrt(),
        n.accel_noise_density / dt.sqrt(),
    );
    let (rg, ra) = (
        n.gyro_random_walk * dt.sqrt(),
        n.accel_random_walk * dt.sqrt(),
    );
    let mut gauss = move || Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng));
    let (mut bg, mut ba) = (config.initial_bias.gyro, config.initial_bias.accel);
    let mut record = ImuRecord {
        samples: Vec::with_capacity(times.len()),
        biases: Vec::with_capacity(times.len()),
    };
    for &t in times {
        let (w, f) = ideal_measurement(&trajectory.state(t), &config.gravity);
        record.samples.push(ImuSample {
            t,
            gyro: w + bg + gauss() * wg,
            accel: f + ba + gauss() * wa,
        });
        record.biases.push(ImuBias::new(bg, ba));
        bg += gauss() * rg;
        ba += gauss() * ra;
    }
    record
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, UnitQuaternion};

    /// Navigation state `(q_wb, v, p)` and its derivative under measured `(ω, f)`.
    type Nav = (Quaternion<f64>, Vector3<f64>, Vector3<f64>);

    fn derivative(x: &Nav, w: &Vector3<f64>, f: &Vector3<f64>, g: &Vector3<f64>) -> Nav {
        let q = UnitQuaternion::new_normalize(x.0);
        let q_dot = x.0 * Quaternion::from_parts(0.0, *w) * 0.5;
        (q_dot, q * f + g, x.1)
    }

    fn axpy(x: &Nav, h: f64, d: &Nav) -> Nav {
        (x.0 + d.0 * h, x.1 + d.1 * h, x.2 + d.2 * h)
    }

    /// Classical RK4 over pairs of sample intervals: the step is `2Δt`, the midpoint stage uses
    /// the middle sample exactly. Fourth-order accurate in the sample spacing.
    fn integrate(samples: &[ImuSample], g: &Vector3<f64>, start: Nav) -> Nav {
        let mut x = start;
        for k in (0..samples.len() - 2).step_by(2) {
            let (a, m, b) = (&samples[k], &samples[k + 1], &samples[k + 2]);
            let h = b.t - a.t;
            let k1 = derivative(&x, &a.gyro, &a.accel, g);
            let k2 = derivative(&axpy(&x, h / 2.0, &k1), &m.gyro, &m.accel, g);
            let k3 = derivative(&axpy(&x, h / 2.0, &k2), &m.gyro, &m.accel, g);
            let k4 = derivative(&axpy(&x, h, &k3), &b.gyro, &b.accel, g);
            let s: Nav = (
                k1.0 + (k2.0 + k3.0) * 2.0 + k4.0,
                k1.1 + (k2.1 + k3.1) * 2.0 + k4.1,
                k1.2 + (k2.2 + k3.2) * 2.0 + k4.2,
            );
            x = axpy(&x, h / 6.0, &s);
            x.0 = x.0.normalize();
        }
        x
    }

    #[test]
    fn noise_free_imu_integrates_to_the_ground_truth_over_one_second() {
        let config = ImuConfig::ideal();
        for traj in [
            Trajectory::indoor_easy(9),
            Trajectory::indoor_difficult(9),
            Trajectory::outdoor_loop(9),
        ] {
            for &t0 in &[0.0, 7.35, 41.2] {
                let times: Vec<f64> = (0..=200).map(|i| t0 + i as f64 / 200.0).collect();
                let samples = synthesize(&traj, &config, &times, 1).samples;
                let (s0, s1) = (traj.state(t0), traj.state(t0 + 1.0));
                let (q, v, p) = integrate(
                    &samples,
                    &config.gravity,
                    (s0.rotation.into_inner(), s0.velocity, s0.position),
                );
                // Relative pose and velocity, in the frame of the first body pose.
                let q = UnitQuaternion::new_normalize(q);
                let rel_rot_err =
                    (s0.rotation.inverse() * q).angle_to(&(s0.rotation.inverse() * s1.rotation));
                let dp = s0.rotation.inverse() * (p - s1.position);
                let dv = s0.rotation.inverse() * (v - s1.velocity);
                assert!(rel_rot_err < 1e-6, "rotation {rel_rot_err}");
                assert!(dp.norm() < 1e-6, "position {}", dp.norm());
                assert!(dv.norm() < 1e-6, "velocity {}", dv.norm());
            }
        }
    }

    #[test]
    fn at_rest_the_accelerometer_reads_minus_gravity_in_the_body_frame() {
        let traj = Trajectory::stationary(
            [1.0, 2.0, 3.0],
            [0.3, 0.2, -0.1],
            UnitQuaternion::identity(),
        );
        let config = ImuConfig::ideal();
        let s = synthesize(&traj, &config, &[0.0, 0.005], 0).samples;
        let r = UnitQuaternion::from_euler_angles(-0.1, 0.2, 0.3);
        assert!((s[0].accel - r.inverse() * Vector3::new(0.0, 0.0, 9.81)).norm() < 1e-12);
        assert!(s[1].gyro.norm() < 1e-15);
    }

    #[test]
    fn noise_statistics_follow_kalibr_discretisation() {
        let still = Trajectory::stationary([0.0; 3], [0.0; 3], crate::trajectory::euroc_mounting());
        let config = ImuConfig::default();
        let n = 40_000;
        let times: Vec<f64> = (0..n).map(|i| i as f64 / 200.0).collect();
        let record = synthesize(&still, &config, &times, 5);
        let (s, biases) = (&record.samples, &record.biases);
        assert_eq!(s.len(), biases.len());
        // White part: measurement minus the true bias and the ideal value.
        let white: Vec<f64> = s
            .iter()
            .zip(biases)
            .map(|(x, b)| x.gyro.x - b.gyro.x)
            .collect();
        let sd = (white.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        let expected = 1.6968e-4 * 200f64.sqrt();
        assert!(
            (sd / expected - 1.0).abs() < 0.03,
            "white {sd} vs {expected}"
        );
        // Random walk: the increments of the accelerometer bias.
        let inc: Vec<f64> = biases
            .windows(2)
            .map(|w| w[1].accel.y - w[0].accel.y)
            .collect();
        let sd = (inc.iter().map(|v| v * v).sum::<f64>() / inc.len() as f64).sqrt();
        let expected = 3.0e-3 / 200f64.sqrt();
        assert!(
            (sd / expected - 1.0).abs() < 0.03,
            "walk {sd} vs {expected}"
        );
        // Deterministic by seed.
        assert_eq!(
            synthesize(&still, &config, &times[..10], 5).samples,
            s[..10].to_vec()
        );
    }
}
