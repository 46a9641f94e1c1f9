//! Trajectory files: TUM (`stamp x y z qx qy qz qw`, seconds), EuRoC csv (`ns, x, y, z, qw, qx,
//! qy, qz[, …]`, as `state_groundtruth_estimate0/data.csv`; the stamp may carry a decimal
//! fraction of a nanosecond) and KITTI (the 12 numbers of the top
//! 3x4 block of `T_wc`, row major, no stamps).
//!
//! Stamps are kept as `f64` seconds because that is what evaluation compares, and EuRoC's
//! nanoseconds are converted exactly the way evo does (`ns as f64 / 1e9`), so associations agree.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use slam_optim::lie::{Se3, So3};

use crate::error::{Error, Result};
use crate::text::{Monotonic, Row, Separator, TextFile};

/// Poses `T_wb` (body or camera in the world), with stamps unless read from a KITTI file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Stamps in seconds, non-decreasing (a stamp may repeat), one per pose; `None` for KITTI
    /// files.
    pub stamps: Option<Vec<f64>>,
    /// The poses.
    pub poses: Vec<Se3>,
}

/// A trajectory file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum TrajectoryFormat {
    /// `stamp tx ty tz qx qy qz qw`, space separated, stamp in seconds.
    Tum,
    /// `stamp_ns,tx,ty,tz,qw,qx,qy,qz` and optionally more columns (velocity, biases).
    Euroc,
    /// `r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz`, space separated, no stamps.
    Kitti,
}

impl std::str::FromStr for TrajectoryFormat {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "tum" => Ok(Self::Tum),
            "euroc" | "csv" => Ok(Self::Euroc),
            "kitti" => Ok(Self::Kitti),
            other => Err(format!("unknown format {other:?} (tum, euroc, kitti)")),
        }
    }
}

impl TrajectoryFormat {
    /// Guesses the format from the first data row: commas mean EuRoC, 12 fields KITTI, 8 TUM.
    pub fn guess(path: impl AsRef<Path>) -> Result<Self> {
        let file = TextFile::read(path.as_ref())?;
        let Some(row) = file.rows(Separator::Whitespace).next() else {
            return Err(Error::Parse {
                path: file.path.clone(),
                line: 1,
                message: "no data rows to guess the format from".into(),
            });
        };
        if row.fields.iter().any(|f| f.contains(',')) {
            return Ok(Self::Euroc);
        }
        match row.fields.len() {
            8 => Ok(Self::Tum),
            12 => Ok(Self::Kitti),
            n => Err(row.error(format!(
                "cannot guess the format from {n} fields (TUM has 8, KITTI 12, EuRoC is csv)"
            ))),
        }
    }
}

