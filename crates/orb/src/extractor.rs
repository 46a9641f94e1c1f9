//! `OrbExtractor`: ORB-SLAM2's `ORBextractor` (pyramid, per-level quotas, FAST on 30-pixel
//! cells with threshold fallback, quadtree distribution, intensity-centroid orientation,
//! Gaussian blur and rBRIEF), levels optionally in parallel.

use crate::blur::{gaussian_7x7, gaussian_7x7_into};
use crate::descriptor::{Descriptor, describe};
use crate::distribute::{Corner, distribute};
use crate::error::{Error, Result};
use crate::fast::{detect_in, strength_map};
use crate::orientation::{HALF_PATCH_SIZE, Patch, ic_angle};
use crate::pyramid::{self, EDGE_THRESHOLD, Level};
use crate::view::GrayView;

/// Side of the square cells FAST runs in (ORB-SLAM2's `W`).
const CELL: f32 = 30.0;
/// Diameter of the patch of orientation and description (ORB-SLAM2's `PATCH_SIZE`).
const PATCH_SIZE: f32 = 31.0;
/// Largest offset of a rotated rBRIEF sample from its keypoint (radius 18.4, rounded).
const DESCRIPTOR_RADIUS: usize = 18;

thread_local! {
    /// The blurred level of the thread's last description, reused to spare an allocation and
    /// its zeroing per level (rayon workers each have their own).
    static BLURRED: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// When corners of the minimum FAST threshold are searched for and enter the quadtree.
///
/// ORB-SLAM2 searches every 30-pixel cell that has no corner at the initial threshold again at
/// the minimum threshold, and those weak corners compete in the quadtree like the others: in
/// textureless parts of the image a quadtree node holds nothing else, so its weak corner is
/// kept. On the 95 EuRoC V1_01 frames a third of the keypoints (386 of 1206) come from that
/// fallback, and only 40 % of them survive a consecutive-frame RANSAC check (81 % of the others).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Fallback {
    /// ORB-SLAM2's `ComputeKeyPointsOctTree`: every cell without a corner at the initial
    /// threshold is searched again at the minimum threshold.
    EmptyCells,
    /// A level keeps only corners of the initial threshold when they fill its quota after the
    /// quadtree; a level where they do not is detected as ORB-SLAM2 does it ([`EmptyCells`]).
    /// The minimum threshold remains the safety net of weakly textured images and small levels.
    /// On the EuRoC frames every level's strong corners fill its quota: 967 consecutive-frame
    /// RANSAC inliers per pair instead of 821 (OpenCV's ORB: 968), with 13 % instead of 19 % of
    /// a 64x48 grid occupied (OpenCV: 5 %), and a fifth less time.
    ///
    /// [`EmptyCells`]: Fallback::EmptyCells
    #[default]
    ShortLevels,
}

/// Parameters of ORB-SLAM2's extractor; `Default` is its EuRoC stereo setting (1200 / 1.2 / 8 /
/// 20 / 7) with the [`Fallback::ShortLevels`] policy, [`OrbConfig::orb_slam2`] the same with
/// ORB-SLAM2's exact [`Fallback::EmptyCells`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OrbConfig {
    /// Features wanted over all levels.
    pub n_features: usize,
    /// Scale between consecutive pyramid levels (> 1).
    pub scale_factor: f32,
    /// Number of pyramid levels (1..=32).
    pub n_levels: usize,
    /// FAST threshold tried first in every cell.
    pub ini_th_fast: u8,
    /// FAST threshold of the second try (see [`Fallback`]).
    pub min_th_fast: u8,
    /// Where the second try at `min_th_fast` happens.
    #[cfg_attr(feature = "serde", serde(default))]
    pub fallback: Fallback,
    /// Run the levels on rayon's pool (needs the `parallel` feature; same output either way).
    pub parallel: bool,
}

impl Default for OrbConfig {
    fn default() -> Self {
        Self {
            n_features: 1200,
            scale_factor: 1.2,
            n_levels: 8,
            ini_th_fast: 20,
            min_th_fast: 7,
            fallback: Fallback::ShortLevels,
            parallel: true,
        }
    }
}

impl OrbConfig {
    /// ORB-SLAM2's `ORBextractor` exactly (EuRoC setting, [`Fallback::EmptyCells`]): the
    /// keypoints its C++ code selects.
    pub fn orb_slam2() -> Self {
        Self {
            fallback: Fallback::EmptyCells,
            ..Self::default()
        }
    }
}

