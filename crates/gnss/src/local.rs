//! Local tangent frames at a reference point: ENU (east, north, up; the workspace's frame O) and
//! NED (north, east, down), one point at a time or in batches over slices.
//!
//! Geodetic → ENU is the hot path (every fix, every exported point, the 1e6-point bench). It
//! works in the frame rotated by the reference longitude, so that each point needs the sine
//! and cosine of its latitude and of its longitude difference, computed together by
//! `trig` (fdlibm's kernels, branch-free), one square root and one division; the reference's
//! terms are precomputed. Over columns (structure of arrays) the loop vectorises: 8 points per
//! AVX-512 instruction, AVX2 or SSE2 chosen at run time, on rayon's pool in chunks of 8192.
//! Round-off of nanometres, well inside the 1e-6 m the fixtures ask; the correctly rounded
//! ECEF conversions of `wgs84` cost 20 times more and are not needed here.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::trig::{SMALL, sin_cos, sin_cos_small};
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
        let dl = g.longitude - self.origin.longitude;
        let [e, n, u] = self.enu_from_trig(sin_cos(g.latitude), sin_cos(dl), g.altitude);
        Vector3::new(e, n, u)
    }

    /// East, north, up from the sine and cosine of the latitude and of the longitude difference
    /// and the height: the shared arithmetic of the single-point and batch paths (the same
    /// operations in the same order, so both give the same bits).
    #[inline(always)]
    fn enu_from_trig(&self, (sphi, cphi): (f64, f64), (sdl, cdl): (f64, f64), h: f64) -> [f64; 3] {
        let n = prime_vertical_radius(sphi);
        let r = (n + h) * cphi;
        // ECEF rotated by the reference longitude, minus the reference (which lies at
        // (origin_r, 0, z0) there).
        let t = r * cdl - self.origin_r;
        let east = r * sdl;
        let dz = (E2M * n + h) * sphi - self.origin_ecef.z;
        [
            east,
            self.cos_lat * dz - self.sin_lat * t,
            self.cos_lat * t + self.sin_lat * dz,
        ]
    }

    /// Geodetic → ENU over columns (structure of arrays: latitudes and longitudes in radians,
    /// heights; east, north, up out), the layout of numpy-style callers and the fastest path:
    /// the loop vectorises (AVX2 or AVX-512 chosen at run time) and runs on rayon's pool with
    /// the `parallel` feature. The results equal [`LocalFrame::geodetic_to_enu`]'s bit for bit.
    /// An error if the six lengths differ.
    #[allow(clippy::too_many_arguments, reason = "three columns in, three out")]
    pub fn geodetic_to_enu_columns(
        &self,
        latitude: &[f64],
        longitude: &[f64],
        altitude: &[f64],
        east: &mut [f64],
        north: &mut [f64],
        up: &mut [f64],
    ) -> Result<()> {
        let len = latitude.len();
        for other in [
            longitude.len(),
            altitude.len(),
            east.len(),
            north.len(),
            up.len(),
        ] {
            if other != len {
                return Err(Error::LengthMismatch {
                    input: len,
                    output: other,
                });
            }
        }
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            east.par_chunks_mut(CHUNK)
                .zip(north.par_chunks_mut(CHUNK))
                .zip(up.par_chunks_mut(CHUNK))
                .zip(latitude.par_chunks(CHUNK))
                .zip(longitude.par_chunks(CHUNK))
                .zip(altitude.par_chunks(CHUNK))
                .for_each(|(((((e, n), u), la), lo), h)| {
                    self.enu_columns([la, lo, h], [e, n, u]);
                });
        }
        #[cfg(not(feature = "parallel"))]
        self.enu_columns([latitude, longitude, altitude], [east, north, up]);
        Ok(())
    }

    /// The column kernel on equal-length slices: the branch-free sine and cosine for every
    /// point, then the rare angles beyond the polynomial's range again through the scalar path.
    fn enu_columns(&self, [lat, lon, alt]: [&[f64]; 3], [east, north, up]: [&mut [f64]; 3]) {
        if !slam_simd::widest(
            #[inline(always)]
            || enu_kernel(self, [lat, lon, alt], [east, north, up]),
        ) {
            return;
        }
        for i in 0..lat.len() {
            let dl = lon[i] - self.origin.longitude;
            if lat[i].abs() >= SMALL || dl.abs() >= SMALL {
                let g = Geodetic {
                    latitude: lat[i],
                    longitude: lon[i],
                    altitude: alt[i],
                };
                let v = self.geodetic_to_enu(&g);
                (east[i], north[i], up[i]) = (v.x, v.y, v.z);
            }
        }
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

    /// Geodetic → ENU over a slice, in parallel with the `parallel` feature (same results as
    /// [`LocalFrame::geodetic_to_enu`], bit for bit). Blocks of points are transposed into
    /// columns for the vectorised kernel of [`LocalFrame::geodetic_to_enu_columns`].
    pub fn geodetic_to_enu_batch(
        &self,
        input: &[Geodetic],
        out: &mut [Vector3<f64>],
    ) -> Result<()> {
        convert_chunks(input, out, |i, o| self.enu_aos(i, o))
    }

    /// [`LocalFrame::geodetic_to_enu_batch`] on one chunk, through stack columns of `BLOCK`
    /// points.
    fn enu_aos(&self, input: &[Geodetic], out: &mut [Vector3<f64>]) {
        const BLOCK: usize = 256;
        let mut cols = [[0.0; BLOCK]; 6];
        for (i, o) in input.chunks(BLOCK).zip(out.chunks_mut(BLOCK)) {
            let m = i.len();
            let [la, lo, h, e, n, u] = &mut cols;
            for (k, g) in i.iter().enumerate() {
                (la[k], lo[k], h[k]) = (g.latitude, g.longitude, g.altitude);
            }
            self.enu_columns(
                [&la[..m], &lo[..m], &h[..m]],
                [&mut e[..m], &mut n[..m], &mut u[..m]],
            );
            for (k, v) in o.iter_mut().enumerate() {
                *v = Vector3::new(e[k], n[k], u[k]);
            }
        }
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
const CHUNK: usize = 8192;

/// The vectorised loop of [`LocalFrame::enu_columns`], run through `slam_simd::widest`; true if an
/// angle was beyond the polynomial's range. Rust never contracts `a·b + c` into an FMA by
/// itself, so every version rounds the same way as the scalar path.
#[inline(always)]
fn enu_kernel(
    frame: &LocalFrame,
    [lat, lon, alt]: [&[f64]; 3],
    [east, north, up]: [&mut [f64]; 3],
) -> bool {
    let m = lat.len();
    // Re-slicing to one length lets the compiler drop the bounds checks.
    let (lon, alt) = (&lon[..m], &alt[..m]);
    let (east, north, up) = (&mut east[..m], &mut north[..m], &mut up[..m]);
    let lon0 = frame.origin.longitude;
    let mut far = false;
    for i in 0..m {
        let dl = lon[i] - lon0;
        far |= (lat[i].abs() >= SMALL) | (dl.abs() >= SMALL);
        [east[i], north[i], up[i]] =
            frame.enu_from_trig(sin_cos_small(lat[i]), sin_cos_small(dl), alt[i]);
    }
    far
}

/// `f(input chunk, output chunk)` over chunks of [`CHUNK`] points, on rayon's pool with the
/// `parallel` feature; an error if the lengths differ.
fn convert_chunks<I: Sync, O: Send>(
    input: &[I],
    out: &mut [O],
    f: impl Fn(&[I], &mut [O]) + Sync,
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
            .for_each(|(o, i)| f(i, o));
    }
    #[cfg(not(feature = "parallel"))]
    out.chunks_mut(CHUNK)
        .zip(input.chunks(CHUNK))
        .for_each(|(o, i)| f(i, o));
    Ok(())
}

/// `out[i] = f(&input[i])`, on rayon's pool with the `parallel` feature; an error if the
/// lengths differ.
pub fn convert_batch<I: Sync, O: Send>(
    input: &[I],
    out: &mut [O],
    f: impl Fn(&I) -> O + Sync,
) -> Result<()> {
    convert_chunks(input, out, |i, o| {
        o.iter_mut().zip(i).for_each(|(o, i)| *o = f(i))
    })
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
    fn columns_equal_the_single_point_path() {
        let frame = zurich();
        // Odd length (a partial vector at the end), with angles beyond the polynomial's range,
        // a NaN and an infinity among ordinary points.
        let m = 10_001;
        let mut lat: Vec<f64> = (0..m).map(|i| 0.82 + 1e-6 * i as f64).collect();
        let mut lon: Vec<f64> = (0..m).map(|i| 0.15 - 2e-6 * i as f64).collect();
        let alt: Vec<f64> = (0..m).map(|i| -500.0 + i as f64).collect();
        (lat[17], lon[18], lat[19], lon[20]) = (2.5e5, -3.0e6, f64::NAN, f64::INFINITY);
        let (mut e, mut n, mut u) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        frame
            .geodetic_to_enu_columns(&lat, &lon, &alt, &mut e, &mut n, &mut u)
            .unwrap();
        let points: Vec<Geodetic> = (0..m)
            .map(|i| Geodetic {
                latitude: lat[i],
                longitude: lon[i],
                altitude: alt[i],
            })
            .collect();
        let mut aos = vec![Vector3::zeros(); m];
        frame.geodetic_to_enu_batch(&points, &mut aos).unwrap();
        for (i, p) in points.iter().enumerate() {
            let v = frame.geodetic_to_enu(p);
            let bits = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
            assert!(
                bits(e[i], v.x) && bits(n[i], v.y) && bits(u[i], v.z),
                "{i}: {v}"
            );
            assert!(bits(aos[i].x, v.x) && bits(aos[i].y, v.y) && bits(aos[i].z, v.z));
        }
        assert!(e[19].is_nan() && n[20].is_nan());
        // The far-out angles went through the standard library's reduction: finite values.
        assert!(e[17].is_finite() && e[18].is_finite());
        let err = frame
            .geodetic_to_enu_columns(&lat, &lon[..5], &alt, &mut e, &mut n, &mut u)
            .unwrap_err();
        assert!(matches!(
            err,
            Error::LengthMismatch {
                input: 10_001,
                output: 5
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