impl Trajectory {
    /// A stamped trajectory; `None` when the lengths differ, a stamp is not finite or a stamp
    /// is before its predecessor (equal stamps are kept, as evo keeps them).
    pub fn stamped(stamps: Vec<f64>, poses: Vec<Se3>) -> Option<Self> {
        let ordered = stamps.windows(2).all(|w| w[0] <= w[1]);
        let finite = stamps.iter().all(|s| s.is_finite());
        (stamps.len() == poses.len() && ordered && finite).then_some(Self {
            stamps: Some(stamps),
            poses,
        })
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// True without poses.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Reads a trajectory file; stamps must not decrease (a repeated stamp is kept), numbers be
    /// finite and
    /// quaternions non-zero. An empty file gives an empty trajectory.
    pub fn read(path: impl AsRef<Path>, format: TrajectoryFormat) -> Result<Self> {
        let file = TextFile::read(path.as_ref())?;
        match format {
            TrajectoryFormat::Tum => read_stamped(
                &file,
                Separator::Whitespace,
                (8, 8),
                |row| row.f64(0),
                [7, 4, 5, 6],
            ),
            TrajectoryFormat::Euroc => read_stamped(
                &file,
                Separator::Comma,
                (8, usize::MAX),
                |row| Ok(row.nanoseconds(0)? as f64 / 1e9),
                [4, 5, 6, 7],
            ),
            TrajectoryFormat::Kitti => {
                let mut poses = Vec::new();
                for row in file.rows(Separator::Whitespace) {
                    row.expect_fields(12, 12)?;
                    let v = |r: usize, c: usize| row.f64(4 * r + c);
                    let mut m = Matrix3::zeros();
                    for r in 0..3 {
                        for c in 0..3 {
                            m[(r, c)] = v(r, c)?;
                        }
                    }
                    let t = Vector3::new(v(0, 3)?, v(1, 3)?, v(2, 3)?);
                    poses.push(Se3::new(So3::from_matrix(&m), t));
                }
                Ok(Self {
                    stamps: None,
                    poses,
                })
            }
        }
    }

    /// Writes the trajectory; numbers use the shortest representation that reads back exactly
    /// (EuRoC stamps are rounded to whole nanoseconds). TUM and EuRoC need stamps.
    pub fn write(&self, path: impl AsRef<Path>, format: TrajectoryFormat) -> Result<()> {
        let path = path.as_ref();
        let mut out = String::with_capacity(self.len() * 120);
        let stamps = match (format, &self.stamps) {
            (TrajectoryFormat::Kitti, _) => None,
            (_, Some(s)) => Some(s),
            (_, None) => {
                return Err(Error::MissingStamps {
                    path: path.to_path_buf(),
                    format: if format == TrajectoryFormat::Tum {
                        "TUM"
                    } else {
                        "EuRoC"
                    },
                });
            }
        };
        if format == TrajectoryFormat::Euroc {
            out.push_str("#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z []\n");
        }
        for (i, p) in self.poses.iter().enumerate() {
            let t = p.translation;
            let q = p.rotation.quaternion();
            let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
            let (w, x, y, z) = (sign * q.w, sign * q.i, sign * q.j, sign * q.k);
            let _ = match format {
                TrajectoryFormat::Tum => writeln!(
                    out,
                    "{} {} {} {} {x} {y} {z} {w}",
                    stamps.map_or(0.0, |s| s[i]),
                    t.x,
                    t.y,
                    t.z
                ),
                TrajectoryFormat::Euroc => writeln!(
                    out,
                    "{},{},{},{},{w},{x},{y},{z}",
                    stamps.map_or(0, |s| (s[i] * 1e9).round() as i64),
                    t.x,
                    t.y,
                    t.z
                ),
                TrajectoryFormat::Kitti => {
                    let m = p.rotation.matrix();
                    let row =
                        |r: usize| format!("{} {} {} {}", m[(r, 0)], m[(r, 1)], m[(r, 2)], t[r]);
                    writeln!(out, "{} {} {}", row(0), row(1), row(2))
                }
            };
        }
        std::fs::write(path, out).map_err(Error::io(path))
    }
}

/// Reads rows of `stamp tx ty tz` and a quaternion whose `w, x, y, z` stand in the fields
/// `quaternion`, with `fields` fields and non-decreasing stamps.
fn read_stamped(
    file: &TextFile,
    separator: Separator,
    fields: (usize, usize),
    stamp: impl Fn(&Row<'_>) -> Result<f64>,
    quaternion: [usize; 4],
) -> Result<Trajectory> {
    let rows = file.stamped_rows(
        separator,
        fields,
        Monotonic::non_decreasing(),
        stamp,
        |row, stamp| {
            let t = row.vector3(1)?;
            let [w, x, y, z] = quaternion.map(|i| row.f64(i));
            let r = So3::from_wxyz(w?, x?, y?, z?).ok_or_else(|| row.error("zero quaternion"))?;
            Ok((stamp, Se3::new(r, t)))
        },
    )?;
    let (stamps, poses) = rows.into_iter().unzip();
    Ok(Trajectory {
        stamps: Some(stamps),
        poses,
    })
}
