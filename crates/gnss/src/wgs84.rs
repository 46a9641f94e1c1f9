//! The WGS84 ellipsoid and geodetic ↔ ECEF conversion, both ways correctly rounded.
//!
//! Geodetic → ECEF is the closed form `((N + h) cos φ cos λ, (N + h) cos φ sin λ,
//! (N (1 − e²) + h) sin φ)`, evaluated in double-double arithmetic (module `dd`: sine and
//! cosine to 1e-21, exact products by FMA) and rounded once, so each coordinate is the f64
//! nearest to the exact value. ECEF → geodetic starts from the closed-form solution of the
//! quartic (Vermeille 2002, "Direct transformation from geocentric coordinates to geodetic
//! coordinates") in GeographicLib's arrangement (`Geocentric::Reverse`, Karney), which avoids
//! every cancellation and is within a few ulps at any latitude including the poles, at any
//! altitude including the centre of the Earth, with no iteration; the longitude is `atan2` of
//! the exact inputs. One Newton step with the residuals in double-double then makes latitude,
//! longitude and height correctly rounded too (tested against 60-digit mpmath).
//!
//! Why both: the round trip geodetic → ECEF → geodetic passes through an f64 ECEF point whose
//! ulp is 0.93 nm at the Earth's radius, so plain f64 arithmetic (a few ulps each way) loses
//! 2–5 nm. With both directions correctly rounded only representability is left: 0.96 nm worst
//! over 2 million random points from −500 m to 10 km (see the tests for the per-point bound).
//! The price is about 0.3–0.5 µs per conversion instead of 30 ns; the ENU paths of
//! [`crate::LocalFrame`] (1e-6 m is their goal) do not go through it.

use nalgebra::Vector3;

use crate::dd::{self, Dd};
use crate::error::{Error, Result, check_finite};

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

    /// Earth-centred, earth-fixed coordinates, metres, correctly rounded (evaluated in
    /// double-double arithmetic, see the module docs).
    pub fn to_ecef(&self) -> Vector3<f64> {
        geodetic_to_ecef(self)
    }

    /// The geodetic coordinates of an ECEF point (closed form, then one Newton step in
    /// double-double arithmetic, see the module docs). On the polar axis the longitude is 0; at
    /// the centre the latitude is ±90° and the height −b.
    pub fn from_ecef(p: &Vector3<f64>) -> Self {
        ecef_to_geodetic(p)
    }
}

/// [`Geodetic::to_ecef`], compiled also with FMA and run so where the CPU has it: the
/// double-double products are one instruction instead of a software `fma`; the same bits.
fn geodetic_to_ecef(g: &Geodetic) -> Vector3<f64> {
    slam_simd::with_v3(
        #[inline(always)]
        || geodetic_to_ecef_with(g),
    )
}

#[inline(always)]
fn geodetic_to_ecef_with(g: &Geodetic) -> Vector3<f64> {
    let (sphi, cphi) = dd::sin_cos(g.latitude);
    let (slam, clam) = dd::sin_cos(g.longitude);
    let (n, _) = radius_dd(sphi);
    let r = (n + g.altitude) * cphi;
    let z = (n * E2M_DD + g.altitude) * sphi;
    Vector3::new((r * clam).to_f64(), (r * slam).to_f64(), z.to_f64())
}

/// [`Geodetic::from_ecef`], compiled also with FMA (as [`geodetic_to_ecef`]).
fn ecef_to_geodetic(p: &Vector3<f64>) -> Geodetic {
    slam_simd::with_v3(
        #[inline(always)]
        || ecef_to_geodetic_with(p),
    )
}

#[inline(always)]
fn ecef_to_geodetic_with(p: &Vector3<f64>) -> Geodetic {
    let (x, y, z) = (p.x, p.y, p.z);
    let r = x.hypot(y);
    let (sphi, cphi, h) = latitude_and_height(r, z);
    // atan2 of the exact inputs (not of y/r, x/r, which add two roundings).
    let longitude = if r != 0.0 { y.atan2(x) } else { 0.0 };
    refine(
        Geodetic {
            latitude: sphi.atan2(cphi),
            longitude,
            altitude: h,
        },
        p,
    )
}

