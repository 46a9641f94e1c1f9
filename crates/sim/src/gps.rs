//! GPS fixes from the true trajectory: ENU position around a WGS84 reference, converted to
//! latitude/longitude/altitude, with white noise, dropouts and outliers.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, Result, check_at_least, check_positive};
use crate::rng::{Stream, rng};
use crate::trajectory::Trajectory;

/// WGS84 semi-major axis, metres.
const A: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared.
const E2: f64 = 6.694_379_990_141_316e-3;

/// A WGS84 position.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Geodetic {
    /// Latitude, degrees.
    pub latitude: f64,
    /// Longitude, degrees.
    pub longitude: f64,
    /// Height above the ellipsoid, metres.
    pub altitude: f64,
}

impl Geodetic {
    /// Earth-centred, earth-fixed coordinates, metres.
    pub fn to_ecef(&self) -> Vector3<f64> {
        let (sl, cl) = self.latitude.to_radians().sin_cos();
        let (so, co) = self.longitude.to_radians().sin_cos();
        let n = A / (1.0 - E2 * sl * sl).sqrt();
        Vector3::new(
            (n + self.altitude) * cl * co,
            (n + self.altitude) * cl * so,
            (n * (1.0 - E2) + self.altitude) * sl,
        )
    }

    /// The geodetic position of ECEF coordinates (Bowring's iteration, sub-millimetre after
    /// three rounds near the surface; five are done).
    pub fn from_ecef(p: &Vector3<f64>) -> Self {
        let lon = p.y.atan2(p.x);
        let r = p.x.hypot(p.y);
        let mut lat = p.z.atan2(r * (1.0 - E2));
        let mut h = 0.0;
        for _ in 0..5 {
            let (s, c) = lat.sin_cos();
            let n = A / (1.0 - E2 * s * s).sqrt();
            h = if c.abs() > 1e-9 {
                r / c - n
            } else {
                p.z.abs() - n * (1.0 - E2)
            };
            lat = p.z.atan2(r * (1.0 - E2 * n / (n + h)));
        }
        Geodetic {
            latitude: lat.to_degrees(),
            longitude: lon.to_degrees(),
            altitude: h,
        }
    }

    /// Rotation whose rows are the east, north and up axes at this position, in ECEF.
    fn enu_axes(&self) -> [Vector3<f64>; 3] {
        let (sl, cl) = self.latitude.to_radians().sin_cos();
        let (so, co) = self.longitude.to_radians().sin_cos();
        [
            Vector3::new(-so, co, 0.0),
            Vector3::new(-sl * co, -sl * so, cl),
            Vector3::new(cl * co, cl * so, sl),
        ]
    }

    /// The geodetic position of a point given in the local ENU frame of `self`.
    pub fn enu_to_geodetic(&self, enu: &Vector3<f64>) -> Geodetic {
        let [e, n, u] = self.enu_axes();
        Geodetic::from_ecef(&(self.to_ecef() + e * enu.x + n * enu.y + u * enu.z))
    }

    /// The ENU coordinates, in the local frame of `self`, of `other`.
    pub fn geodetic_to_enu(&self, other: &Geodetic) -> Vector3<f64> {
        let d = other.to_ecef() - self.to_ecef();
        let [e, n, u] = self.enu_axes();
        Vector3::new(e.dot(&d), n.dot(&d), u.dot(&d))
    }
}

/// GPS settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GpsConfig {
    /// Fix rate, Hz (5-10 for a typical receiver).
    pub rate_hz: f64,
    /// Origin of the local ENU frame O.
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
                latitude: 47.376_887,
                longitude: 8.547_657,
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
        let r = &self.reference;
        if !(r.latitude.abs() <= 90.0 && r.longitude.abs() <= 180.0 && r.altitude.is_finite()) {
            return Err(Error::InvalidConfig {
                what: "gps.reference",
                value: format!("{r:?}"),
            });
        }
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
}

/// One GPS fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// Time, seconds from the start of the trajectory.
    pub t: f64,
    /// The measured position.
    pub position: Geodetic,
    /// The measured position in the ENU frame O.
    pub enu: Vector3<f64>,
    /// The true antenna position in O.
    pub true_enu: Vector3<f64>,
    /// Whether this fix is an outlier.
    pub outlier: bool,
}

/// The true antenna position in O at time `t`: `T_ow · (p_wb + R_wb · antenna)`, transformed as a
/// point (an `Isometry3` times a `Vector3` would apply only the rotation).
pub fn antenna_enu(trajectory: &Trajectory, config: &GpsConfig, t: f64) -> Vector3<f64> {
    let s = trajectory.state(t);
    (config.t_ow * Point3::from(s.position + s.rotation * config.antenna)).coords
}

