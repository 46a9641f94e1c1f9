//! IMU csv files: EuRoC/ASL `imu0/data.csv` (timestamp in ns, gyro xyz, accel xyz) and plain
//! files of seconds and the same six columns.
//!
//! The samples are plain [`ImuSample`]s (slam-allan's `ImuRecord::from_samples` makes a record
//! for noise analysis of them).

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use nalgebra::Vector3;
use slam_preint::ImuSample;

use crate::error::{Error, Result};

/// The unit of the first column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeUnit {
    /// Nanoseconds when the header says `[ns]` or the first stamp is an integer above 10¹²
    /// (after 1970-01-01 00:16 in ns, or a record longer than 30 000 years in seconds);
    /// seconds otherwise.
    #[default]
    Auto,
    /// Integer nanoseconds (EuRoC/ASL, Kalibr).
    Nanoseconds,
    /// Seconds.
    Seconds,
}

/// Reads an IMU csv with [`TimeUnit::Auto`].
pub fn read_csv(path: impl AsRef<Path>) -> Result<Vec<ImuSample>> {
    read_csv_with(path, TimeUnit::Auto, |_, _| {})
}

/// Reads an IMU csv: columns `stamp, gx, gy, gz, ax, ay, az` (rad/s, m/s²) separated by commas
/// or white space; lines starting with `#`, blank lines and a non-numeric first line (a header)
/// are skipped; further columns are ignored. `progress(bytes_read, file_size)` is called about
/// every mebibyte, for a progress bar. The samples come in file order, repeated stamps
/// included; a stamp earlier than its predecessor or not finite, a missing column, a number
/// that does not parse or is not finite, or bytes that are not UTF-8 are an error naming the
/// line and the value.
pub fn read_csv_with(
    path: impl AsRef<Path>,
    unit: TimeUnit,
    mut progress: impl FnMut(u64, u64),
) -> Result<Vec<ImuSample>> {
    let path = path.as_ref();
    let io_error = |source| Error::io(path)(source);
    let file = File::open(path).map_err(io_error)?;
    let size = file.metadata().map_err(io_error)?.len();
    let mut reader = BufReader::with_capacity(1 << 16, file);
    let mut samples: Vec<ImuSample> = Vec::new();
    let mut unit = unit;
    let mut raw = Vec::new();
    let (mut line_number, mut bytes, mut reported) = (0_usize, 0_u64, 0_u64);
    loop {
        raw.clear();
        let read = reader.read_until(b'\n', &mut raw).map_err(io_error)?;
        if read == 0 {
            break;
        }
        line_number += 1;
        let line = crate::text::utf8(path, std::mem::take(&mut raw), line_number)?;
        bytes += read as u64;
        if bytes - reported >= 1 << 20 {
            reported = bytes;
            progress(bytes, size);
        }
        let text = line.trim();
        if text.is_empty() || text.starts_with('#') || text.starts_with('%') {
            if unit == TimeUnit::Auto && text.contains("[ns]") {
                unit = TimeUnit::Nanoseconds;
            }
            continue;
        }
        let parse_error = |message: String| Error::Parse {
            path: path.to_path_buf(),
            line: line_number,
            message,
        };
        let mut fields = text
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty());
        let stamp_text = fields.next().unwrap_or_default();
        if samples.is_empty() && stamp_text.parse::<f64>().is_err() {
            if unit == TimeUnit::Auto && text.contains("[ns]") {
                unit = TimeUnit::Nanoseconds;
            }
            continue; // header
        }
        if unit == TimeUnit::Auto {
            let integer = stamp_text.parse::<i64>().ok();
            unit = match integer {
                Some(ns) if ns.unsigned_abs() > 1_000_000_000_000 => TimeUnit::Nanoseconds,
                _ => TimeUnit::Seconds,
            };
        }
        let stamp = match unit {
            TimeUnit::Nanoseconds => stamp_text
                .parse::<i64>()
                .map(|ns| ns as f64 * 1e-9)
                .map_err(|e| {
                    parse_error(format!(
                        "timestamp {stamp_text:?} is not integer nanoseconds: {e}"
                    ))
                })?,
            _ => stamp_text
                .parse::<f64>()
                .map_err(|e| parse_error(format!("timestamp {stamp_text:?}: {e}")))?,
        };
        let previous = samples.last().map_or(f64::NEG_INFINITY, |s| s.t);
        if !(stamp.is_finite() && stamp >= previous) {
            return Err(parse_error(format!(
                "timestamp {stamp} s is before the previous one ({previous} s) or not finite"
            )));
        }
        let mut values = [0.0; 6];
        for (k, value) in values.iter_mut().enumerate() {
            let field = fields.next().ok_or_else(|| {
                parse_error(format!(
                    "{} columns, 7 expected (stamp, gyro xyz, accel xyz)",
                    k + 1
                ))
            })?;
            *value = field
                .parse::<f64>()
                .map_err(|e| parse_error(format!("column {}: {field:?}: {e}", k + 2)))
                .and_then(|v| {
                    v.is_finite().then_some(v).ok_or_else(|| {
                        parse_error(format!("column {}: {field:?} is not finite", k + 2))
                    })
                })?;
        }
        let [gx, gy, gz, ax, ay, az] = values;
        samples.push(ImuSample::new(
            stamp,
            Vector3::new(gx, gy, gz),
            Vector3::new(ax, ay, az),
        ));
    }
    progress(bytes, size);
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir();
        let path = dir.join(format!("slam-dataset-imu-{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn reads_euroc_and_plain_files() {
        let euroc = write(
            "euroc.csv",
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n\
             1403715273262142976,-0.099134701513277898,0.14730578886832138,0.02722713633111154,8.1476917083333333,-0.37592158333333331,-2.4026292499999999\n\
             1403715273267142912,-0.099832822963663,0.14032447436449506,0.0286233832318843,8.033280791666666,-0.40861041666666664,-2.4026292499999999\n",
        );
        let samples = read_csv(&euroc).unwrap();
        assert_eq!(samples.len(), 2);
        assert!((samples[1].t - samples[0].t - 0.004_999_936).abs() < 1e-6);
        assert_eq!(samples[0].accel.x, 8.147_691_708_333_333);
        let plain = write(
            "plain.csv",
            "t gx gy gz ax ay az\n0.0 1 2 3 4 5 6\n0.005 1 2 3 4 5 6.5\n0.005 9 9 9 9 9 9\n",
        );
        let samples = read_csv(&plain).unwrap();
        let stamps: Vec<f64> = samples.iter().map(|s| s.t).collect();
        assert_eq!(stamps, [0.0, 0.005, 0.005]); // the repeated stamp is kept as read
        let accel_z: Vec<f64> = samples.iter().map(|s| s.accel.z).collect();
        assert_eq!(accel_z, [6.0, 6.5, 9.0]);
        std::fs::remove_file(euroc).unwrap();
        std::fs::remove_file(plain).unwrap();
    }

    #[test]
    fn malformed_files_name_the_line() {
        let short = write("short.csv", "0.0,1,2,3,4,5,6\n0.1,1,2,3\n");
        assert!(matches!(
            read_csv(&short),
            Err(Error::Parse { line: 2, .. })
        ));
        let bad = write("bad.csv", "0.0,1,2,3,4,5,6\n0.1,1,2,x,4,5,6\n");
        assert!(matches!(read_csv(&bad), Err(Error::Parse { line: 2, .. })));
        let backwards = write(
            "backwards.csv",
            "# comment\n0.2,1,2,3,4,5,6\n0.1,1,2,3,4,5,6\n",
        );
        assert!(matches!(
            read_csv(&backwards),
            Err(Error::Parse { line: 3, .. })
        ));
        assert!(matches!(
            read_csv("/nonexistent/imu.csv"),
            Err(Error::Io { .. })
        ));
        let nan = write("nan.csv", "0.0,1,2,3,4,5,6\nnan,1,2,3,4,5,6\n");
        assert!(matches!(read_csv(&nan), Err(Error::Parse { line: 2, .. })));
        let empty = write("empty.csv", "");
        assert!(read_csv(&empty).unwrap().is_empty());
        for path in [short, bad, backwards, nan, empty] {
            std::fs::remove_file(path).unwrap();
        }
    }
}
