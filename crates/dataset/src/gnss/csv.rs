//! Csv files of NavSatFix-like rows, recognised by their header.
//!
//! Two layouts are in use and both are read by the same code, which looks columns up by name:
//!
//! - slam-sim's EuRoC-style `mav0/gnss0/data.csv`:
//!   `#timestamp [ns],latitude [deg],longitude [deg],altitude [m],sigma_horizontal [m],sigma_vertical [m]`;
//! - `rostopic echo -p` / rosbag exports of `sensor_msgs/NavSatFix`: `%time,field.header.seq,
//!   field.header.stamp,...,field.status.status,...,field.latitude,field.longitude,field.altitude,
//!   field.position_covariance0..8,field.position_covariance_type`.
//!
//! Names are compared after dropping a leading `#`/`%`, a `field.` prefix, a ` [unit]` suffix
//! and case. Time: `timestamp`, `header.stamp`, `stamp` and ROS's `%time` are integer
//! nanoseconds; `t`, `time` and `seconds` are seconds; the fix's `t` is seconds either way.
//! Required: a time, `latitude`, `longitude`, `altitude` (degrees, metres above the ellipsoid).
//! Optional: `status` / `status.status` (NavSatStatus: −1 none, 0 fix, 1 SBAS, 2 GBAS),
//! `satellites`, `hdop`, `sigma_horizontal` + `sigma_vertical`, `position_covariance0..8` with
//! `position_covariance_type` (0 = unknown, ignored). Every malformed row is an error naming the
//! file and line; blank lines are skipped.

use std::path::Path;

use nalgebra::Matrix3;

use slam_gnss::{Accuracy, FixStatus, Geodetic, GnssFix};

use crate::error::{Error, Result};

/// Reads a csv of fixes (see the module docs).
pub fn read_fix_csv(path: impl AsRef<Path>) -> Result<Vec<GnssFix>> {
    let path = path.as_ref();
    let text = crate::text::read_utf8(path)?;
    parse_fix_csv(&text, path)
}

/// Parses the text of a csv of fixes; `path` names it in errors.
pub fn parse_fix_csv(text: &str, path: &Path) -> Result<Vec<GnssFix>> {
    let error = |line: usize, message: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(error(1, "empty file: no header".into()));
    };
    let columns = Columns::new(header).map_err(|r| error(1, r))?;
    lines
        .map(|(i, line)| columns.fix(line).map_err(|r| error(i + 1, r)))
        .collect()
}

/// How time is given.
#[derive(Debug, Clone, Copy)]
enum TimeUnit {
    Nanoseconds,
    Seconds,
}

/// The column index of each field.
#[derive(Debug)]
struct Columns {
    count: usize,
    time: (usize, TimeUnit),
    latitude: usize,
    longitude: usize,
    altitude: usize,
    status: Option<usize>,
    satellites: Option<usize>,
    hdop: Option<usize>,
    sigmas: Option<(usize, usize)>,
    covariance: Option<([usize; 9], Option<usize>)>,
}

/// A header cell without markers, prefix, unit and case.
fn normalise(cell: &str) -> String {
    let c = cell.trim();
    let c = c.split(" [").next().unwrap_or(c);
    let c = c.trim_start_matches(['#', '%']);
    let c = c.strip_prefix("field.").unwrap_or(c);
    c.trim().to_ascii_lowercase()
}

impl Columns {
    fn new(header: &str) -> std::result::Result<Self, String> {
        let raw: Vec<&str> = header.split(',').map(str::trim).collect();
        let names: Vec<String> = raw.iter().map(|c| normalise(c)).collect();
        let find = |name: &str| names.iter().position(|n| n == name);
        let time = ["timestamp", "header.stamp", "stamp"]
            .iter()
            .find_map(|n| find(n))
            .map(|i| (i, TimeUnit::Nanoseconds))
            .or_else(|| {
                raw.iter()
                    .position(|c| *c == "%time")
                    .map(|i| (i, TimeUnit::Nanoseconds))
            })
            .or_else(|| {
                ["t", "time", "seconds"]
                    .iter()
                    .find_map(|n| find(n))
                    .map(|i| (i, TimeUnit::Seconds))
            })
            .ok_or("no time column (timestamp, header.stamp, %time, t or time)")?;
        let required = |name: &str| find(name).ok_or(format!("no {name} column"));
        let covariance = (0..9)
            .map(|k| find(&format!("position_covariance{k}")))
            .collect::<Option<Vec<_>>>()
            .map(|v| {
                let mut idx = [0; 9];
                idx.copy_from_slice(&v);
                (idx, find("position_covariance_type"))
            });
        Ok(Self {
            count: names.len(),
            time,
            latitude: required("latitude")?,
            longitude: required("longitude")?,
            altitude: required("altitude")?,
            status: find("status.status").or_else(|| find("status")),
            satellites: find("satellites"),
            hdop: find("hdop"),
            sigmas: find("sigma_horizontal").zip(find("sigma_vertical")),
            covariance,
        })
    }

