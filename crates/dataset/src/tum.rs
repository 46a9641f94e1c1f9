//! TUM RGB-D datasets: `rgb.txt`, `depth.txt` (`stamp path` rows), `groundtruth.txt` (TUM
//! trajectory), `accelerometer.txt` (`stamp ax ay az`), and the association of colour and depth
//! images as TUM's `associate.py` does it.
//!
//! What a bad file does: `rgb.txt` and `depth.txt` are indexes, and any bad row (a wrong
//! field count, a stamp that is not a finite number or not after the previous one, bytes that
//! are not UTF-8) refuses the sequence with the file, line and value. The images are read
//! when loaded: a missing or corrupt one, a colour image that is not 8-bit or a depth image
//! that is not 16-bit is that frame's error (a runner skips the frame and goes on).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::image_file;
use crate::text::{Monotonic, Separator, TextFile};
use crate::trajectory::{Trajectory, TrajectoryFormat};

/// Depth PNG units per metre: a 16-bit value of 5000 is 1 m; 0 means no depth.
pub const DEPTH_SCALE: f64 = 5000.0;

/// `associate.py`'s default tolerance, seconds.
pub const DEFAULT_MAX_DIFFERENCE: f64 = 0.02;

/// One row of `rgb.txt` or `depth.txt`.
#[derive(Debug, Clone, PartialEq)]
pub struct StampedImage {
    /// Stamp in seconds, as written.
    pub stamp: f64,
    /// The image file (relative paths resolved against the dataset folder).
    pub path: PathBuf,
    /// The 1-based line that lists it.
    pub line: usize,
}

impl StampedImage {
    /// Decodes an 8-bit (gray or colour) image as 8-bit RGB.
    pub fn load_rgb(&self) -> Result<image::RgbImage> {
        let image = image_file::decode(&self.path, image_file::EIGHT_BIT, "8-bit colour")?;
        Ok(image.into_rgb8())
    }

    /// Decodes a 16-bit depth image into metres (`value / 5000`, 0 where there is no depth):
    /// `(width, height, row-major depths)`.
    pub fn load_depth(&self) -> Result<(u32, u32, Vec<f32>)> {
        let image = image_file::decode(&self.path, image_file::DEPTH_16, "16-bit depth")?;
        let img = image.into_luma16();
        let depth = img
            .as_raw()
            .iter()
            .map(|&v| (f64::from(v) / DEPTH_SCALE) as f32)
            .collect();
        Ok((img.width(), img.height(), depth))
    }
}

/// One accelerometer row (the Kinect's, in its own frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelSample {
    /// Stamp in seconds.
    pub stamp: f64,
    /// Acceleration, m/s².
    pub accel: Vector3<f64>,
}

/// A colour image and the depth image associated with it.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbdPair<'a> {
    /// The colour image.
    pub rgb: &'a StampedImage,
    /// The depth image.
    pub depth: &'a StampedImage,
}

/// An opened TUM RGB-D sequence.
#[derive(Debug, Clone)]
pub struct TumRgbd {
    /// The sequence folder.
    pub root: PathBuf,
    /// `rgb.txt`, in time order (the images are checked when loaded).
    pub rgb: Vec<StampedImage>,
    /// `depth.txt`, in time order (the images are checked when loaded).
    pub depth: Vec<StampedImage>,
    /// `groundtruth.txt`, when present.
    pub ground_truth: Option<Trajectory>,
    /// `accelerometer.txt`, when present.
    pub accelerometer: Option<Vec<AccelSample>>,
}

impl TumRgbd {
    /// Opens a sequence folder; `rgb.txt` and `depth.txt` are required (see the module docs for
    /// what a bad row or image does).
    pub fn open(root: impl AsRef<Path>) -> Result<Self> {
        let root = root.as_ref().to_path_buf();
        let rgb = read_list(&root, "rgb.txt")?;
        let depth = read_list(&root, "depth.txt")?;
        let gt = root.join("groundtruth.txt");
        let ground_truth = gt
            .is_file()
            .then(|| Trajectory::read(&gt, TrajectoryFormat::Tum))
            .transpose()?;
        let acc = root.join("accelerometer.txt");
        let accelerometer = acc
            .is_file()
            .then(|| read_accelerometer(&acc))
            .transpose()?;
        Ok(Self {
            root,
            rgb,
            depth,
            ground_truth,
            accelerometer,
        })
    }

    /// Colour/depth pairs as `associate.py` finds them: all pairs with
    /// `|t_rgb - (t_depth + offset)| < max_difference`, taken greedily by increasing
    /// difference, each image used at most once; returned in colour-stamp order.
    pub fn associate(&self, max_difference: f64, offset: f64) -> Vec<RgbdPair<'_>> {
        let rgb: Vec<f64> = self.rgb.iter().map(|i| i.stamp).collect();
        let depth: Vec<f64> = self.depth.iter().map(|i| i.stamp).collect();
        associate_nearest(&rgb, &depth, max_difference, offset)
            .into_iter()
            .map(|(i, j)| RgbdPair {
                rgb: &self.rgb[i],
                depth: &self.depth[j],
            })
            .collect()
    }
}

/// `associate.py` on two increasing stamp lists: index pairs `(i, j)` in increasing `i`.
pub fn associate_nearest(
    first: &[f64],
    second: &[f64],
    max_difference: f64,
    offset: f64,
) -> Vec<(usize, usize)> {
    // The candidates within the tolerance; both lists are sorted, so for each `a` they form a
    // window of `second` that only moves forward.
    let mut candidates = Vec::new();
    let mut start = 0;
    for (i, &a) in first.iter().enumerate() {
        while start < second.len() && a - (second[start] + offset) >= max_difference {
            start += 1;
        }
        for (j, &b) in second.iter().enumerate().skip(start) {
            let diff = (a - (b + offset)).abs();
            if b + offset - a >= max_difference {
                break;
            }
            if diff < max_difference {
                candidates.push((diff, i, j));
            }
        }
    }
    // associate.py sorts (diff, a, b) tuples; with sorted lists the indices order as the stamps.
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut first_used = vec![false; first.len()];
    let mut second_used = vec![false; second.len()];
    let mut matches = Vec::new();
    for (_, i, j) in candidates {
        if !first_used[i] && !second_used[j] {
            first_used[i] = true;
            second_used[j] = true;
            matches.push((i, j));
        }
    }
    matches.sort_unstable();
    matches
}

fn read_list(root: &Path, name: &str) -> Result<Vec<StampedImage>> {
    let path = root.join(name);
    if !path.is_file() {
        return Err(Error::Missing {
            path,
            what: "TUM image list",
        });
    }
    TextFile::read(&path)?.stamped_rows(
        Separator::Whitespace,
        (2, 2),
        Monotonic::strict(),
        |row| row.f64(0),
        |row, stamp| {
            Ok(StampedImage {
                stamp,
                path: root.join(row.field(1)?),
                line: row.line,
            })
        },
    )
}

fn read_accelerometer(path: &Path) -> Result<Vec<AccelSample>> {
    TextFile::read(path)?.stamped_rows(
        Separator::Whitespace,
        (4, 4),
        Monotonic::strict(),
        |row| row.f64(0),
        |row, stamp| {
            Ok(AccelSample {
                stamp,
                accel: row.vector3(1)?,
            })
        },
    )
}
