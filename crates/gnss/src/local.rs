//! Local tangent frames at a reference point: ENU (east, north, up; the workspace's frame O) and
//! NED (north, east, down), one point at a time or in batches over slices.
//!
//! Geodetic → ENU is the hot path (every fix, every exported point, the 1e6-point bench). It
//! works in the frame rotated by the reference longitude, so that each point needs the sine
//! and cosine of its latitude and of its longitude difference, computed together by
//! [`crate::trig`], one square root and one division; the reference's terms are precomputed.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::trig::sin_cos;
use crate::wgs84::{E2, Geodetic, prime_vertical_radius};

/// `(1 − e²)`.
const E2M: f64 = 1.0 - E2;

/// The local tangent frame at a reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LocalFrame {
    origin: Geodetic,
    origin_ecef: Vector3<f64>,
    /// Rows: east, north, up in ECEF (`R_enu_ecef`).
    rotation: Matrix3<f64>,
    /// Distance of the origin from the polar axis, metres.
    origin_r: f64,
    sin_lat: f64,
    cos_lat: f64,
}

impl LocalFrame {
    /// The frame at `origin` (checked: see [`Geodetic::new`]).
    pub fn new(origin: Geodetic) -> Result<Self> {
        let origin = Geodetic::new(origin.latitude, origin.longitude, origin.altitude)?;
        let (sl, cl) = sin_cos(origin.latitude);
        let (so, co) = sin_cos(origin.longitude);
        let rotation = Matrix3::new(-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl);
        let n = prime_vertical_radius(sl);
        Ok(Self {
            origin,
            origin_ecef: origin.to_ecef(),
            rotation,
            origin_r: (n + origin.altitude) * cl,
            sin_lat: sl,
            cos_lat: cl,
        })
    }

    /// The reference point.
    pub fn origin(&self) -> &Geodetic {
        &self.origin
    }

    /// The reference point in ECEF.
    pub fn origin_ecef(&self) -> &Vector3<f64> {
        &self.origin_ecef
    }

    /// `R_enu_ecef`: its rows are the east, north and up axes in ECEF.
    pub fn rotation_enu_ecef(&self) -> &Matrix3<f64> {
        &self.rotation
    }

    /// ECEF → ENU.
    pub fn ecef_to_enu(&self, ecef: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * (ecef - self.origin_ecef)
    }

    /// ENU → ECEF.
    pub fn enu_to_ecef(&self, enu: &Vector3<f64>) -> Vector3<f64> {
        self.origin_ecef + self.rotation.tr_mul(enu)
    }

    /// Geodetic → ENU (see the module docs for how).
    #[inline]
    pub fn geodetic_to_enu(&self, g: &Geodetic) -> Vector3<f64> {
        let (sphi, cphi) = sin_cos(g.latitude);
        let (sdl, cdl) = sin_cos(g.longitude - self.origin.longitude);
        let n = prime_vertical_radius(sphi);
        let r = (n + g.altitude) * cphi;
        // ECEF rotated by the reference longitude, minus the reference (which lies at
        // (origin_r, 0, z0) there).
        let t = r * cdl - self.origin_r;
        let east = r * sdl;
        let dz = (E2M * n + g.altitude) * sphi - self.origin_ecef.z;
        Vector3::new(
            east,
            self.cos_lat * dz - self.sin_lat * t,
            self.cos_lat * t + self.sin_lat * dz,
        )
    }

    /// ENU → geodetic.
    pub fn enu_to_geodetic(&self, enu: &Vector3<f64>) -> Geodetic {
        Geodetic::from_ecef(&self.enu_to_ecef(enu))
    }

    /// ECEF → NED.
    pub fn ecef_to_ned(&self, ecef: &Vector3<f64>) -> Vector3<f64> {
        enu_to_ned(&self.ecef_to_enu(ecef))
    }

