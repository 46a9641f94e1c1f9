//! One IMU sample integrated with covariance (and, for slam-preint, bias Jacobians): slam-preint
//! 9×9 and 15×15 against kornia-sensors' `PreintegratedImu` on the same 100-sample stream (the
//! stream of the workspace's `benches/preint.rs`). Batches of 100 samples of the three
//! alternate, so a shared machine's drift hits all alike; the minimum and the median over the
//! batches are reported per sample.

use kornia_algebra::Vec3F64;
use kornia_sensors::imu::{ImuBias, ImuCalib, ImuMeasurement, PreintegratedImu};
use nalgebra::Vector3;
use slam_preint::{ImuNoise, ImuSample, Preintegrated, PreintegrationParams};
use std::hint::black_box;
use std::time::Instant;

const BATCHES: usize = 30_000;

/// Nanoseconds per sample of one batch.
fn time(f: &mut impl FnMut()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_nanos() as f64 / 100.0
}

fn min_and_median(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn main() {
    let ours: Vec<ImuSample> = (0..100)
        .map(|k| {
            let t = k as f64 * 0.005;
            ImuSample::new(
                t,
                Vector3::new(0.9 * t.sin(), -0.6 * (1.3 * t).cos(), 0.4),
                Vector3::new(1.2 * (0.8 * t).cos(), 0.5, 9.81 + 0.7 * (2.0 * t).sin()),
            )
        })
        .collect();
    let theirs: Vec<ImuMeasurement> = ours
        .iter()
        .map(|s| ImuMeasurement {
            timestamp: s.t,
            gyro: Vec3F64::new(s.gyro.x, s.gyro.y, s.gyro.z),
            accel: Vec3F64::new(s.accel.x, s.accel.y, s.accel.z),
        })
        .collect();
    // EuRoC's noise in both parametrisations.
    let params = PreintegrationParams::new(ImuNoise::euroc());
    let (bg, ba) = (Vector3::new(0.001, -0.002, 0.003), Vector3::new(0.05, -0.03, 0.02));
    let bias = slam_preint::ImuBias::new(bg, ba);
    let kbias = ImuBias {
        gyro: Vec3F64::new(bg.x, bg.y, bg.z),
        accel: Vec3F64::new(ba.x, ba.y, ba.z),
    };
    let noise = ImuNoise::euroc();
    let calib = ImuCalib {
        gyro_noise: noise.gyro_noise_density,
        accel_noise: noise.accel_noise_density,
        gyro_bias_noise: noise.gyro_random_walk,
        accel_bias_noise: noise.accel_random_walk,
    };

    let mut nine = || {
        let mut p = Preintegrated::new(params, bias);
        for s in &ours {
            p.integrate(black_box(s), 0.005).unwrap();
        }
        black_box(p);
    };
    let mut fifteen = || {
        let mut p = Preintegrated::new_combined(params, bias);
        for s in &ours {
            p.integrate(black_box(s), 0.005).unwrap();
        }
        black_box(p);
    };
    let mut kornia = || {
        let mut p = PreintegratedImu::new(kbias, calib);
        for s in &theirs {
            p.integrate(black_box(s), 0.005);
        }
        black_box(p);
    };
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..BATCHES {
        a.push(time(&mut nine));
        b.push(time(&mut fifteen));
        c.push(time(&mut kornia));
    }
    let (a, b, c) = (min_and_median(a), min_and_median(b), min_and_median(c));
    println!("ns per sample, minimum / median over {BATCHES} batches of 100:");
    println!("  slam-preint 9x9    {:6.1} / {:6.1}", a.0, a.1);
    println!("  slam-preint 15x15  {:6.1} / {:6.1}", b.0, b.1);
    println!("  kornia-sensors     {:6.1} / {:6.1}", c.0, c.1);
    println!(
        "  kornia / slam-preint 9x9: {:.2} (minimum), {:.2} (median)",
        c.0 / a.0,
        c.1 / a.1
    );
}
