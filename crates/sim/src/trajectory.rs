//! Smooth 6-DoF trajectories with analytic derivatives.
//!
//! Each coordinate (x, y, z, yaw, pitch, roll) is `offset + rate·t + Σ aᵢ sin(ωᵢ t + φᵢ)`: infinitely
//! differentiable, bounded in position, and every derivative is exact, which is what makes the
//! synthesised IMU exact. The angles orient a platform frame P (x forward, y left, z up):
//! `R_wp = Rz(yaw)·Ry(pitch)·Rx(roll)`; the IMU (body) frame is mounted on it, `R_wb = R_wp·R_pb`.
//! EuRoC's VI-Sensor is mounted with its IMU x axis up and z forward (its cameras look along the
//! IMU's z), which [`euroc_mounting`] reproduces.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

use crate::rng::{Stream, rng};

/// Length of one lap of [`Trajectory::indoor_loop`], seconds.
pub const LOOP_PERIOD: f64 = 20.0;

/// Radius of the circle [`Trajectory::indoor_loop`] goes round, metres.
const LOOP_RADIUS: f64 = 2.1;

/// One sinusoid `amplitude · sin(frequency · t + phase)`; frequency in rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Harmonic {
    /// Amplitude (metres or radians).
    pub amplitude: f64,
    /// Angular frequency, rad/s.
    pub frequency: f64,
    /// Phase, radians.
    pub phase: f64,
}

/// A scalar function of time `offset + rate·t + Σ harmonics`.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Channel {
    /// Constant term.
    pub offset: f64,
    /// Linear term (e.g. a steady yaw rate), per second.
    pub rate: f64,
    /// Sinusoidal terms.
    pub harmonics: Vec<Harmonic>,
}

impl Channel {
    /// A constant.
    pub fn constant(offset: f64) -> Self {
        Channel {
            offset,
            ..Default::default()
        }
    }

    /// Value and first three derivatives at `t`.
    pub fn eval(&self, t: f64) -> [f64; 4] {
        let mut out = [self.offset + self.rate * t, self.rate, 0.0, 0.0];
        for h in &self.harmonics {
            let (s, c) = (h.frequency * t + h.phase).sin_cos();
            let (a, w) = (h.amplitude, h.frequency);
            out[0] += a * s;
            out[1] += a * w * c;
            out[2] -= a * w * w * s;
            out[3] -= a * w * w * w * c;
        }
        out
    }
}

/// The kinematic state of the body at one instant, with exact derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Time, seconds from the start of the trajectory.
    pub t: f64,
    /// Position of the body in the world, metres.
    pub position: Vector3<f64>,
    /// Velocity in the world, m/s.
    pub velocity: Vector3<f64>,
    /// Acceleration in the world (without gravity), m/s².
    pub acceleration: Vector3<f64>,
    /// Jerk in the world, m/s³.
    pub jerk: Vector3<f64>,
    /// Orientation `R_wb`.
    pub rotation: UnitQuaternion<f64>,
    /// Angular velocity in the body frame, rad/s (`Ṙ_wb = R_wb [ω]×`).
    pub angular_velocity: Vector3<f64>,
    /// Angular acceleration in the body frame, rad/s².
    pub angular_acceleration: Vector3<f64>,
}

impl State {
    /// The body pose `T_wb`.
    pub fn t_wb(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.position), self.rotation)
    }
}

/// A trajectory of the body frame through the world.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Trajectory {
    /// x, y, z of the body in the world, metres.
    pub position: [Channel; 3],
    /// Rotation about world z, radians.
    pub yaw: Channel,
    /// Rotation about the intermediate y axis (positive = nose down), radians.
    pub pitch: Channel,
    /// Rotation about the platform's x, radians.
    pub roll: Channel,
    /// Orientation of the IMU on the platform, `R_pb`.
    pub mounting: UnitQuaternion<f64>,
}

/// EuRoC's IMU on a level platform: IMU x up, y right, z forward (so that cam0, whose optical
/// axis is the IMU's z, looks forward).
pub fn euroc_mounting() -> UnitQuaternion<f64> {
    let r = nalgebra::Matrix3::new(0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0);
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r))
}

/// A random harmonic: amplitude and frequency scaled by `1 ± jitter`, random phase.
fn harmonic(rng: &mut impl Rng, amplitude: f64, frequency: f64, jitter: f64) -> Harmonic {
    Harmonic {
        amplitude: amplitude * rng.random_range(1.0 - jitter..1.0 + jitter),
        frequency: frequency * rng.random_range(1.0 - jitter..1.0 + jitter),
        phase: rng.random_range(0.0..std::f64::consts::TAU),
    }
}

