//! Dataset writers: EuRoC's ASL layout and TUM's RGB-D layout.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so the files hold the exact
//! simulated values and the same scenario always gives the same bytes.

mod euroc;
mod report;
mod tum;

use std::io::Write;
use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use nalgebra::{Isometry3, UnitQuaternion};

pub use report::{Presets, WriteReport, write_preset, write_scenario};
pub use tum::DEPTH_SCALE;

use crate::error::{Error, Result};
use crate::scenario::{Frame, Imaging, Simulation};

/// What a writer produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Summary {
    /// Camera frames (a stereo pair counts once).
    pub frames: usize,
    /// Images written.
    pub images: usize,
    /// IMU samples.
    pub imu_samples: usize,
    /// GPS fixes.
    pub gps_fixes: usize,
    /// Bytes written.
    pub bytes: u64,
}

/// Writes `sim` in the layout of its imaging sensor (stereo: EuRoC under `dir/mav0`; RGB-D:
/// TUM in `dir`), calling `progress(done, total)` after each frame.
pub fn write(
    sim: &Simulation,
    dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Summary> {
    match &sim.scenario.imaging {
        Imaging::Stereo(rig) => euroc::write_euroc(sim, rig, dir, progress),
        Imaging::Rgbd(cam) => tum::write_tum(sim, cam, dir, progress),
    }
}

pub(crate) fn create_dir(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

pub(crate) fn write_file(path: &Path, bytes: &[u8], summary: &mut Summary) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::create(path).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    summary.bytes += bytes.len() as u64;
    Ok(())
}

/// A PNG in memory of an image of `(width, height)`; `color` is L8, L16 (big-endian samples, as
/// PNG stores them) or Rgb8.
pub(crate) fn png(
    (width, height): (u32, u32),
    data: &[u8],
    color: image::ExtendedColorType,
    path: &Path,
) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Sub)
        .write_image(data, width, height, color)
        .map_err(|source| Error::Image {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(out)
}

/// Renders frames in batches (in parallel when enabled), hands each to `sink` in order.
pub(crate) fn for_each_frame<T: Send>(
    sim: &Simulation,
    encode: impl Fn(Frame) -> Result<T> + Sync,
    mut sink: impl FnMut(usize, T) -> Result<()>,
) -> Result<()> {
    let total = sim.camera_stamps.len();
    #[cfg(feature = "parallel")]
    let batch = 2 * rayon::current_num_threads();
    #[cfg(not(feature = "parallel"))]
    let batch = 1;
    let one = |i: usize| -> Result<T> {
        // Indices come from 0..total, so the frame exists.
        let frame = sim.frame(i).ok_or(Error::InvalidConfig {
            what: "frame index",
            value: i.to_string(),
        })?;
        encode(frame)
    };
    let mut start = 0;
    while start < total {
        let end = (start + batch).min(total);
        #[cfg(feature = "parallel")]
        let done: Vec<Result<T>> = {
            use rayon::prelude::*;
            (start..end).into_par_iter().map(one).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let done: Vec<Result<T>> = (start..end).map(one).collect();
        for (i, r) in (start..end).zip(done) {
            sink(i, r?)?;
        }
        start = end;
    }
    Ok(())
}

/// Rotation with a non-negative scalar part, so that files never flip signs arbitrarily.
pub(crate) fn canonical(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.w, s * q.i, s * q.j, s * q.k]
}

/// The 16 numbers of a 4x4 homogeneous transform, row major.
pub(crate) fn matrix_rows(t: &Isometry3<f64>) -> [f64; 16] {
    let m = t.to_homogeneous();
    std::array::from_fn(|i| m[(i / 4, i % 4)])
}