    /// NED → ECEF.
    pub fn ned_to_ecef(&self, ned: &Vector3<f64>) -> Vector3<f64> {
        self.enu_to_ecef(&enu_to_ned(ned))
    }

    /// Geodetic → NED.
    pub fn geodetic_to_ned(&self, g: &Geodetic) -> Vector3<f64> {
        enu_to_ned(&self.geodetic_to_enu(g))
    }

    /// NED → geodetic.
    pub fn ned_to_geodetic(&self, ned: &Vector3<f64>) -> Geodetic {
        self.enu_to_geodetic(&enu_to_ned(ned))
    }

    /// Geodetic → ENU over a slice, in parallel with the `parallel` feature (same results).
    pub fn geodetic_to_enu_batch(
        &self,
        input: &[Geodetic],
        out: &mut [Vector3<f64>],
    ) -> Result<()> {
        convert_batch(input, out, |g| self.geodetic_to_enu(g))
    }

    /// ENU → geodetic over a slice.
    pub fn enu_to_geodetic_batch(
        &self,
        input: &[Vector3<f64>],
        out: &mut [Geodetic],
    ) -> Result<()> {
        convert_batch(input, out, |p| self.enu_to_geodetic(p))
    }

    /// ECEF → ENU over a slice.
    pub fn ecef_to_enu_batch(
        &self,
        input: &[Vector3<f64>],
        out: &mut [Vector3<f64>],
    ) -> Result<()> {
        convert_batch(input, out, |p| self.ecef_to_enu(p))
    }

    /// Geodetic → NED over a slice.
    pub fn geodetic_to_ned_batch(
        &self,
        input: &[Geodetic],
        out: &mut [Vector3<f64>],
    ) -> Result<()> {
        convert_batch(input, out, |g| self.geodetic_to_ned(g))
    }
}

/// ENU ↔ NED (the map is its own inverse: swap the horizontal axes, negate the vertical).
pub fn enu_to_ned(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.y, v.x, -v.z)
}

/// Geodetic → ECEF over a slice.
pub fn geodetic_to_ecef_batch(input: &[Geodetic], out: &mut [Vector3<f64>]) -> Result<()> {
    convert_batch(input, out, Geodetic::to_ecef)
}

/// ECEF → geodetic over a slice.
pub fn ecef_to_geodetic_batch(input: &[Vector3<f64>], out: &mut [Geodetic]) -> Result<()> {
    convert_batch(input, out, Geodetic::from_ecef)
}

/// Points per parallel task: large enough that scheduling costs nothing next to the trig.
#[cfg(feature = "parallel")]
const CHUNK: usize = 8192;