fn channel(rng: &mut impl Rng, offset: f64, rate: f64, terms: &[(f64, f64)]) -> Channel {
    Channel {
        offset,
        rate,
        harmonics: terms
            .iter()
            .map(|&(a, w)| harmonic(rng, a, w, 0.15))
            .collect(),
    }
}

impl Trajectory {
    /// A body at rest at `position` with yaw, pitch and roll `[yaw, pitch, roll]` (radians):
    /// the IMU records of an Allan-variance calibration, or a static start.
    pub fn stationary(
        position: [f64; 3],
        [yaw, pitch, roll]: [f64; 3],
        mounting: UnitQuaternion<f64>,
    ) -> Self {
        Self {
            position: position.map(Channel::constant),
            yaw: Channel::constant(yaw),
            pitch: Channel::constant(pitch),
            roll: Channel::constant(roll),
            mounting,
        }
    }

    /// Like EuRoC's "easy" Vicon-room flights: about 0.5 m/s and 0.5 rad/s, inside the free
    /// space of [`crate::World::indoor_room`] (|x|, |y| ≤ 2.3 m, 0.8 ≤ z ≤ 2.2 m).
    pub fn indoor_easy(seed: u64) -> Self {
        Self::indoor(
            seed,
            1,
            0.25,
            [
                &[(1.6, 0.26), (0.35, 0.61)],
                &[(1.6, 0.21), (0.35, 0.53)],
                &[(0.35, 0.33), (0.1, 0.9)],
                &[(0.45, 0.55), (0.15, 1.3)],
                &[(0.08, 0.7), (0.03, 1.9)],
                &[(0.08, 0.8), (0.03, 2.1)],
            ],
        )
    }

    /// Like EuRoC's "difficult" flights: about 1.5 m/s, fast spins above 2 rad/s, stronger tilt.
    pub fn indoor_difficult(seed: u64) -> Self {
        Self::indoor(
            seed,
            2,
            0.7,
            [
                &[(1.75, 0.7), (0.3, 1.7)],
                &[(1.75, 0.62), (0.3, 1.5)],
                &[(0.4, 0.9), (0.12, 2.3)],
                &[(1.2, 1.3), (0.2, 2.9)],
                &[(0.2, 1.3), (0.06, 3.1)],
                &[(0.2, 1.5), (0.06, 3.3)],
            ],
        )
    }

    /// A flight around the middle of the room at 1.5 m height: the sinusoids `(amplitude,
    /// rad/s)` of x, y, z, yaw, pitch and roll (jittered, random phases from the world stream
    /// `stream` of `seed`), and a steady yaw rate.
    fn indoor(seed: u64, stream: u64, yaw_rate: f64, terms: [&[(f64, f64)]; 6]) -> Self {
        let mut r = rng(seed, Stream::World, stream);
        let (offsets, rates) = (
            [0.0, 0.0, 1.5, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, yaw_rate, 0.0, 0.0],
        );
        // `from_fn` walks forward, so the random draws follow x, y, z, yaw, pitch, roll.
        let [x, y, z, yaw, pitch, roll] =
            std::array::from_fn(|i| channel(&mut r, offsets[i], rates[i], terms[i]));
        Trajectory {
            position: [x, y, z],
            yaw,
            pitch,
            roll,
            mounting: euroc_mounting(),
        }
    }

    /// An outdoor flight for [`crate::World::outdoor`]: a wobbly loop of radius about 18 m at
    /// 3-6 m height, about 4 m/s, looking outwards at the facades and slightly down.
    pub fn outdoor_loop(seed: u64) -> Self {
        let mut r = rng(seed, Stream::World, 3);
        let w = 0.22 * r.random_range(0.9..1.1);
        let phase = r.random_range(0.0..std::f64::consts::TAU);
        let circle = |shift: f64| Harmonic {
            amplitude: 18.0,
            frequency: w,
            phase: phase + shift,
        };
        let mut x = channel(&mut r, 0.0, 0.0, &[(1.5, 0.7)]);
        x.harmonics.push(circle(std::f64::consts::FRAC_PI_2));
        let mut y = channel(&mut r, 0.0, 0.0, &[(1.5, 0.6)]);
        y.harmonics.push(circle(0.0));
        // Heading = angle of the position on the circle (outwards) + 0.5 rad towards the motion.
        let yaw = Channel {
            offset: phase + std::f64::consts::FRAC_PI_2 + 0.5,
            rate: w,
            harmonics: vec![harmonic(&mut r, 0.2, 0.8, 0.15)],
        };
        Trajectory {
            position: [x, y, channel(&mut r, 4.5, 0.0, &[(1.2, 0.4)])],
            yaw,
            pitch: channel(&mut r, 0.15, 0.0, &[(0.05, 0.9)]),
            roll: channel(&mut r, 0.0, 0.0, &[(0.06, 1.1)]),
            mounting: euroc_mounting(),
        }
    }

