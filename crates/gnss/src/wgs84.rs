//! The WGS84 ellipsoid and geodetic ↔ ECEF conversion.
//!
//! Geodetic → ECEF is the closed form `((N + h) cos φ cos λ, (N + h) cos φ sin λ,
//! (N (1 − e²) + h) sin φ)`. ECEF → geodetic is the closed-form solution of the quartic (Vermeille
//! 2002, "Direct transformation from geocentric coordinates to geodetic coordinates") in
//! GeographicLib's arrangement (`Geocentric::Reverse`, Karney), which avoids every cancellation:
//! it is exact to round-off at any latitude including the poles, at any altitude including the
//! centre of the Earth, with no iteration. The fixtures of `tools/fixtures/gnss/` check both
//! against GeographicLib.

use nalgebra::Vector3;

use crate::error::{Error, Result, check_finite};
use crate::trig::sin_cos;

/// Semi-major axis `a`, metres.
pub const A: f64 = 6_378_137.0;
/// Flattening `f = 1 / 298.257223563`.
pub const F: f64 = 1.0 / 298.257_223_563;
/// Semi-minor axis `b = a (1 − f)`, metres.
pub const B: f64 = A * (1.0 - F);
/// First eccentricity squared `e² = f (2 − f)`.
pub const E2: f64 = F * (2.0 - F);
/// `(1 − f)² = 1 − e²`.
const E2M: f64 = (1.0 - F) * (1.0 - F);
/// `e⁴`.
const E4: f64 = E2 * E2;

/// A point on or near the WGS84 ellipsoid: latitude and longitude in **radians** (the workspace
/// convention; see [`Geodetic::from_degrees`]) and the height above the ellipsoid in metres.
///
/// The fields are public for cheap batch use; [`Geodetic::new`] checks the ranges. Conversions
/// of unchecked NaN values give NaN.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Geodetic {
    /// Geodetic latitude φ, radians, in [−π/2, π/2].
    pub latitude: f64,
    /// Longitude λ, radians, in [−π, π].
    pub longitude: f64,
    /// Height above the ellipsoid h, metres (not above mean sea level: GGA's altitude plus its
    /// geoid separation).
    pub altitude: f64,
}

impl Geodetic {
    /// A checked point: an error if a value is not finite, the latitude is beyond ±π/2 or the
    /// longitude beyond ±π.
    pub fn new(latitude: f64, longitude: f64, altitude: f64) -> Result<Self> {
        use std::f64::consts::{FRAC_PI_2, PI};
        range("latitude [rad]", latitude, FRAC_PI_2, "[-pi/2, pi/2]")?;
        range("longitude [rad]", longitude, PI, "[-pi, pi]")?;
        check_finite(|| "altitude".into(), altitude)?;
        Ok(Self {
            latitude,
            longitude,
            altitude,
        })
    }

    /// A checked point from degrees (latitude in [−90, 90], longitude in [−180, 180]).
    pub fn from_degrees(latitude: f64, longitude: f64, altitude: f64) -> Result<Self> {
        range("latitude [deg]", latitude, 90.0, "[-90, 90]")?;
        range("longitude [deg]", longitude, 180.0, "[-180, 180]")?;
        Self::new(latitude.to_radians(), longitude.to_radians(), altitude)
    }

    /// Latitude in degrees.
    pub fn latitude_deg(&self) -> f64 {
        self.latitude.to_degrees()
    }

    /// Longitude in degrees.
    pub fn longitude_deg(&self) -> f64 {
        self.longitude.to_degrees()
    }

    /// Earth-centred, earth-fixed coordinates, metres.
    #[inline]
    pub fn to_ecef(&self) -> Vector3<f64> {
        let (sphi, cphi) = sin_cos(self.latitude);
        let (slam, clam) = sin_cos(self.longitude);
        let n = prime_vertical_radius(sphi);
        let r = (n + self.altitude) * cphi;
        Vector3::new(r * clam, r * slam, (E2M * n + self.altitude) * sphi)
    }

    /// The geodetic coordinates of an ECEF point (closed form, see the module docs). On the
    /// polar axis the longitude is 0; at the centre the latitude is ±90° and the height −b.
    pub fn from_ecef(p: &Vector3<f64>) -> Self {
        let (x, y, z) = (p.x, p.y, p.z);
        let r = x.hypot(y);
        let (slam, clam) = if r != 0.0 { (y / r, x / r) } else { (0.0, 1.0) };
        let (sphi, cphi, h) = latitude_and_height(r, z);
        Geodetic {
            latitude: sphi.atan2(cphi),
            longitude: slam.atan2(clam),
            altitude: h,
        }
    }
}

/// `N(φ) = a / √(1 − e² sin²φ)`, the radius of curvature in the prime vertical.
#[inline(always)]
pub(crate) fn prime_vertical_radius(sin_lat: f64) -> f64 {
    A / (1.0 - E2 * sin_lat * sin_lat).sqrt()
}