/// `out[i] = f(&input[i])`, on rayon's pool with the `parallel` feature; an error if the
/// lengths differ.
pub fn convert_batch<I: Sync, O: Send>(
    input: &[I],
    out: &mut [O],
    f: impl Fn(&I) -> O + Sync,
) -> Result<()> {
    if input.len() != out.len() {
        return Err(Error::LengthMismatch {
            input: input.len(),
            output: out.len(),
        });
    }
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.par_chunks_mut(CHUNK)
            .zip(input.par_chunks(CHUNK))
            .for_each(|(o, i)| o.iter_mut().zip(i).for_each(|(o, i)| *o = f(i)));
    }
    #[cfg(not(feature = "parallel"))]
    out.iter_mut().zip(input).for_each(|(o, i)| *o = f(i));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zurich() -> LocalFrame {
        LocalFrame::new(Geodetic::from_degrees(47.376_887, 8.547_657, 490.0).unwrap()).unwrap()
    }

    #[test]
    fn fast_path_equals_the_ecef_route() {
        let frame = zurich();
        for (dlat, dlon, h) in [
            (0.0, 0.0, 490.0),
            (0.5, -0.7, 10_000.0),
            (-0.9, 0.9, -500.0),
        ] {
            let g = Geodetic::from_degrees(47.376_887 + dlat, 8.547_657 + dlon, h).unwrap();
            let a = frame.geodetic_to_enu(&g);
            let b = frame.ecef_to_enu(&g.to_ecef());
            assert!((a - b).norm() < 1e-8, "{a} vs {b}");
        }
        assert!(frame.geodetic_to_enu(frame.origin()).norm() < 1e-9);
    }

    #[test]
    fn enu_and_ned_round_trips() {
        let frame = zurich();
        for v in [
            Vector3::new(1000.0, -2500.0, 30.0),
            Vector3::new(-7e4, 6e4, 9000.0),
        ] {
            let g = frame.enu_to_geodetic(&v);
            assert!((frame.geodetic_to_enu(&g) - v).norm() < 1e-8);
            let ned = frame.geodetic_to_ned(&g);
            assert_eq!(ned, enu_to_ned(&frame.geodetic_to_enu(&g)));
            assert!((ned - Vector3::new(v.y, v.x, -v.z)).norm() < 1e-8);
            assert!((frame.ned_to_ecef(&ned) - g.to_ecef()).norm() < 1e-8);
            assert!((frame.ned_to_geodetic(&ned).altitude - g.altitude).abs() < 1e-8);
            assert!((frame.ecef_to_ned(&g.to_ecef()) - ned).norm() < 1e-8);
        }
        // Up is the ellipsoid normal: 100 m up changes only the height.
        let g = frame.enu_to_geodetic(&Vector3::new(0.0, 0.0, 100.0));
        assert!((g.altitude - 590.0).abs() < 1e-8);
        assert!((g.latitude - frame.origin().latitude).abs() < 1e-14);
    }

    #[test]
    fn batches_equal_the_single_point_path() {
        let frame = zurich();
        let points: Vec<Geodetic> = (0..20_000)
            .map(|i| {
                let s = i as f64 / 20_000.0;
                Geodetic::from_degrees(47.0 + s, 8.0 + 2.0 * s, -500.0 + 10_500.0 * s).unwrap()
            })
            .collect();
        let mut enu = vec![Vector3::zeros(); points.len()];
        frame.geodetic_to_enu_batch(&points, &mut enu).unwrap();
        let mut back = vec![Geodetic::default(); points.len()];
        frame.enu_to_geodetic_batch(&enu, &mut back).unwrap();
        let mut ecef = vec![Vector3::zeros(); points.len()];
        geodetic_to_ecef_batch(&points, &mut ecef).unwrap();
        let mut geo = vec![Geodetic::default(); points.len()];
        ecef_to_geodetic_batch(&ecef, &mut geo).unwrap();
        let mut enu2 = vec![Vector3::zeros(); points.len()];
        frame.ecef_to_enu_batch(&ecef, &mut enu2).unwrap();
        let mut ned = vec![Vector3::zeros(); points.len()];
        frame.geodetic_to_ned_batch(&points, &mut ned).unwrap();
        for (i, p) in points.iter().enumerate() {
            assert_eq!(enu[i], frame.geodetic_to_enu(p));
            assert_eq!(back[i], frame.enu_to_geodetic(&enu[i]));
            assert_eq!(geo[i], Geodetic::from_ecef(&ecef[i]));
            assert_eq!(ned[i], enu_to_ned(&enu[i]));
            assert!((enu2[i] - enu[i]).norm() < 1e-8);
        }
        let err = frame
            .geodetic_to_enu_batch(&points, &mut enu[..3])
            .unwrap_err();
        assert!(matches!(
            err,
            Error::LengthMismatch {
                input: 20_000,
                output: 3
            }
        ));
    }

    #[test]
    fn bad_origin_is_an_error() {
        let bad = Geodetic {
            latitude: 1.7,
            longitude: 0.0,
            altitude: 0.0,
        };
        assert!(LocalFrame::new(bad).is_err());
        let nan = Geodetic {
            latitude: f64::NAN,
            longitude: 0.0,
            altitude: 0.0,
        };
        assert!(LocalFrame::new(nan).is_err());
    }
}