/// A keypoint in level-0 pixel coordinates, with OpenCV's `cv::KeyPoint` meaning of the fields.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KeyPoint {
    /// Column of the corner (level position times the level's scale).
    pub x: f32,
    /// Row of the corner.
    pub y: f32,
    /// Diameter of the described patch at level 0 (`trunc(31 * scale)`).
    pub size: f32,
    /// Orientation in degrees `[0, 360)`, y axis down (clockwise on screen).
    pub angle: f32,
    /// FAST score.
    pub response: f32,
    /// Pyramid level the corner was found on.
    pub octave: u32,
}

/// Keypoints and their descriptors (same order: level by level, each level in quadtree order).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Features {
    /// The keypoints.
    pub keypoints: Vec<KeyPoint>,
    /// `descriptors[i]` describes `keypoints[i]`.
    pub descriptors: Vec<Descriptor>,
}

impl Features {
    /// Number of keypoints.
    pub fn len(&self) -> usize {
        self.keypoints.len()
    }

    /// Whether there are no keypoints.
    pub fn is_empty(&self) -> bool {
        self.keypoints.is_empty()
    }

    /// Number of keypoints found on each of `n_levels` levels.
    pub fn per_level(&self, n_levels: usize) -> Vec<usize> {
        let mut counts = vec![0; n_levels];
        for k in &self.keypoints {
            if let Some(c) = counts.get_mut(k.octave as usize) {
                *c += 1;
            }
        }
        counts
    }
}

/// ORB feature extractor; build once, call [`OrbExtractor::extract`] per image.
#[derive(Debug, Clone)]
pub struct OrbExtractor {
    config: OrbConfig,
    scale_factors: Vec<f32>,
    inv_scale_factors: Vec<f32>,
    features_per_level: Vec<usize>,
    patch: Patch,
}

