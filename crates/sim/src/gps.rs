//! GPS fixes from the true trajectory: the antenna's ENU position around a WGS84 reference with
//! white noise, dropouts and outliers, converted to latitude/longitude/height by slam-gnss.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use slam_gnss::{Accuracy, FixStatus, Geodetic, GnssFix, LocalFrame};

use crate::error::{Error, Result, check_at_least, check_positive};
use crate::rng::{Stream, rng};
use crate::trajectory::Trajectory;

/// GPS settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GpsConfig {
    /// Fix rate, Hz (5-10 for a typical receiver).
    pub rate_hz: f64,
    /// Origin of the local ENU frame O (latitude and longitude in radians).
    pub reference: Geodetic,
    /// The simulation's world frame in ENU, `T_ow` (a rotation about up and an offset, since
    /// both frames are gravity aligned).
    pub t_ow: Isometry3<f64>,
    /// Antenna position in the body frame, metres.
    pub antenna: Vector3<f64>,
    /// Standard deviation of the horizontal noise per axis, metres.
    pub sigma_horizontal: f64,
    /// Standard deviation of the vertical noise, metres.
    pub sigma_vertical: f64,
    /// Probability that a fix is missing, independently per fix.
    pub dropout_probability: f64,
    /// Intervals `[start, end)` (seconds) without any fix, e.g. under a bridge.
    pub dropouts: Vec<(f64, f64)>,
    /// Probability that a fix is an outlier (multipath): its error is `outlier_magnitude` metres
    /// in a random horizontal direction, plus the usual noise.
    pub outlier_probability: f64,
    /// Size of an outlier's error, metres.
    pub outlier_magnitude: f64,
}

impl Default for GpsConfig {
    /// 5 Hz, reference at ETH Zurich, 1 m / 2 m noise, 2% dropouts, 1% outliers of 20 m.
    fn default() -> Self {
        GpsConfig {
            rate_hz: 5.0,
            reference: Geodetic {
                latitude: 47.376_887f64.to_radians(),
                longitude: 8.547_657f64.to_radians(),
                altitude: 490.0,
            },
            t_ow: Isometry3::from_parts(
                Translation3::new(120.0, -35.0, 2.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6),
            ),
            antenna: Vector3::new(0.0, 0.0, 0.1),
            sigma_horizontal: 1.0,
            sigma_vertical: 2.0,
            dropout_probability: 0.02,
            dropouts: Vec::new(),
            outlier_probability: 0.01,
            outlier_magnitude: 20.0,
        }
    }
}

impl GpsConfig {
    /// Checks rates, probabilities and intervals.
    pub fn validate(&self) -> Result<()> {
        check_positive("gps.rate_hz", self.rate_hz)?;
        check_at_least("gps.sigma_horizontal", self.sigma_horizontal, 0.0)?;
        check_at_least("gps.sigma_vertical", self.sigma_vertical, 0.0)?;
        check_at_least("gps.outlier_magnitude", self.outlier_magnitude, 0.0)?;
        for (what, p) in [
            ("gps.dropout_probability", self.dropout_probability),
            ("gps.outlier_probability", self.outlier_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::InvalidConfig {
                    what,
                    value: p.to_string(),
                });
            }
        }
        self.local_frame()?;
        for &(a, b) in &self.dropouts {
            if !(a.is_finite() && b.is_finite() && a <= b) {
                return Err(Error::InvalidConfig {
                    what: "gps.dropouts",
                    value: format!("[{a}, {b})"),
                });
            }
        }
        Ok(())
    }

    /// The ENU frame O at the reference; an error if the reference is out of range.
    pub fn local_frame(&self) -> Result<LocalFrame> {
        LocalFrame::new(self.reference).map_err(|e| Error::InvalidConfig {
            what: "gps.reference",
            value: e.to_string(),
        })
    }
}

/// What the simulator knows about one fix beyond what the receiver reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsTruth {
    /// The true antenna position in the ENU frame O, metres.
    pub antenna_enu: Vector3<f64>,
    /// Whether the fix is an outlier.
    pub outlier: bool,
}

/// The true antenna position in O at time `t`: `T_ow · (p_wb + R_wb · antenna)`, transformed as a
/// point (an `Isometry3` times a `Vector3` would apply only the rotation).
pub fn antenna_enu(trajectory: &Trajectory, config: &GpsConfig, t: f64) -> Vector3<f64> {
    let s = trajectory.state(t);
    (config.t_ow * Point3::from(s.position + s.rotation * config.antenna)).coords
}