    fn fix(&self, line: &str) -> std::result::Result<GnssFix, String> {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != self.count {
            return Err(format!(
                "{} fields, the header has {}",
                cells.len(),
                self.count
            ));
        }
        let number = |i: usize| -> std::result::Result<f64, String> {
            let v: f64 = cells[i]
                .parse()
                .map_err(|_| format!("field {} = {:?} is not a number", i + 1, cells[i]))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("field {} = {} is not finite", i + 1, cells[i]))
            }
        };
        let (ti, unit) = self.time;
        let t = match unit {
            TimeUnit::Nanoseconds => {
                let ns: i64 = cells[ti]
                    .parse()
                    .map_err(|_| format!("timestamp {:?} is not integer nanoseconds", cells[ti]))?;
                ns as f64 * 1e-9
            }
            TimeUnit::Seconds => number(ti)?,
        };
        let position = Geodetic::from_degrees(
            number(self.latitude)?,
            number(self.longitude)?,
            number(self.altitude)?,
        )
        .map_err(|e| e.to_string())?;
        let status = match self.status {
            None => FixStatus::Fix,
            Some(i) => match cells[i].parse::<i32>() {
                Ok(-1) => FixStatus::NoFix,
                Ok(0) => FixStatus::Fix,
                Ok(1 | 2) => FixStatus::Differential,
                _ => return Err(format!("status {:?} is not -1, 0, 1 or 2", cells[i])),
            },
        };
        let satellites = match self.satellites {
            None => None,
            Some(i) => Some(
                cells[i]
                    .parse()
                    .map_err(|_| format!("satellites {:?} is not a count", cells[i]))?,
            ),
        };
        let accuracy = self.accuracy(&number)?;
        Ok(GnssFix {
            t,
            position,
            accuracy,
            status,
            satellites,
        })
    }

    fn accuracy(
        &self,
        number: &dyn Fn(usize) -> std::result::Result<f64, String>,
    ) -> std::result::Result<Accuracy, String> {
        if let Some((idx, kind)) = self.covariance {
            let known = match kind {
                Some(k) => number(k)? != 0.0,
                None => true,
            };
            if known {
                let mut c = Matrix3::zeros();
                for (k, &i) in idx.iter().enumerate() {
                    c[(k / 3, k % 3)] = number(i)?;
                }
                if (0..3).any(|d| c[(d, d)] < 0.0) {
                    return Err("negative variance in position_covariance".into());
                }
                return Ok(Accuracy::Covariance(c));
            }
        }
        if let Some((h, v)) = self.sigmas {
            let (horizontal, vertical) = (number(h)?, number(v)?);
            if horizontal < 0.0 || vertical < 0.0 {
                return Err(format!("negative sigma ({horizontal}, {vertical})"));
            }
            return Ok(Accuracy::Sigmas {
                horizontal,
                vertical,
            });
        }
        if let Some(i) = self.hdop {
            return Ok(Accuracy::Hdop(number(i)?));
        }
        Ok(Accuracy::Unknown)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<GnssFix>> {
        parse_fix_csv(text, Path::new("test.csv"))
    }

    #[test]
    fn slam_sim_layout() {
        let text = "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],sigma_horizontal [m],sigma_vertical [m]\n\
                    1403715273262142976,47.376887,8.547657,490.5,1,2\n\
                    1403715273462142976,47.3769,8.5477,491,1,2\n";
        let fixes = parse(text).unwrap();
        assert_eq!(fixes.len(), 2);
        assert!((fixes[1].t - fixes[0].t - 0.2).abs() < 1e-6);
        assert!((fixes[0].position.latitude_deg() - 47.376887).abs() < 1e-12);
        assert_eq!(
            fixes[0].accuracy,
            Accuracy::Sigmas {
                horizontal: 1.0,
                vertical: 2.0
            }
        );
    }

    #[test]
    fn ros_navsatfix_layout() {
        let cov: Vec<String> = (0..9)
            .map(|k| format!("field.position_covariance{k}"))
            .collect();
        let header = format!(
            "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.status.status,field.status.service,field.latitude,field.longitude,field.altitude,{},field.position_covariance_type",
            cov.join(",")
        );
        let row = |status: i32, kind: i32| {
            format!(
                "1500000000100000000,1,1500000000000000000,gps,{status},1,-33.8,151.2,58.0,0.25,0,0,0,0.25,0,0,0,4.0,{kind}"
            )
        };
        let text = format!("{header}\n{}\n{}\n", row(2, 2), row(-1, 0));
        let fixes = parse(&text).unwrap();
        // header.stamp wins over %time (the recording time).
        assert!((fixes[0].t - 1.5e9).abs() < 1e-6);
        assert_eq!(fixes[0].status, FixStatus::Differential);
        match fixes[0].accuracy {
            Accuracy::Covariance(c) => assert_eq!((c[(0, 0)], c[(2, 2)]), (0.25, 4.0)),
            other => panic!("{other:?}"),
        }
        assert_eq!(fixes[1].status, FixStatus::NoFix);
        assert_eq!(fixes[1].accuracy, Accuracy::Unknown);
    }

    #[test]
    fn malformed_rows_are_errors_with_the_line() {
        let header = "t,latitude,longitude,altitude,hdop\n";
        assert!(parse(&format!("{header}0.0,47,8,400,0.8\n")).is_ok());
        for (row, needle) in [
            ("0.1,91.0,8,400,0.8", "latitude"),
            ("0.1,NaN,8,400,0.8", "finite"),
            ("0.1,47,8,400", "fields"),
            ("0.1,47,x,400,0.8", "number"),
            ("inf,47,8,400,0.8", "finite"),
        ] {
            let e = parse(&format!("{header}0.0,47,8,400,0.8\n{row}\n")).unwrap_err();
            let text = e.to_string();
            assert!(
                text.contains("test.csv:3") && text.contains(needle),
                "{row}: {text}"
            );
        }
        assert!(parse("").is_err());
        assert!(parse("latitude,longitude,altitude\n1,2,3\n").is_err());
        assert!(read_fix_csv("/nonexistent.csv").is_err());
    }
}