    /// Two or more laps of one circuit of [`crate::World::indoor_room`], [`LOOP_PERIOD`] seconds
    /// each, for loop closing: a wavy circle of radius about 1.9 m at about 0.6 m/s, the camera
    /// looking outwards at the walls with heading, height and tilt swinging along the lap. Every
    /// term of the circuit repeats with the lap, so each lap revisits the places and viewing
    /// directions of the first; a small wobble at unrelated frequencies (about 2 cm, 0.6°) keeps
    /// the laps from being bit-identical copies. `tilt` (radians, positive nose down) tilts the
    /// camera towards the floor: a narrow camera facing the plain panel of the +y wall from 2 m
    /// sees nothing else unless it also sees some floor.
    pub fn indoor_loop(seed: u64, tilt: f64) -> Self {
        let mut r = rng(seed, Stream::World, 4);
        let w = std::f64::consts::TAU / LOOP_PERIOD;
        let phase = r.random_range(0.0..std::f64::consts::TAU);
        // Terms `(amplitude, k)` going `k` times round per lap (amplitudes jittered, random
        // phases), and a wobble of amplitude `wobble` that does not repeat with the lap.
        let channel_of = |r: &mut rand_chacha::ChaCha8Rng,
                          offset: f64,
                          rate: f64,
                          laps: &[(f64, f64)],
                          wobble: f64| {
            let mut harmonics: Vec<Harmonic> = laps
                .iter()
                .map(|&(amplitude, k)| Harmonic {
                    amplitude: amplitude * r.random_range(0.85..1.15),
                    frequency: k * w,
                    phase: r.random_range(0.0..std::f64::consts::TAU),
                })
                .collect();
            harmonics.push(harmonic(r, wobble, 0.93, 0.15));
            Channel {
                offset,
                rate,
                harmonics,
            }
        };
        let circle = |shift: f64| Harmonic {
            amplitude: LOOP_RADIUS,
            frequency: w,
            phase: phase + shift,
        };
        let mut x = channel_of(&mut r, 0.0, 0.0, &[(0.15, 3.0)], 0.012);
        x.harmonics.push(circle(std::f64::consts::FRAC_PI_2));
        let mut y = channel_of(&mut r, 0.0, 0.0, &[(0.15, 3.0)], 0.012);
        y.harmonics.push(circle(0.0));
        // Heading = angle of the position on the circle (outwards), swinging along the lap.
        let yaw = channel_of(&mut r, phase, w, &[(0.4, 2.0), (0.15, 5.0)], 0.006);
        Trajectory {
            position: [x, y, channel_of(&mut r, 1.5, 0.0, &[(0.3, 2.0)], 0.01)],
            yaw,
            pitch: channel_of(&mut r, tilt, 0.0, &[(0.08, 3.0)], 0.004),
            roll: channel_of(&mut r, 0.0, 0.0, &[(0.05, 2.0)], 0.004),
            mounting: euroc_mounting(),
        }
    }

