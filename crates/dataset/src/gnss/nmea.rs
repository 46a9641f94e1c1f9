//! NMEA 0183 logs: GGA (position, altitude, quality, satellites, HDOP) and RMC (date, validity).
//!
//! Sentences are parsed and checksum-checked by the `nmea` crate (the aerorust team's parser,
//! built with only its GGA and RMC parsers). It fits: it checks the checksum before anything
//! else, reports malformed fields, and gives latitude and longitude as signed degrees in `f64`.
//! Its altitudes are `f32` (0.06 mm resolution at 1 km, far below GNSS noise).
//!
//! Each GGA sentence with a position gives one [`GnssFix`]; RMC sentences give the date (GGA has
//! only the time of day) and mark the epoch void when their status is `V`. Times are seconds since
//! 1970-01-01 UTC when an RMC of the same epoch gave a date, else seconds since midnight UTC. GGA
//! altitudes are above mean sea level: the height above the ellipsoid is altitude + geoid
//! separation (the separation taken as 0 when the sentence leaves it out). GGA sentences without
//! a fix (quality 0 and empty fields, as receivers send while searching) are skipped; the
//! validator notices the gap by its timeout. Sentences of other types are ignored unchecked.
//! Everything else that is wrong — a bad checksum, a missing field in a sentence claiming a
//! fix, a latitude beyond ±90° — is an [`Error::Nmea`] naming the line.

use std::collections::HashMap;
use std::path::Path;

use chrono::{Datelike, NaiveDate, NaiveTime, Timelike};
use nmea::ParseResult;
use nmea::sentences::rmc::RmcStatusOfFix;
use nmea::sentences::{FixType, GgaData, RmcData};

use slam_gnss::{Accuracy, FixStatus, Geodetic, GnssFix};

use crate::error::{Error, Result};

/// Reads an NMEA log file (see the module docs).
pub fn read_nmea_file(path: impl AsRef<Path>) -> Result<Vec<GnssFix>> {
    let path = path.as_ref();
    let text = crate::text::read_utf8(path)?;
    parse_nmea(&text, path)
}

/// Parses the text of an NMEA log; `path` names it in errors.
pub fn parse_nmea(text: &str, path: &Path) -> Result<Vec<GnssFix>> {
    let mut ggas = Vec::new();
    // Per time of day (ms), the RMC's date and validity.
    let mut rmcs: HashMap<u64, (Option<NaiveDate>, bool)> = HashMap::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if !line.starts_with('$') {
            continue;
        }
        let error = |reason: String| Error::Nmea {
            path: path.to_path_buf(),
            line: index + 1,
            sentence: line.to_string(),
            reason,
        };
        // Only GGA and RMC are ours (the type is the three letters after the talker id).
        let kind = line.get(3..6).unwrap_or("");
        if kind != "GGA" && kind != "RMC" {
            continue;
        }
        match nmea::parse_str(line) {
            Ok(ParseResult::GGA(gga)) => {
                if let Some(fix) = gga_fix(&gga).map_err(error)? {
                    ggas.push((fix, gga.fix_time));
                }
            }
            Ok(ParseResult::RMC(rmc)) => {
                if let Some(time) = rmc.fix_time {
                    rmcs.insert(millis(time), rmc_epoch(&rmc));
                }
            }
            Ok(_) => {}
            Err(e) => return Err(error(e.to_string())),
        }
    }
    Ok(ggas
        .into_iter()
        .map(|(mut fix, time)| {
            if let Some((date, valid)) = time.and_then(|t| rmcs.get(&millis(t))) {
                if let Some(date) = date {
                    fix.t += days_since_1970(date) as f64 * 86_400.0;
                }
                if !valid {
                    fix.status = FixStatus::NoFix;
                }
            }
            fix
        })
        .collect())
}

/// The fix of a GGA sentence, `None` without a fix; an error for a fix with missing fields.
fn gga_fix(gga: &GgaData) -> std::result::Result<Option<GnssFix>, String> {
    let status = match gga.fix_type {
        None | Some(FixType::Invalid) => FixStatus::NoFix,
        Some(FixType::Gps) => FixStatus::Fix,
        Some(FixType::DGps | FixType::Pps) => FixStatus::Differential,
        Some(FixType::Rtk) => FixStatus::RtkFixed,
        Some(FixType::FloatRtk) => FixStatus::RtkFloat,
        Some(FixType::Estimated | FixType::Manual | FixType::Simulation) => FixStatus::Estimated,
    };
    let (Some(lat), Some(lon)) = (gga.latitude, gga.longitude) else {
        return if status == FixStatus::NoFix {
            Ok(None)
        } else {
            Err("a fix without latitude/longitude".into())
        };
    };
    let altitude = gga.altitude.ok_or("a fix without altitude")?;
    let time = gga.fix_time.ok_or("a fix without time")?;
    let height = f64::from(altitude) + f64::from(gga.geoid_separation.unwrap_or(0.0));
    let position = Geodetic::from_degrees(lat, lon, height).map_err(|e| e.to_string())?;
    let accuracy = match gga.hdop {
        Some(h) if h.is_finite() && h > 0.0 => Accuracy::Hdop(f64::from(h)),
        _ => Accuracy::Unknown,
    };
    Ok(Some(GnssFix {
        t: seconds_of_day(time),
        position,
        accuracy,
        status,
        satellites: gga.fix_satellites,
    }))
}

