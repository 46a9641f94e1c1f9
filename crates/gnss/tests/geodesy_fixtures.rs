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
        // Errors in metres on the ellipsoid's scale; relative for the far-away points.
        let scale = (6.4e6f64).max(h.abs());
        let north = (g.latitude - lat) * scale;
        let east = (g.longitude - lon) * scale * lat.cos();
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