impl OrbExtractor {
    /// Validates `config` and precomputes the scales and per-level quotas.
    pub fn new(config: OrbConfig) -> Result<Self> {
        if !(config.scale_factor.is_finite() && config.scale_factor > 1.0) {
            return Err(Error::invalid(
                "scale_factor",
                config.scale_factor,
                "must be finite and > 1",
            ));
        }
        if !(1..=32).contains(&config.n_levels) {
            return Err(Error::invalid(
                "n_levels",
                config.n_levels,
                "must be in 1..=32",
            ));
        }
        let n = config.n_levels;
        let mut scale_factors = vec![1.0f32; n];
        for i in 1..n {
            scale_factors[i] = scale_factors[i - 1] * config.scale_factor;
        }
        let inv_scale_factors = scale_factors.iter().map(|s| 1.0 / s).collect();
        Ok(Self {
            features_per_level: quotas(config.n_features, config.scale_factor, n),
            config,
            scale_factors,
            inv_scale_factors,
            patch: Patch::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &OrbConfig {
        &self.config
    }

    /// Scale of each level relative to level 0 (`scale_factor^level`, in `f32` as ORB-SLAM2).
    pub fn scale_factors(&self) -> &[f32] {
        &self.scale_factors
    }

    /// Features wanted on each level (a geometric progression summing to `n_features`).
    pub fn features_per_level(&self) -> &[usize] {
        &self.features_per_level
    }

    /// Extracts features from an `image::GrayImage`.
    pub fn extract(&self, image: &image::GrayImage) -> Features {
        self.extract_view(&GrayView::from_image(image))
    }

    /// Extracts features from a borrowed gray image. Images too small for the 19-pixel
    /// margin, or without corners (constant), give an empty result.
    pub fn extract_view(&self, image: &GrayView<'_>) -> Features {
        let levels = pyramid::build(image, &self.inv_scale_factors);
        let per_level = self.map_levels(&levels);
        let total = per_level.iter().map(|(k, _)| k.len()).sum();
        let mut out = Features {
            keypoints: Vec::with_capacity(total),
            descriptors: Vec::with_capacity(total),
        };
        for (k, d) in per_level {
            out.keypoints.extend(k);
            out.descriptors.extend(d);
        }
        out
    }

    /// Descriptors of given keypoints (level-0 position, `octave`, `angle`), as
    /// `cv::ORB::compute` does with provided keypoints: the position is scaled to the level
    /// and rounded. `None` for keypoints whose pattern would leave the level.
    pub fn compute(&self, image: &GrayView<'_>, keypoints: &[KeyPoint]) -> Vec<Option<Descriptor>> {
        let levels = pyramid::build(image, &self.inv_scale_factors);
        let mut blurred: Vec<Option<Vec<u8>>> = vec![None; levels.len()];
        keypoints
            .iter()
            .map(|k| {
                let (li, centre) = self.locate(&levels, k, DESCRIPTOR_RADIUS)?;
                let b = blurred[li].get_or_insert_with(|| gaussian_7x7(&levels[li]));
                Some(describe(b, centre, levels[li].stride, k.angle))
            })
            .collect()
    }

    /// Orientations (degrees) of given keypoints by the intensity centroid on their level;
    /// `None` for keypoints whose patch would leave the level.
    pub fn orientations(&self, image: &GrayView<'_>, keypoints: &[KeyPoint]) -> Vec<Option<f32>> {
        let levels = pyramid::build(image, &self.inv_scale_factors);
        keypoints
            .iter()
            .map(|k| {
                let (li, centre) = self.locate(&levels, k, HALF_PATCH_SIZE)?;
                let (buf, _) = levels[li].padded();
                Some(ic_angle(buf, centre, levels[li].stride, &self.patch))
            })
            .collect()
    }

    /// Level and buffer index of a keypoint whose neighbourhood of `radius` fits its level.
    fn locate(&self, levels: &[Level], k: &KeyPoint, radius: usize) -> Option<(usize, usize)> {
        let li = k.octave as usize;
        let level = levels.get(li)?;
        let inv = self.inv_scale_factors[li];
        let x = (k.x * inv).round_ties_even();
        let y = (k.y * inv).round_ties_even();
        let r = radius as f32;
        let inside = x >= r && y >= r && x + r < level.width as f32 && y + r < level.height as f32;
        if !inside || !k.angle.is_finite() {
            return None;
        }
        let (_, origin) = level.padded();
        Some((li, origin + y as usize * level.stride + x as usize))
    }

    fn map_levels(&self, levels: &[Level]) -> Vec<(Vec<KeyPoint>, Vec<Descriptor>)> {
        let run = |(i, level): (usize, &Level)| self.process_level(level, i);
        #[cfg(feature = "parallel")]
        if self.config.parallel {
            use rayon::prelude::*;
            return levels.par_iter().enumerate().map(run).collect();
        }
        levels.iter().enumerate().map(run).collect()
    }

    /// Detection, distribution, orientation and description on one level.
    fn process_level(&self, level: &Level, index: usize) -> (Vec<KeyPoint>, Vec<Descriptor>) {
        let corners = self.detect(level, self.features_per_level[index]);
        if corners.is_empty() {
            return (Vec::new(), Vec::new());
        }
        let (buf, origin) = level.padded();
        let scale = self.scale_factors[index];
        let size = (PATCH_SIZE * scale) as i32 as f32;
        let mut keypoints = Vec::with_capacity(corners.len());
        let mut descriptors = Vec::with_capacity(corners.len());
        BLURRED.with_borrow_mut(|blurred| {
            gaussian_7x7_into(level, blurred);
            for &(x, y, response) in &corners {
                let centre = origin + y * level.stride + x;
                let angle = ic_angle(buf, centre, level.stride, &self.patch);
                descriptors.push(describe(blurred, centre, level.stride, angle));
                let (fx, fy) = (x as f32, y as f32);
                let (x0, y0) = if index == 0 {
                    (fx, fy)
                } else {
                    (fx * scale, fy * scale)
                };
                keypoints.push(KeyPoint {
                    x: x0,
                    y: y0,
                    size,
                    angle,
                    response,
                    octave: index as u32,
                });
            }
        });
        (keypoints, descriptors)
    }

    /// ORB-SLAM2's `ComputeKeyPointsOctTree` for one level: FAST per cell, then the quadtree,
    /// with the minimum threshold where [`Fallback`] says. Returns `(x, y, response)` in level
    /// pixel coordinates.
    fn detect(&self, level: &Level, wanted: usize) -> Vec<(usize, usize, f32)> {
        let Some(cells) = Cells::of(level) else {
            return Vec::new();
        };
        let (th_ini, th_min) = (self.config.ini_th_fast, self.config.min_th_fast);
        let mut kept = Vec::new();
        if self.config.fallback == Fallback::ShortLevels {
            kept = cells.distribute(cells.corners(level, th_ini, None), wanted);
        }
        if kept.len() < wanted {
            kept = cells.distribute(cells.corners(level, th_ini, Some(th_min)), wanted);
        }
        kept.into_iter()
            .map(|c| {
                (
                    c.x as usize + cells.min_x,
                    c.y as usize + cells.min_y,
                    c.response,
                )
            })
            .collect()
    }
}

/// ORB-SLAM2's cell layout of a level: the detection area inside the 16-pixel border (19 minus
/// FAST's radius 3), cut into cells of about [`CELL`] pixels that overlap by 6 pixels.
struct Cells {
    min_x: usize,
    min_y: usize,
    max_x: usize,
    max_y: usize,
    n_cols: usize,
    n_rows: usize,
    w_cell: usize,
    h_cell: usize,
}

impl Cells {
    /// `None` when the level is too small for any cell.
    fn of(level: &Level) -> Option<Self> {
        let border = EDGE_THRESHOLD - 3;
        let (min_x, min_y) = (border, border);
        let (max_x, max_y) = (
            (level.width + 3).saturating_sub(EDGE_THRESHOLD),
            (level.height + 3).saturating_sub(EDGE_THRESHOLD),
        );
        // FAST needs 3 pixels around every tested pixel: at least 7 pixels per side.
        if max_x < min_x + 7 || max_y < min_y + 7 {
            return None;
        }
        let (width, height) = ((max_x - min_x) as f32, (max_y - min_y) as f32);
        let n_cols = ((width / CELL) as usize).max(1);
        let n_rows = ((height / CELL) as usize).max(1);
        Some(Self {
            min_x,
            min_y,
            max_x,
            max_y,
            n_cols,
            n_rows,
            w_cell: (width / n_cols as f32).ceil() as usize,
            h_cell: (height / n_rows as f32).ceil() as usize,
        })
    }

    /// FAST corners of every cell at `th_ini`, and at `th_min` in the cells where `th_ini`
    /// found none (when given), in the coordinates of the detection area.
    fn corners(&self, level: &Level, th_ini: u8, th_min: Option<u8>) -> Vec<Corner> {
        let (min_x, max_x, min_y, max_y) = (self.min_x, self.max_x, self.min_y, self.max_y);
        let (buf, origin) = level.padded();
        let floor = th_min.map_or(th_ini, |t| t.min(th_ini));
        // One strength map of the level serves both thresholds of every cell: FAST with
        // non-maximum suppression at a threshold only looks at strengths above it.
        let map = strength_map(
            buf,
            origin,
            level.stride,
            (min_x + 3, max_x - 3),
            (min_y + 3, max_y - 3),
            floor,
        );
        let maxima = map.maxima(floor);

        let mut corners = Vec::new();
        let mut cell = Vec::new();
        for i in 0..self.n_rows {
            let ini_y = min_y + i * self.h_cell;
            if ini_y + 3 >= max_y {
                continue;
            }
            let end_y = (ini_y + self.h_cell + 6).min(max_y);
            for j in 0..self.n_cols {
                let ini_x = min_x + j * self.w_cell;
                if ini_x + 6 >= max_x {
                    continue;
                }
                let end_x = (ini_x + self.w_cell + 6).min(max_x);
                if end_x < ini_x + 7 || end_y < ini_y + 7 {
                    continue;
                }
                cell.clear();
                let (xr, yr) = ((ini_x + 3, end_x - 3), (ini_y + 3, end_y - 3));
                detect_in(&map, &maxima, xr, yr, th_ini, &mut cell);
                if let Some(t) = th_min.filter(|_| cell.is_empty()) {
                    detect_in(&map, &maxima, xr, yr, t, &mut cell);
                }
                corners.extend(cell.iter().map(|&(x, y, r)| Corner {
                    x: (x - min_x) as f32,
                    y: (y - min_y) as f32,
                    response: f32::from(r),
                }));
            }
        }
        corners
    }

    /// The quadtree over the detection area.
    fn distribute(&self, corners: Vec<Corner>, wanted: usize) -> Vec<Corner> {
        let (w, h) = (self.max_x - self.min_x, self.max_y - self.min_y);
        distribute(corners, w as i32, h as i32, wanted)
    }
}

/// ORB-SLAM2's per-level feature quotas: a geometric progression of ratio `1 / scale_factor`
/// rounded per level, the last level taking the remainder (all in `f32` as the original).
fn quotas(n_features: usize, scale_factor: f32, n_levels: usize) -> Vec<usize> {
    let factor = 1.0 / scale_factor;
    let mut desired =
        n_features as f32 * (1.0 - factor) / (1.0 - f64::from(factor).powf(n_levels as f64) as f32);
    let mut out = Vec::with_capacity(n_levels);
    let mut sum = 0usize;
    for _ in 0..n_levels - 1 {
        let q = desired.round_ties_even().max(0.0) as usize;
        out.push(q);
        sum += q;
        desired *= factor;
    }
    out.push(n_features.saturating_sub(sum));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotas_of_the_euroc_setting() {
        let q = quotas(1200, 1.2, 8);
        assert_eq!(q.iter().sum::<usize>(), 1200);
        // 1200 * (1 - 1/1.2) / (1 - 1.2^-8) = 260.6, then / 1.2 per level
        assert_eq!(q, vec![261, 217, 181, 151, 126, 105, 87, 72]);
    }

    #[test]
    fn rejects_bad_parameters() {
        for (s, n) in [(1.0, 8), (f32::NAN, 8), (1.2, 0), (1.2, 33)] {
            let c = OrbConfig {
                scale_factor: s,
                n_levels: n,
                ..OrbConfig::default()
            };
            assert!(OrbExtractor::new(c).is_err());
        }
    }
}