/// An RMC's date and whether its status says the position is valid.
fn rmc_epoch(rmc: &RmcData) -> (Option<NaiveDate>, bool) {
    (rmc.fix_date, rmc.status_of_fix != RmcStatusOfFix::Invalid)
}

fn seconds_of_day(t: NaiveTime) -> f64 {
    f64::from(t.num_seconds_from_midnight()) + f64::from(t.nanosecond()) * 1e-9
}

fn millis(t: NaiveTime) -> u64 {
    u64::from(t.num_seconds_from_midnight()) * 1000 + u64::from(t.nanosecond() / 1_000_000)
}

fn days_since_1970(d: &NaiveDate) -> i64 {
    // 719 163 days from 0001-01-01 (day 1 of the common era) to 1970-01-01.
    i64::from(d.num_days_from_ce()) - 719_163
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sentence with its checksum appended.
    fn sentence(body: &str) -> String {
        let sum = body.bytes().fold(0u8, |a, b| a ^ b);
        format!("${body}*{sum:02X}")
    }

    #[test]
    fn gga_and_rmc_give_dated_fixes() {
        let log = [
            sentence("GPRMC,123519.00,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"),
            sentence("GPGGA,123519.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            sentence("GPGSV,3,1,11,03,03,111,00,04,15,270,00,06,01,010,00,13,06,292,00"),
            sentence("GNGGA,123520.00,4807.038,S,01131.000,W,4,12,0.5,545.4,M,,M,,"),
            sentence("GPGGA,123521.00,,,,,0,00,99.99,,,,,,"),
        ]
        .join("\r\n");
        let fixes = parse_nmea(&log, Path::new("test")).unwrap();
        assert_eq!(fixes.len(), 2);
        let f = &fixes[0];
        assert!((f.position.latitude_deg() - (48.0 + 7.038 / 60.0)).abs() < 1e-12);
        assert!((f.position.longitude_deg() - (11.0 + 31.0 / 60.0)).abs() < 1e-12);
        assert!((f.position.altitude - (545.4 + 46.9)).abs() < 1e-4);
        assert_eq!((f.status, f.satellites), (FixStatus::Fix, Some(8)));
        assert!(matches!(f.accuracy, Accuracy::Hdop(h) if (h - 0.9).abs() < 1e-6));
        // 1994-03-23 12:35:19 UTC.
        assert!((f.t - 764_426_119.0).abs() < 1e-6, "{}", f.t);
        // The second has no RMC: seconds of the day, south and west, RTK fixed.
        let g = &fixes[1];
        assert!((g.t - (12.0 * 3600.0 + 35.0 * 60.0 + 20.0)).abs() < 1e-9);
        assert!(g.position.latitude < 0.0 && g.position.longitude < 0.0);
        assert_eq!(g.status, FixStatus::RtkFixed);
    }

    #[test]
    fn void_rmc_marks_the_epoch_without_fix() {
        let log = [
            sentence("GPGGA,010203.50,4807.038,N,01131.000,E,1,05,2.0,10.0,M,0.0,M,,"),
            sentence("GPRMC,010203.50,V,4807.038,N,01131.000,E,0.0,0.0,010124,,"),
        ]
        .join("\n");
        let fixes = parse_nmea(&log, Path::new("test")).unwrap();
        assert_eq!(fixes[0].status, FixStatus::NoFix);
    }

    #[test]
    fn malformed_sentences_are_errors_with_the_line() {
        let good = sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
        // A flipped digit: the checksum no longer matches.
        let bad_sum = good.replace("4807.038", "4807.039");
        let e = parse_nmea(&format!("{good}\n{bad_sum}"), Path::new("log.nmea")).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("log.nmea:2") && text.to_lowercase().contains("checksum"),
            "{text}"
        );
        // Missing fields, truncated, latitude of 91°, a fix without position, no checksum.
        for s in [
            sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08"),
            sentence("GPGGA,123519,4807.038,N"),
            sentence("GPGGA,123519,9107.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            sentence("GPGGA,123519,,,,,1,08,0.9,545.4,M,46.9,M,,"),
            sentence("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,,M,46.9,M,,"),
            sentence("GPGGA,123519,48O7.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,".to_string(),
            sentence("GPRMC,123519,A,4807.038,N"),
        ] {
            let r = parse_nmea(&s, Path::new("x"));
            assert!(matches!(r, Err(Error::Nmea { line: 1, .. })), "{s}: {r:?}");
        }
        assert!(read_nmea_file("/nonexistent/x.nmea").is_err());
    }
}