    /// The state at time `t` (seconds), with exact derivatives.
    pub fn state(&self, t: f64) -> State {
        let p = self.position.each_ref().map(|c| c.eval(t));
        let [y, y1, y2, _] = self.yaw.eval(t);
        let [th, th1, th2, _] = self.pitch.eval(t);
        let [ph, ph1, ph2, _] = self.roll.eval(t);
        let rotation = UnitQuaternion::from_euler_angles(ph, th, y) * self.mounting;
        let r_bp = self.mounting.inverse();
        let (sph, cph) = ph.sin_cos();
        let (sth, cth) = th.sin_cos();
        // Platform rates of ZYX Euler angles and their time derivative, then in the body frame.
        let angular_velocity = r_bp
            * Vector3::new(
                ph1 - sth * y1,
                cph * th1 + sph * cth * y1,
                -sph * th1 + cph * cth * y1,
            );
        let angular_acceleration = r_bp
            * Vector3::new(
                ph2 - cth * th1 * y1 - sth * y2,
                -sph * ph1 * th1 + cph * th2 + cph * ph1 * cth * y1 - sph * sth * th1 * y1
                    + sph * cth * y2,
                -cph * ph1 * th1 - sph * th2 - sph * ph1 * cth * y1 - cph * sth * th1 * y1
                    + cph * cth * y2,
            );
        State {
            t,
            position: Vector3::new(p[0][0], p[1][0], p[2][0]),
            velocity: Vector3::new(p[0][1], p[1][1], p[2][1]),
            acceleration: Vector3::new(p[0][2], p[1][2], p[2][2]),
            jerk: Vector3::new(p[0][3], p[1][3], p[2][3]),
            rotation,
            angular_velocity,
            angular_acceleration,
        }
    }

    /// Mean speed and mean angular rate over `[0, seconds]`, sampled at 100 Hz.
    pub fn mean_rates(&self, seconds: f64) -> (f64, f64) {
        let n = (seconds * 100.0).ceil().max(1.0) as usize;
        let (mut v, mut w) = (0.0, 0.0);
        for i in 0..n {
            let s = self.state(i as f64 * seconds / n as f64);
            v += s.velocity.norm();
            w += s.angular_velocity.norm();
        }
        (v / n as f64, w / n as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    /// `[ω]×`, the cross-product matrix.
    fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
        Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
    }

    fn presets() -> Vec<Trajectory> {
        vec![
            Trajectory::indoor_easy(3),
            Trajectory::indoor_difficult(3),
            Trajectory::outdoor_loop(3),
            Trajectory::indoor_loop(3, 0.3),
        ]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-5;
        for traj in presets() {
            for &t in &[0.0, 1.3, 17.9, 61.0] {
                let s = traj.state(t);
                let (a, b) = (traj.state(t - h), traj.state(t + h));
                let fd = |x: Vector3<f64>, y: Vector3<f64>| (y - x) / (2.0 * h);
                assert!((fd(a.position, b.position) - s.velocity).norm() < 1e-7);
                assert!((fd(a.velocity, b.velocity) - s.acceleration).norm() < 1e-7);
                assert!((fd(a.acceleration, b.acceleration) - s.jerk).norm() < 1e-7);
                assert!(
                    (fd(a.angular_velocity, b.angular_velocity) - s.angular_acceleration).norm()
                        < 1e-7
                );
                // Ṙ = R [ω]×
                let r_dot = (b.rotation.to_rotation_matrix().into_inner()
                    - a.rotation.to_rotation_matrix().into_inner())
                    / (2.0 * h);
                let expected =
                    s.rotation.to_rotation_matrix().into_inner() * skew(&s.angular_velocity);
                assert!(
                    (r_dot - expected).norm() < 1e-7,
                    "{}",
                    (r_dot - expected).norm()
                );
            }
        }
    }

    #[test]
    fn presets_have_euroc_like_rates_and_stay_in_free_space() {
        let (v, w) = Trajectory::indoor_easy(1).mean_rates(120.0);
        assert!(
            (0.35..0.7).contains(&v) && (0.3..0.7).contains(&w),
            "easy {v} {w}"
        );
        let d = Trajectory::indoor_difficult(1);
        let (v, w) = d.mean_rates(120.0);
        assert!(
            (1.1..2.0).contains(&v) && (1.0..2.5).contains(&w),
            "difficult {v} {w}"
        );
        let max_w = (0..12000)
            .map(|i| d.state(i as f64 * 0.01).angular_velocity.norm())
            .fold(0.0, f64::max);
        assert!(max_w > 2.0, "max {max_w}");
        for seed in 0..5 {
            for traj in [
                Trajectory::indoor_easy(seed),
                Trajectory::indoor_difficult(seed),
            ] {
                for i in 0..3000 {
                    let p = traj.state(i as f64 * 0.1).position;
                    assert!(
                        p.x.abs() < 2.5 && p.y.abs() < 2.5 && (0.6..2.4).contains(&p.z),
                        "{p:?}"
                    );
                }
            }
            let o = Trajectory::outdoor_loop(seed);
            for i in 0..3000 {
                let p = o.state(i as f64 * 0.1).position;
                assert!(p.x.hypot(p.y) < 24.0 && p.z > 1.5, "{p:?}");
            }
        }
    }
}
