//! Geodesy against GeographicLib (CartConvert) and pymap3d: the numbers of
//! `tools/fixtures/gnss/` (see `make_fixtures.py` there).

use nalgebra::Vector3;
use slam_gnss::{Geodetic, LocalFrame};

fn fixture(name: &str) -> Vec<Vec<f64>> {
    let path = format!(
        "{}/../../tools/fixtures/gnss/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).expect("fixture file");
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect()
}

fn deg(lat: f64, lon: f64, h: f64) -> Geodetic {
    Geodetic::from_degrees(lat, lon, h).expect("valid fixture point")
}

#[test]
fn geodetic_to_ecef_equals_geographiclib_and_pymap3d() {
    let rows = fixture("geodetic_ecef.csv");
    assert!(rows.len() > 300);
    let mut worst: f64 = 0.0;
    for r in &rows {
        let p = deg(r[0], r[1], r[2]).to_ecef();
        let geographiclib = Vector3::new(r[3], r[4], r[5]);
        let pymap3d = Vector3::new(r[6], r[7], r[8]);
        worst = worst
            .max((p - geographiclib).norm())
            .max((p - pymap3d).norm());
    }
    // GeographicLib's numbers are printed to 1e-10 m.
    assert!(worst < 1e-6, "worst {worst:e} m");
    assert!(worst < 1e-8, "worst {worst:e} m (round-off level expected)");
}

#[test]
fn ecef_to_geodetic_equals_geographiclib_everywhere() {
    let rows = fixture("ecef_geodetic.csv");
    assert!(rows.len() > 300);
    for r in &rows {
        let g = Geodetic::from_ecef(&Vector3::new(r[0], r[1], r[2]));
        let (lat, lon, h) = (r[3].to_radians(), r[4].to_radians(), r[5]);
        // Angle errors in metres on the Earth's surface (at 4e10 m one ulp of an angle is
        // 4 µm, and GeographicLib's 15 digits of a degree are not correctly rounded there);
        // height errors relative for the far-away points.
        let scale = (6.4e6f64).max(h.abs());
        let north = (g.latitude - lat) * 6.4e6;
        let east = (g.longitude - lon) * 6.4e6 * lat.cos();
        let up = (g.altitude - h) / scale * 6.4e6;
        let err = (north * north + east * east + up * up).sqrt();
        assert!(err < 1e-8, "{r:?}: {g:?}, error {err:e} m");
    }
}

#[test]
fn enu_and_ned_equal_pymap3d_and_geographiclib_within_100_km() {
    let rows = fixture("enu.csv");
    assert!(rows.len() >= 400);
    let mut worst: f64 = 0.0;
    let mut worst_back: f64 = 0.0;
    for r in &rows {
        let frame = LocalFrame::new(deg(r[0], r[1], r[2])).unwrap();
        let g = deg(r[3], r[4], r[5]);
        // Drawn as ENU up in -500 m .. 10 km; the Earth's curvature adds up to ~400 m at 70 km.
        assert!((-500.0..=10_500.0).contains(&g.altitude), "{}", g.altitude);
        let enu = frame.geodetic_to_enu(&g);
        let pymap3d = Vector3::new(r[6], r[7], r[8]);
        let geographiclib = Vector3::new(r[9], r[10], r[11]);
        let ned = frame.geodetic_to_ned(&g);
        assert!(enu.norm() < 100_000.0 + 11_000.0);
        worst = worst
            .max((enu - pymap3d).norm())
            .max((enu - geographiclib).norm())
            .max((ned - Vector3::new(r[12], r[13], r[14])).norm())
            .max((frame.ecef_to_enu(&g.to_ecef()) - pymap3d).norm());
        // And back: ENU -> geodetic lands on the fixture's point.
        let back = frame.enu_to_geodetic(&geographiclib);
        let e = frame.geodetic_to_enu(&back) - geographiclib;
        worst_back = worst_back
            .max(e.norm())
            .max((back.altitude - g.altitude).abs());
    }
    assert!(worst < 1e-6, "worst ENU/NED difference {worst:e} m");
    assert!(worst_back < 1e-6, "worst ENU -> geodetic {worst_back:e} m");
}

/// Error of `ours` in ulps of the exact value `nearest + remainder` (its nearest f64 and the
/// rest, from 60-digit mpmath): 0 for the nearest f64 when the exact value lies on it, at most
/// 0.5 for a correctly rounded result.
fn ulps(ours: f64, nearest: f64, remainder: f64) -> f64 {
    let a = nearest.abs();
    let ulp = if a == 0.0 {
        f64::MIN_POSITIVE
    } else {
        a.next_up() - a
    };
    // ours − nearest is exact (a few ulps apart), so the remainder is not lost in it.
    ((ours - nearest) - remainder).abs() / ulp
}

/// The factor turning ulps of `v` into ulps of `max(|v|, floor)`.
fn ulp_scale(v: f64, floor: f64) -> f64 {
    let ulp = |a: f64| a.next_up() - a;
    if v.abs() >= floor {
        1.0
    } else {
        ulp(v.abs()) / ulp(floor)
    }
}

#[test]
fn both_directions_are_correctly_rounded() {
    let rows = fixture("correctly_rounded.csv");
    assert!(rows.len() >= 410);
    let (mut forward, mut reverse) = (0.0f64, 0.0f64);
    for r in &rows {
        let g = Geodetic::new(r[0], r[1], r[2]).expect("valid fixture point");
        let p = g.to_ecef();
        for (k, v) in [p.x, p.y, p.z].into_iter().enumerate() {
            forward = forward.max(ulps(v, r[3 + 2 * k], r[4 + 2 * k]));
        }
        let back = Geodetic::from_ecef(&Vector3::new(r[3], r[5], r[7]));
        for (k, v) in [back.latitude, back.longitude, back.altitude]
            .into_iter()
            .enumerate()
        {
            // Heights below 1 m in ulps of 1 m (2e-16 m): a height of 2e-10 m near the pole
            // comes out 1e-26 m from correct rounding, which is not worth a third word.
            let floor = if k == 2 { 1.0 } else { 0.0 };
            reverse =
                reverse.max(ulps(v, r[9 + 2 * k], r[10 + 2 * k]) * ulp_scale(r[9 + 2 * k], floor));
        }
    }
    // Double-double evaluation: within a millionth of an ulp of correct rounding.
    assert!(forward <= 0.5 + 1e-6, "geodetic -> ECEF: {forward} ulp");
    assert!(reverse <= 0.5 + 1e-6, "ECEF -> geodetic: {reverse} ulp");
}