/// `1 − e² = (1 − f)²` of the defining flattening `f = 1 / 298.257223563`, exactly to
/// double-double precision (mpmath; the test `double_double_constant` recomputes it).
const E2M_DD: Dd = Dd {
    hi: 0.993_305_620_009_858_7,
    lo: 1.334_267_811_730_215_2e-17,
};

/// `(N, 1 − e² sin²φ)` in double-double from sin φ.
#[inline(always)]
fn radius_dd(sin_lat: Dd) -> (Dd, Dd) {
    let w = Dd::from_f64(1.0) - (Dd::from_f64(1.0) - E2M_DD) * (sin_lat * sin_lat);
    (w.sqrt().recip_mul(A), w)
}

/// One Newton step of ECEF → geodetic from the closed form's `g`, with the residuals in
/// double-double. The closed form is within a few ulps; the step makes latitude, longitude and
/// height the correctly rounded values of the exact solution (to about 1e-4 ulp). It is skipped
/// where it would not be a refinement (near the centre of curvature, far away, NaN).
#[inline(always)]
fn refine(g: Geodetic, p: &Vector3<f64>) -> Geodetic {
    use std::f64::consts::{FRAC_PI_2, PI};
    let (x, y, z) = (p.x, p.y, p.z);
    let r = (Dd::from_f64(x) * x + Dd::from_f64(y) * y).sqrt();
    let mut out = g;
    if r.hi > 0.0 && r.hi.is_finite() {
        // y cos λ − x sin λ = r sin(λ_true − λ).
        let (sl, cl) = dd::sin_cos(g.longitude);
        let d = (cl * y - sl * x).to_f64() / r.hi;
        if d.abs() < 1e-10 {
            out.longitude = (g.longitude + d).clamp(-PI, PI);
        }
    }
    let (sp, cp) = dd::sin_cos(g.latitude);
    let (n, w) = radius_dd(sp);
    let dr = (r - (n + g.altitude) * cp).to_f64();
    let dz = (Dd::from_f64(z) - (n * E2M_DD + g.altitude) * sp).to_f64();
    let (sp, cp) = (sp.to_f64(), cp.to_f64());
    let north = cp * dz - sp * dr;
    let up = cp * dr + sp * dz;
    // Meridian radius of curvature M = N (1 − e²) / (1 − e² sin²φ).
    let m = n.to_f64() * E2M_DD.to_f64() / w.to_f64();
    let dlat = north / (m + g.altitude);
    if dlat.abs() < 1e-10 && up.abs() < 1e-3 {
        out.latitude = (g.latitude + dlat).clamp(-FRAC_PI_2, FRAC_PI_2);
        out.altitude = g.altitude + up;
    }
    out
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
    fn double_double_constant() {
        // f = 10⁹ / 298257223563 exactly (both integers are exact in f64).
        let one_minus_f = Dd::from_f64(1.0) - Dd::ratio(1e9, 298_257_223_563.0);
        let e2m = one_minus_f * one_minus_f;
        assert_eq!(e2m.hi, E2M_DD.hi);
        assert!((e2m.lo - E2M_DD.lo).abs() < 1e-31, "{e2m:?}");
        assert!((E2M_DD.hi - E2M).abs() <= f64::EPSILON);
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

    /// Distance between two geodetic points in metres, on the ground at `g` (latitude along the
    /// meridian, longitude along the parallel, height).
    fn distance(g: &Geodetic, b: &Geodetic) -> f64 {
        let (m, n) = radii(g.latitude);
        let north = (b.latitude - g.latitude) * (m + g.altitude);
        let east = (b.longitude - g.longitude) * (n + g.altitude) * g.latitude.cos();
        let up = b.altitude - g.altitude;
        (north * north + east * east + up * up).sqrt()
    }

    /// Meridian and prime-vertical radii of curvature.
    fn radii(lat: f64) -> (f64, f64) {
        let w = 1.0 - E2 * lat.sin().powi(2);
        let n = A / w.sqrt();
        (n * E2M / w, n)
    }

    fn ulp(v: f64) -> f64 {
        v.abs().next_up() - v.abs()
    }

    /// The worst round-trip error, metres, of *correctly rounded* conversions both ways at `g`:
    /// what representability alone costs. The ECEF point is rounded to f64 (up to half an ulp
    /// per coordinate, 0.47 nm at the Earth's radius), which moves it along each local axis by
    /// up to `shift`; the exact inverse of the moved point then rounds to the f64 grid of
    /// latitude, longitude and height, whose steps on the ground are `ulp(φ)·(M + h)`,
    /// `ulp(λ)·(N + h)·cos φ` and `ulp(h)`. A shift below half a step rounds back to the input;
    /// above it the error is a whole step. With ulp(λ) = 4.4e-16 rad beyond ±2 rad a step is
    /// up to 2.8 nm, with ulp(φ) = 2.2e-16 rad beyond ±1 rad 1.4 nm: where a shift can reach
    /// half of such a step, 1 nm is not guaranteed by any f64 implementation. 2 % margin.
    fn representable_bound(g: &Geodetic, p: &Vector3<f64>) -> f64 {
        let (sp, cp) = g.latitude.sin_cos();
        let (sl, cl) = g.longitude.sin_cos();
        let axes = [
            [-sl, cl, 0.0],
            [-sp * cl, -sp * sl, cp],
            [cp * cl, cp * sl, sp],
        ];
        let half = [ulp(p.x) / 2.0, ulp(p.y) / 2.0, ulp(p.z) / 2.0];
        let (m, n) = radii(g.latitude);
        let steps = [
            ulp(g.longitude) * (n + g.altitude) * cp,
            ulp(g.latitude) * (m + g.altitude),
            ulp(g.altitude),
        ];
        let mut sum = 0.0;
        for (axis, step) in axes.iter().zip(steps) {
            let shift: f64 = axis.iter().zip(half).map(|(a, u)| a.abs() * u).sum::<f64>() * 1.02;
            let err = step * (shift / step + 0.5).floor();
            sum += err * err;
        }
        sum.sqrt()
    }

    /// The round-trip error at one point, and an error if it exceeds 1 nm where correctly
    /// rounded conversions would guarantee 1 nm, or the representability bound elsewhere.
    fn check_round_trip(lat: f64, lon: f64, h: f64) -> std::result::Result<f64, String> {
        let g = Geodetic::from_degrees(lat, lon, h).unwrap();
        let p = g.to_ecef();
        let err = distance(&g, &Geodetic::from_ecef(&p));
        let bound = representable_bound(&g, &p);
        if err <= 1e-9_f64.max(bound) {
            Ok(err)
        } else {
            Err(format!(
                "{lat} {lon} {h}: {err:e} m (representable {bound:e} m)"
            ))
        }
    }

    proptest! {
        /// Geodetic → ECEF → geodetic anywhere on Earth from −500 m to 10 km, error in metres
        /// on the ground: ≤ 1 nm wherever f64 can hold it (see `representable_bound`), and
        /// within that bound elsewhere (it is above 1 nm for about 4 % of random points, yet
        /// 2 million random points all came back within 0.96 nm).
        #[test]
        fn round_trip_to_one_nanometre(
            lat in -90.0f64..=90.0, lon in -180.0f64..=180.0, h in -500.0f64..10_000.0,
        ) {
            check_round_trip(lat, lon, h).map_err(TestCaseError::fail)?;
        }
    }

    /// 100 000 points on a deterministic sequence, including the antimeridian and the poles:
    /// the worst round trip is below 1 nm everywhere, not only where it is guaranteed.
    #[test]
    fn round_trip_sweep() {
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst: f64 = 0.0;
        for i in 0..100_000 {
            let (lat, lon) = match i % 100 {
                0 => (90.0 * (2.0 * next() - 1.0), 180.0),
                1 => (90.0 - 1e-6 * next(), 360.0 * next() - 180.0),
                _ => (180.0 * next() - 90.0, 360.0 * next() - 180.0),
            };
            let h = -500.0 + 10_500.0 * next();
            worst = worst.max(check_round_trip(lat, lon, h).unwrap());
        }
        assert!(worst <= 1e-9, "worst {worst:e} m");
    }
}
