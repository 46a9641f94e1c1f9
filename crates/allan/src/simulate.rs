//! Simulated IMU records at rest with known noise parameters, to test the identification and
//! to benchmark.
//!
//! Each axis is `offset + white + bias`, with
//! - white noise of density N: independent samples of standard deviation `N √rate`;
//! - random walk K: a bias integrating white noise, steps of standard deviation `K / √rate`;
//! - bias instability B: flicker (1/f) noise, synthesised as a bank of first-order Gauss–Markov
//!   processes with time constants three per decade. In IEEE Std 952's two-sided convention
//!   (where white noise of density N has the spectrum N²), a process of variance v and time
//!   constant T has `S(f) = 2vT / (1 + (2πfT)²)`, so a bank with spacing Δ in ln T has
//!   `S(f) = v / (2Δ f)` between its time constants: the bias-instability spectrum
//!   `B² / (2π f)` for `v = Δ B² / π`.
//!
//! Axes use independent ChaCha8 streams derived from the seed and the axis, so a record is the
//! same whatever the thread count.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use slam_preint::ImuNoise;

use crate::record::{Axis, ImuRecord, Sensor};

/// A six-axis IMU at rest as [`simulate`] draws it: slam-preint's [`ImuNoise`] (the white noise
/// densities and bias random walks, in Kalibr units), plus what only the Allan deviation sees,
/// each sensor's bias instability, and the constant reading of each axis.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SimulatedImu {
    /// White noise densities N and bias random walks K of both sensors.
    pub noise: ImuNoise,
    /// Gyroscope bias instability B, rad/s.
    pub gyro_bias_instability: f64,
    /// Accelerometer bias instability B, m/s².
    pub accel_bias_instability: f64,
    /// Constant reading of each axis in [`Axis::ALL`] order (a gyro bias, gravity on the
    /// accelerometer).
    pub offsets: [f64; 6],
}

impl SimulatedImu {
    /// An ADIS16448 as in EuRoC: the noise densities and random walks of EuRoC's
    /// `imu0/sensor.yaml` ([`ImuNoise::euroc`]), the bias instabilities of the ADIS16448 data
    /// sheet (gyro 14.5 °/h, accelerometer 0.25 mg), a small gyro bias and gravity on z.
    pub fn adis16448() -> Self {
        Self {
            noise: ImuNoise::euroc(),
            gyro_bias_instability: 14.5_f64.to_radians() / 3600.0,
            accel_bias_instability: 0.25e-3 * 9.80665,
            offsets: [2e-3, -1e-3, 5e-4, 0.05, -0.03, 9.81],
        }
    }

    /// The white noise density N of `sensor`.
    pub fn white_noise(&self, sensor: Sensor) -> f64 {
        match sensor {
            Sensor::Gyroscope => self.noise.gyro_noise_density,
            Sensor::Accelerometer => self.noise.accel_noise_density,
        }
    }

    /// The bias instability B of `sensor`.
    pub fn bias_instability(&self, sensor: Sensor) -> f64 {
        match sensor {
            Sensor::Gyroscope => self.gyro_bias_instability,
            Sensor::Accelerometer => self.accel_bias_instability,
        }
    }

    /// The random walk K of `sensor`.
    pub fn random_walk(&self, sensor: Sensor) -> f64 {
        match sensor {
            Sensor::Gyroscope => self.noise.gyro_random_walk,
            Sensor::Accelerometer => self.noise.accel_random_walk,
        }
    }
}

/// Shortest and longest time constant (s) of the flicker bank: its floor is flat within a few
/// per cent from about 0.1 s to 1000 s, where the curve minima of IMUs lie.
const FLICKER_TIME_CONSTANTS: (f64, f64) = (0.01, 2000.0);
const FLICKER_PER_DECADE: f64 = 3.0;

/// `seconds` of samples at `rate` Hz from `model`, stamped from 0, reproducible from `seed`.
pub fn simulate(model: &SimulatedImu, seconds: f64, rate: f64, seed: u64) -> ImuRecord {
    let samples = (seconds * rate).max(0.0) as usize;
    let simulate_axis = |axis: &Axis| -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(axis.index() as u64 + 1);
        axis_samples(model, *axis, samples, rate, &mut rng)
    };
    #[cfg(feature = "parallel")]
    let columns: Vec<Vec<f64>> = {
        use rayon::prelude::*;
        Axis::ALL.par_iter().map(simulate_axis).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let columns: Vec<Vec<f64>> = Axis::ALL.iter().map(simulate_axis).collect();
    let stamps = (0..samples).map(|k| k as f64 / rate).collect();
    let mut columns = columns.into_iter();
    let axes = std::array::from_fn(|_| columns.next().unwrap_or_default());
    ImuRecord::from_columns(stamps, axes)
}

fn axis_samples(
    model: &SimulatedImu,
    axis: Axis,
    samples: usize,
    rate: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<f64> {
    let (sensor, offset) = (axis.sensor(), model.offsets[axis.index()]);
    let bias_instability = model.bias_instability(sensor);
    let dt = 1.0 / rate;
    let mut gauss = move || -> f64 { StandardNormal.sample(rng) };
    let white_sigma = model.white_noise(sensor) * rate.sqrt();
    let walk_sigma = model.random_walk(sensor) * dt.sqrt();
    // The flicker bank: (φ, innovation σ, state) per time constant.
    let spacing = std::f64::consts::LN_10 / FLICKER_PER_DECADE;
    let variance = spacing * bias_instability.powi(2) / std::f64::consts::PI;
    let (t_min, t_max) = FLICKER_TIME_CONSTANTS;
    let count = ((t_max / t_min).log10() * FLICKER_PER_DECADE).round() as usize + 1;
    let mut bank: Vec<(f64, f64, f64)> = (0..count)
        .map(|j| {
            let t = t_min * 10f64.powf(j as f64 / FLICKER_PER_DECADE);
            let phi = (-dt / t).exp();
            (phi, (variance * (1.0 - phi * phi)).sqrt(), 0.0)
        })
        .collect();
    if bias_instability > 0.0 {
        for process in &mut bank {
            process.2 = variance.sqrt() * gauss(); // start in the stationary distribution
        }
    } else {
        bank.clear();
    }
    let mut walk = 0.0;
    (0..samples)
        .map(|_| {
            let flicker: f64 = bank
                .iter_mut()
                .map(|(phi, sigma, state)| {
                    *state = *phi * *state + *sigma * gauss();
                    *state
                })
                .sum();
            let y = offset + white_sigma * gauss() + walk + flicker;
            walk += walk_sigma * gauss();
            y
        })
        .collect()
}