/// The fixes at times `times` (seconds), without those lost to dropouts; deterministic in `seed`.
pub fn synthesize(
    trajectory: &Trajectory,
    config: &GpsConfig,
    times: &[f64],
    seed: u64,
) -> Vec<GpsFix> {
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
        fixes.push(GpsFix {
            t,
            position: config.reference.enu_to_geodetic(&enu),
            enu,
            true_enu,
            outlier,
        });
    }
    fixes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zurich() -> Geodetic {
        GpsConfig::default().reference
    }

    #[test]
    fn ecef_of_known_points() {
        // On the equator at the prime meridian: (a, 0, 0); at the pole: (0, 0, b).
        let p = Geodetic {
            latitude: 0.0,
            longitude: 0.0,
            altitude: 0.0,
        }
        .to_ecef();
        assert!((p - Vector3::new(A, 0.0, 0.0)).norm() < 1e-9);
        let p = Geodetic {
            latitude: 90.0,
            longitude: 0.0,
            altitude: 10.0,
        }
        .to_ecef();
        assert!((p.z - (6_356_752.314_245 + 10.0)).abs() < 1e-3 && p.x.abs() < 1e-6);
    }

    #[test]
    fn enu_round_trip_is_exact() {
        let r = zurich();
        for enu in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1000.0, -2500.0, 30.0),
            Vector3::new(-5.3, 7.1, -2.0),
            Vector3::new(20_000.0, 15_000.0, 800.0),
        ] {
            let g = r.enu_to_geodetic(&enu);
            let back = r.geodetic_to_enu(&g);
            assert!((back - enu).norm() < 1e-6, "{enu:?} -> {back:?}");
        }
        // Straight up is the ellipsoid normal: only the altitude changes.
        let g = r.enu_to_geodetic(&Vector3::new(0.0, 0.0, 100.0));
        assert!(
            (g.altitude - 590.0).abs() < 1e-6
                && (g.latitude - r.latitude).abs() < 1e-11
                && (g.longitude - r.longitude).abs() < 1e-11
        );
        // 1 km east changes the longitude by about 1 km / (N cos φ).
        let g = r.enu_to_geodetic(&Vector3::new(1000.0, 0.0, 0.0));
        let s = r.latitude.to_radians().sin();
        let n = A / (1.0 - E2 * s * s).sqrt();
        let dlon = (1000.0 / ((n + r.altitude) * r.latitude.to_radians().cos())).to_degrees();
        assert!((g.longitude - r.longitude - dlon).abs() < 1e-8);
    }

    #[test]
    fn fixes_have_configured_noise_dropouts_and_outliers() {
        let traj = Trajectory::outdoor_loop(2);
        let config = GpsConfig {
            dropouts: vec![(100.0, 200.0)],
            ..Default::default()
        };
        config.validate().unwrap();
        let times: Vec<f64> = (0..5000).map(|i| i as f64 * 0.2).collect();
        let fixes = synthesize(&traj, &config, &times, 3);
        assert!(fixes.iter().all(|f| !(100.0..200.0).contains(&f.t)));
        let expected = (5000 - 500) as f64 * 0.98;
        assert!(
            (fixes.len() as f64 - expected).abs() < 60.0,
            "{} fixes",
            fixes.len()
        );
        let outliers = fixes.iter().filter(|f| f.outlier).count();
        assert!((20..70).contains(&outliers), "{outliers} outliers");
        let inliers: Vec<_> = fixes.iter().filter(|f| !f.outlier).collect();
        let var = |i: usize| {
            inliers
                .iter()
                .map(|f| (f.enu[i] - f.true_enu[i]).powi(2))
                .sum::<f64>()
                / inliers.len() as f64
        };
        assert!((var(0).sqrt() - 1.0).abs() < 0.05 && (var(2).sqrt() - 2.0).abs() < 0.1);
        for f in &fixes {
            assert!((config.reference.geodetic_to_enu(&f.position) - f.enu).norm() < 1e-6);
            if f.outlier {
                let h = (f.enu - f.true_enu).xy().norm();
                assert!(h > 10.0, "{h}");
            }
        }
        // The truth is the antenna on the trajectory, in O: the full transform of the point.
        let s = traj.state(fixes[0].t);
        let antenna_w = Point3::from(s.position + s.rotation * config.antenna);
        assert!(((config.t_ow * antenna_w).coords - fixes[0].true_enu).norm() < 1e-12);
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
        let times: Vec<f64> = (0..50).map(|i| i as f64 * 0.2).collect();
        let a = synthesize(&traj, &rotated, &times, 5);
        let b = synthesize(&traj, &shifted, &times, 5);
        assert_eq!(a.len(), times.len());
        assert_eq!(a.len(), b.len());
        for (fa, fb) in a.iter().zip(&b) {
            assert!((fb.true_enu - fa.true_enu - offset).norm() < 1e-9);
            // The same noise draws: the measurement moves with the truth.
            assert!((fb.enu - fa.enu - offset).norm() < 1e-9);
            // And the rotation part is applied: the antenna is the rotated body point.
            let s = traj.state(fa.t);
            let expected = rotation * (s.position + s.rotation * rotated.antenna);
            assert!((fa.true_enu - expected).norm() < 1e-9);
        }
    }

    #[test]
    fn invalid_settings_are_rejected() {
        assert!(
            GpsConfig {
                rate_hz: f64::NAN,
                ..Default::default()
            }
            .validate()
            .is_err()
        );
        assert!(
            GpsConfig {
                outlier_probability: 1.5,
                ..Default::default()
            }
            .validate()
            .is_err()
        );
        assert!(
            GpsConfig {
                dropouts: vec![(3.0, 1.0)],
                ..Default::default()
            }
            .validate()
            .is_err()
        );
    }
}
