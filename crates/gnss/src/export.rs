//! Trajectories as GeoJSON and KML (ENU → geodetic), to see a flight on a map.
//!
//! GeoJSON (RFC 7946) orders coordinates longitude, latitude, height; so does KML. Degrees are
//! written with 9 decimals (0.1 mm), heights with 3.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::local::LocalFrame;
use crate::wgs84::Geodetic;

/// The geodetic points of ENU positions; an error for a non-finite position.
fn to_geodetic(frame: &LocalFrame, enu: &[Vector3<f64>]) -> Result<Vec<Geodetic>> {
    enu.iter()
        .enumerate()
        .map(|(i, p)| {
            if p.iter().all(|x| x.is_finite()) {
                Ok(frame.enu_to_geodetic(p))
            } else {
                Err(Error::NonFinite {
                    what: format!("trajectory point {i}"),
                    value: format!("{p:?}"),
                })
            }
        })
        .collect()
}

fn coordinates(points: &[Geodetic], open: &str, sep: &str, close: &str) -> String {
    let mut s = String::new();
    for (i, g) in points.iter().enumerate() {
        if i > 0 {
            s.push_str(sep);
        }
        let _ = write!(
            s,
            "{open}{:.9},{:.9},{:.3}{close}",
            g.longitude_deg(),
            g.latitude_deg(),
            g.altitude
        );
    }
    s
}

/// Escapes text for a JSON string.
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Escapes text for XML.
fn xml_text(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A GeoJSON FeatureCollection with one LineString feature named `name` (with the number of
/// points as a property).
pub fn geojson(frame: &LocalFrame, enu: &[Vector3<f64>], name: &str) -> Result<String> {
    let points = to_geodetic(frame, enu)?;
    Ok(format!(
        "{{\"type\":\"FeatureCollection\",\"features\":[{{\"type\":\"Feature\",\
         \"properties\":{{\"name\":{},\"points\":{}}},\
         \"geometry\":{{\"type\":\"LineString\",\"coordinates\":[{}]}}}}]}}\n",
        json_string(name),
        points.len(),
        coordinates(&points, "[", ",", "]")
    ))
}

/// A KML document with one absolute-altitude LineString placemark named `name`.
pub fn kml(frame: &LocalFrame, enu: &[Vector3<f64>], name: &str) -> Result<String> {
    let points = to_geodetic(frame, enu)?;
    Ok(format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n<Placemark>\n\
         <name>{}</name>\n<LineString>\n<altitudeMode>absolute</altitudeMode>\n\
         <coordinates>{}</coordinates>\n</LineString>\n</Placemark>\n</Document>\n</kml>\n",
        xml_text(name),
        coordinates(&points, "", " ", "")
    ))
}

/// The map formats of [`write_track`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapFormat {
    /// [`geojson`].
    GeoJson,
    /// [`kml`].
    Kml,
}

/// Writes a track as [`geojson`] or [`kml`] to a file.
pub fn write_track(
    path: impl AsRef<Path>,
    format: MapFormat,
    frame: &LocalFrame,
    enu: &[Vector3<f64>],
    name: &str,
) -> Result<()> {
    let path = path.as_ref();
    let text = match format {
        MapFormat::GeoJson => geojson(frame, enu, name)?,
        MapFormat::Kml => kml(frame, enu, name)?,
    };
    std::fs::write(path, text).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> LocalFrame {
        LocalFrame::new(Geodetic::from_degrees(47.376887, 8.547657, 490.0).unwrap()).unwrap()
    }

    fn path() -> Vec<Vector3<f64>> {
        (0..10)
            .map(|i| Vector3::new(i as f64 * 10.0, 5.0, 1.0))
            .collect()
    }

    #[test]
    fn geojson_parses_and_points_map_back() {
        let text = geojson(&frame(), &path(), "flight \"1\"").unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let f = &v["features"][0];
        assert_eq!(f["properties"]["name"], "flight \"1\"");
        let coords = f["geometry"]["coordinates"].as_array().unwrap();
        assert_eq!(coords.len(), 10);
        for (c, p) in coords.iter().zip(path()) {
            let g = Geodetic::from_degrees(
                c[1].as_f64().unwrap(),
                c[0].as_f64().unwrap(),
                c[2].as_f64().unwrap(),
            )
            .unwrap();
            // 9 decimals of a degree: 0.1 mm; 3 decimals of height.
            assert!((frame().geodetic_to_enu(&g) - p).norm() < 1e-3);
        }
    }

    #[test]
    fn kml_has_every_point_and_escapes_the_name() {
        let text = kml(&frame(), &path(), "a<b").unwrap();
        assert!(text.contains("<name>a&lt;b</name>"));
        let inner = text.split("<coordinates>").nth(1).unwrap();
        let inner = inner.split("</coordinates>").next().unwrap();
        let triples: Vec<&str> = inner.split(' ').collect();
        assert_eq!(triples.len(), 10);
        assert!(triples[0].starts_with("8.547657") && triples[0].split(',').count() == 3);
        let bad = [Vector3::new(f64::NAN, 0.0, 0.0)];
        assert!(kml(&frame(), &bad, "x").is_err() && geojson(&frame(), &bad, "x").is_err());
        let dir = std::env::temp_dir().join(format!("slam-gnss-export-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write_track(dir.join("t.kml"), MapFormat::Kml, &frame(), &path(), "t").unwrap();
        write_track(
            dir.join("t.geojson"),
            MapFormat::GeoJson,
            &frame(),
            &path(),
            "t",
        )
        .unwrap();
        assert!(std::fs::metadata(dir.join("t.geojson")).unwrap().len() > 100);
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(
            write_track(
                "/nonexistent/dir/t.kml",
                MapFormat::Kml,
                &frame(),
                &path(),
                "t"
            )
            .is_err()
        );
    }
}