/// `(sin φ, cos φ, h)` of the point at distance `r` from the axis and height `z` above the
/// equatorial plane: GeographicLib's `Geocentric::IntReverse` for an oblate ellipsoid.
fn latitude_and_height(r: f64, z: f64) -> (f64, f64, f64) {
    // Beyond 2a/ε (12 million light years) the Earth is a point: GeographicLib's guard.
    let max_radius = 2.0 * A / f64::EPSILON;
    let distance = r.hypot(z);
    if distance > max_radius {
        let (r2, z2) = (r / 2.0, z / 2.0);
        let hh = z2.hypot(r2);
        return (z2 / hh, r2 / hh, distance);
    }
    let p = (r / A).powi(2);
    let q = E2M * (z / A).powi(2);
    let rr = (p + q - E4) / 6.0;
    if E4 * q == 0.0 && rr <= 0.0 {
        // In the equatorial plane inside the evolute: the limit of the general formulas,
        // which would give 0/0 there.
        let zz = ((E4 - p) / E2M).sqrt();
        let xx = p.sqrt();
        let hh = zz.hypot(xx);
        let sphi = if z < 0.0 { -zz / hh } else { zz / hh };
        return (sphi, xx / hh, -A * E2M * hh / E2);
    }
    // S = r³ s and T = r t (GeographicLib's names), multiplied out to avoid dividing by r = 0.
    let s = E4 * p * q / 4.0;
    let r2 = rr * rr;
    let r3 = rr * r2;
    let disc = s * (2.0 * r3 + s);
    let mut u = rr;
    if disc >= 0.0 {
        // The sign of the root that maximises |T³| (no cancellation).
        let mut t3 = s + r3;
        t3 += if t3 < 0.0 { -disc.sqrt() } else { disc.sqrt() };
        let t = t3.cbrt();
        u += t + if t != 0.0 { r2 / t } else { 0.0 };
    } else {
        // Three real roots; take the one without cancellation (disc < 0 implies rr < 0).
        let ang = (-disc).sqrt().atan2(-(s + r3));
        u += 2.0 * rr * (ang / 3.0).cos();
    }
    let v = (u * u + E4 * q).sqrt();
    // u + v, rearranged when u < 0 to avoid the cancellation.
    let uv = if u < 0.0 { E4 * q / (v - u) } else { u + v };
    let w = (E2 * (uv - q) / (2.0 * v)).max(0.0);
    let k = uv / ((uv + w * w).sqrt() + w);
    let k2 = k + E2;
    let d = k * r / k2;
    let hh = (z / k).hypot(r / k2);
    let sphi = (z / k) / hh;
    let cphi = (r / k2) / hh;
    let h = (1.0 - E2M / k) * d.hypot(z);
    (sphi, cphi, h)
}

/// An error unless `|value| <= bound`.
fn range(what: &'static str, value: f64, bound: f64, text: &'static str) -> Result<()> {
    if value.abs() <= bound {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            what,
            value,
            range: text,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn constants_are_wgs84() {
        assert!((B - 6_356_752.314_245_179).abs() < 1e-8);
        assert!((E2 - 6.694_379_990_141_316e-3).abs() < 1e-18);
    }

    #[test]
    fn special_points() {
        let eq = Geodetic::new(0.0, 0.0, 0.0).unwrap().to_ecef();
        assert_eq!(eq, Vector3::new(A, 0.0, 0.0));
        let pole = Geodetic::from_degrees(90.0, 37.0, 10.0).unwrap();
        let p = pole.to_ecef();
        assert!((p.z - (B + 10.0)).abs() < 1e-8 && p.xy().norm() < 1e-8);
        let back = Geodetic::from_ecef(&Vector3::new(0.0, 0.0, -(B + 10.0)));
        assert_eq!(back.latitude, -std::f64::consts::FRAC_PI_2);
        assert!((back.altitude - 10.0).abs() < 1e-9);
        // The centre of the Earth: distance b below the pole.
        let c = Geodetic::from_ecef(&Vector3::zeros());
        assert!((c.altitude + B).abs() < 1e-6, "{c:?}");
        // Far out in the equatorial plane and inside the evolute near the centre.
        let g = Geodetic::from_ecef(&Vector3::new(4.0e7, 0.0, 0.0));
        assert!((g.altitude - (4.0e7 - A)).abs() < 1e-7 && g.latitude == 0.0);
        let g = Geodetic::from_ecef(&Vector3::new(1000.0, 0.0, 0.0));
        assert!(g.altitude < -6.3e6 && g.latitude.is_finite());
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(Geodetic::from_degrees(90.000_001, 0.0, 0.0).is_err());
        assert!(Geodetic::from_degrees(-91.0, 0.0, 0.0).is_err());
        assert!(Geodetic::from_degrees(0.0, 180.5, 0.0).is_err());
        assert!(Geodetic::from_degrees(f64::NAN, 0.0, 0.0).is_err());
        assert!(Geodetic::from_degrees(0.0, 0.0, f64::INFINITY).is_err());
        assert!(Geodetic::new(2.0, 0.0, 0.0).is_err());
        let e = Geodetic::from_degrees(95.0, 0.0, 0.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("latitude") && e.contains("95"), "{e}");
        assert!(
            Geodetic::from_ecef(&Vector3::new(f64::NAN, 0.0, 0.0))
                .latitude
                .is_nan()
        );
    }

    proptest! {
        /// Forward then reverse, anywhere on Earth from -500 m to 10 km, errors in metres on the
        /// ground (latitude along the meridian, longitude along the parallel). Each direction is
        /// within about 2 ulp of the ECEF coordinates (≈ 2 nm; checked against 40-digit mpmath
        /// on the worst points): the round trip stays below 5 nm (4.5 nm worst over 200 000
        /// random points), not the 1 nm that would need double-double arithmetic.
        #[test]
        fn round_trip_to_five_nanometres(
            lat in -90.0f64..=90.0, lon in -180.0f64..180.0, h in -500.0f64..10_000.0,
        ) {
            let g = Geodetic::from_degrees(lat, lon, h).unwrap();
            let back = Geodetic::from_ecef(&g.to_ecef());
            let radius = A + h;
            let north = (back.latitude - g.latitude) * radius;
            let east = (back.longitude - g.longitude) * radius * g.latitude.cos();
            let up = back.altitude - g.altitude;
            let err = (north * north + east * east + up * up).sqrt();
            prop_assert!(err < 5e-9, "{lat} {lon} {h}: {err:e} m");
        }
    }
}