/// The fixes at times `times` (seconds), without those lost to dropouts, each with its truth;
/// deterministic in `seed`. A fix reports the configured sigmas as its accuracy, outliers
/// included (a receiver does not know it is fooled by multipath).
pub fn synthesize(
    trajectory: &Trajectory,
    config: &GpsConfig,
    times: &[f64],
    seed: u64,
) -> Result<Vec<(GnssFix, GpsTruth)>> {
    let frame = config.local_frame()?;
    let accuracy = Accuracy::Sigmas {
        horizontal: config.sigma_horizontal,
        vertical: config.sigma_vertical,
    };
    let mut rng = rng(seed, Stream::Gps, 0);
    let mut fixes = Vec::new();
    for &t in times {
        // Draw every random number whether or not the fix survives, so that the noise of a fix
        // does not depend on the dropouts before it.
        let lost = rng.random_bool(config.dropout_probability);
        let outlier = rng.random_bool(config.outlier_probability);
        let direction: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let mut gauss = || -> f64 { StandardNormal.sample(&mut rng) };
        let noise = Vector3::new(
            config.sigma_horizontal * gauss(),
            config.sigma_horizontal * gauss(),
            config.sigma_vertical * gauss(),
        );
        if lost || config.dropouts.iter().any(|&(a, b)| t >= a && t < b) {
            continue;
        }
        let true_enu = antenna_enu(trajectory, config, t);
        let mut enu = true_enu + noise;
        if outlier {
            enu += Vector3::new(direction.cos(), direction.sin(), 0.0) * config.outlier_magnitude;
        }
        let fix = GnssFix {
            t,
            position: frame.enu_to_geodetic(&enu),
            accuracy,
            status: FixStatus::Fix,
            satellites: None,
        };
        let truth = GpsTruth {
            antenna_enu: true_enu,
            outlier,
        };
        fixes.push((fix, truth));
    }
    Ok(fixes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixes_have_configured_noise_dropouts_and_outliers() {
        let traj = Trajectory::outdoor_loop(2);
        let config = GpsConfig {
            dropouts: vec![(100.0, 200.0)],
            ..Default::default()
        };
        config.validate().unwrap();
        let frame = config.local_frame().unwrap();
        let times: Vec<f64> = (0..5000).map(|i| i as f64 * 0.2).collect();
        let fixes = synthesize(&traj, &config, &times, 3).unwrap();
        assert!(fixes.iter().all(|(f, _)| !(100.0..200.0).contains(&f.t)));
        let expected = (5000 - 500) as f64 * 0.98;
        assert!(
            (fixes.len() as f64 - expected).abs() < 60.0,
            "{} fixes",
            fixes.len()
        );
        let outliers = fixes.iter().filter(|(_, truth)| truth.outlier).count();
        assert!((20..70).contains(&outliers), "{outliers} outliers");
        // The measured ENU, back from the reported WGS84 position.
        let errors: Vec<(Vector3<f64>, bool)> = fixes
            .iter()
            .map(|(f, truth)| {
                let enu = frame.geodetic_to_enu(&f.position);
                (enu - truth.antenna_enu, truth.outlier)
            })
            .collect();
        let inliers: Vec<_> = errors.iter().filter(|(_, o)| !o).collect();
        let var = |i: usize| {
            inliers.iter().map(|(e, _)| e[i].powi(2)).sum::<f64>() / inliers.len() as f64
        };
        assert!((var(0).sqrt() - 1.0).abs() < 0.05 && (var(2).sqrt() - 2.0).abs() < 0.1);
        for (e, outlier) in &errors {
            if *outlier {
                assert!(e.xy().norm() > 10.0, "{}", e.xy().norm());
            }
        }
        for (f, _) in &fixes {
            assert_eq!(f.status, FixStatus::Fix);
            assert_eq!(
                f.enu_covariance(1.0).map(|c| (c[(0, 0)], c[(2, 2)])),
                Some((1.0, 4.0))
            );
        }
        // The truth is the antenna on the trajectory, in O: the full transform of the point.
        let (first, truth) = &fixes[0];
        let s = traj.state(first.t);
        let antenna_w = Point3::from(s.position + s.rotation * config.antenna);
        assert!(((config.t_ow * antenna_w).coords - truth.antenna_enu).norm() < 1e-12);
    }

    #[test]
    fn the_translation_of_t_ow_shifts_the_truth_by_exactly_itself() {
        let traj = Trajectory::outdoor_loop(4);
        let rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6);
        let offset = Vector3::new(120.0, -35.0, 2.0);
        let rotated = GpsConfig {
            t_ow: Isometry3::from_parts(Translation3::identity(), rotation),
            dropout_probability: 0.0,
            ..Default::default()
        };
        let shifted = GpsConfig {
            t_ow: Isometry3::from_parts(Translation3::from(offset), rotation),
            ..rotated.clone()
        };
        let frame = rotated.local_frame().unwrap();
        let times: Vec<f64> = (0..50).map(|i| i as f64 * 0.2).collect();
        let a = synthesize(&traj, &rotated, &times, 5).unwrap();
        let b = synthesize(&traj, &shifted, &times, 5).unwrap();
        assert_eq!(a.len(), times.len());
        assert_eq!(a.len(), b.len());
        for ((fa, ta), (fb, tb)) in a.iter().zip(&b) {
            assert!((tb.antenna_enu - ta.antenna_enu - offset).norm() < 1e-9);
            // The same noise draws: the measurement moves with the truth (read back through
            // the WGS84 round trip, exact to well below a micrometre).
            let (ea, eb) = (
                frame.geodetic_to_enu(&fa.position),
                frame.geodetic_to_enu(&fb.position),
            );
            assert!(
                (eb - ea - offset).norm() < 1e-6,
                "{}",
                (eb - ea - offset).norm()
            );
            // And the rotation part is applied: the antenna is the rotated body point.
            let s = traj.state(fa.t);
            let expected = rotation * (s.position + s.rotation * rotated.antenna);
            assert!((ta.antenna_enu - expected).norm() < 1e-9);
        }
    }

    #[test]
    fn invalid_settings_are_rejected() {
        let invalid = |config: GpsConfig| config.validate().is_err();
        assert!(invalid(GpsConfig {
            rate_hz: f64::NAN,
            ..Default::default()
        }));
        assert!(invalid(GpsConfig {
            outlier_probability: 1.5,
            ..Default::default()
        }));
        assert!(invalid(GpsConfig {
            dropouts: vec![(3.0, 1.0)],
            ..Default::default()
        }));
        // Latitudes are radians: 47 is out of range.
        assert!(invalid(GpsConfig {
            reference: Geodetic {
                latitude: 47.0,
                longitude: 0.1,
                altitude: 0.0,
            },
            ..Default::default()
        }));
    }
}
