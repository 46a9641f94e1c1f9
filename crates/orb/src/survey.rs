//! An extraction survey: features extracted from a list of images, each extraction timed
//! (decoding excluded), with the keypoints per level; a picture of the keypoints; and the
//! export of keypoints and descriptors. With the `serde` feature the survey serializes to the
//! keys of the workspace's `orb_extract` example's `--json`.

use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use image::{GrayImage, Rgb, RgbImage};

use crate::error::Result;
use crate::extractor::Features;
use crate::images::load_gray;

/// One image of a survey.
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyedImage {
    /// The file.
    pub path: PathBuf,
    /// The extraction's wall time, milliseconds.
    pub ms: f64,
    /// Keypoints found.
    pub keypoints: usize,
    /// Keypoints found on each pyramid level.
    pub per_level: Vec<usize>,
}

/// Features of a list of images, each extraction timed.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// The images, in the order given.
    pub images: Vec<SurveyedImage>,
    /// Threads the extractions ran on.
    pub threads: usize,
}

/// Extracts the features of every image of `paths` with `extract` (timed: decoding is not),
/// counting them on `n_levels` levels, and hands each image's index, path, pixels and
/// features to `visit`.
pub fn survey(
    paths: &[PathBuf],
    n_levels: usize,
    threads: usize,
    extract: impl Fn(&GrayImage) -> Features,
    mut visit: impl FnMut(usize, &Path, &GrayImage, &Features) -> Result<()>,
) -> Result<Survey> {
    let mut images = Vec::with_capacity(paths.len());
    for (index, path) in paths.iter().enumerate() {
        let img = load_gray(path)?;
        let start = Instant::now();
        let features = extract(&img);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        visit(index, path, &img, &features)?;
        images.push(SurveyedImage {
            path: path.clone(),
            ms,
            keypoints: features.len(),
            per_level: features.per_level(n_levels),
        });
    }
    Ok(Survey { images, threads })
}

impl Survey {
    /// The median extraction time, ms (the mean of the middle two for an even count; 0 without
    /// images).
    pub fn median_ms(&self) -> f64 {
        let mut ms: Vec<f64> = self.images.iter().map(|i| i.ms).collect();
        ms.sort_by(f64::total_cmp);
        match ms.len() {
            0 => 0.0,
            n if n % 2 == 1 => ms[n / 2],
            n => 0.5 * (ms[n / 2 - 1] + ms[n / 2]),
        }
    }

    /// The shortest extraction time, ms (0 without images).
    pub fn min_ms(&self) -> f64 {
        let min = self.images.iter().map(|i| i.ms).min_by(f64::total_cmp);
        min.unwrap_or(0.0)
    }

    /// Keypoints per image on average.
    pub fn mean_keypoints(&self) -> f64 {
        let total: usize = self.images.iter().map(|i| i.keypoints).sum();
        total as f64 / self.images.len() as f64
    }
}

impl fmt::Display for Survey {
    /// One line per image (name, time, keypoints, per level), then the summary line.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for i in &self.images {
            let name = i.path.file_name().map_or_else(
                || i.path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            writeln!(
                f,
                "{name}  {:7.2} ms  {:5} keypoints  per level {:?}",
                i.ms, i.keypoints, i.per_level
            )?;
        }
        write!(
            f,
            "{} images, extraction median {:.2} ms, min {:.2} ms, {:.1} keypoints on average, {} thread(s)",
            self.images.len(),
            self.median_ms(),
            self.min_ms(),
            self.mean_keypoints(),
            self.threads
        )
    }
}

/// The colour of each pyramid level in [`draw_keypoints`].
const LEVEL_COLOURS: [[u8; 3]; 8] = [
    [255, 60, 60],
    [255, 160, 0],
    [240, 240, 0],
    [60, 220, 60],
    [0, 200, 255],
    [60, 100, 255],
    [190, 80, 255],
    [255, 80, 200],
];

/// The image in gray with each keypoint as a circle of its patch size (colour by level) and a
/// radius along its orientation.
pub fn draw_keypoints(img: &GrayImage, features: &Features) -> RgbImage {
    let mut rgb = RgbImage::from_fn(img.width(), img.height(), |x, y| {
        let v = img.get_pixel(x, y)[0];
        Rgb([v, v, v])
    });
    let mut plot = |x: f32, y: f32, c: [u8; 3]| {
        let (xi, yi) = (x.round() as i64, y.round() as i64);
        if xi >= 0 && yi >= 0 && xi < i64::from(rgb.width()) && yi < i64::from(rgb.height()) {
            rgb.put_pixel(xi as u32, yi as u32, Rgb(c));
        }
    };
    for k in &features.keypoints {
        let c = LEVEL_COLOURS[k.octave as usize % LEVEL_COLOURS.len()];
        let r = k.size / 2.0;
        let steps = (r * 8.0).ceil().max(16.0) as usize;
        for s in 0..steps {
            let t = s as f32 / steps as f32 * std::f32::consts::TAU;
            plot(k.x + r * t.cos(), k.y + r * t.sin(), c);
        }
        let (dx, dy) = (k.angle.to_radians().cos(), k.angle.to_radians().sin());
        for s in 0..=(r.ceil() as usize) {
            plot(k.x + dx * s as f32, k.y + dy * s as f32, c);
        }
    }
    rgb
}

/// Saves [`draw_keypoints`]'s picture to `out` (PNG unless its extension says otherwise).
pub fn save_keypoints(img: &GrayImage, features: &Features, out: &Path) -> Result<()> {
    draw_keypoints(img, features)
        .save(out)
        .map_err(|e| crate::Error::Io {
            path: out.display().to_string(),
            message: e.to_string(),
        })
}

/// The features of one image as exported: keypoints as `[x, y, angle, octave, response]`,
/// descriptors in hex.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ExportedFeatures {
    /// The image file.
    pub path: String,
    /// `[x, y, angle, octave, response]` per keypoint.
    pub keypoints: Vec<(f32, f32, f32, u32, f32)>,
    /// Each descriptor's 32 bytes in hex.
    pub descriptors: Vec<String>,
}

impl ExportedFeatures {
    /// The export of `features` found in the image at `path`.
    pub fn new(path: &Path, features: &Features) -> Self {
        Self {
            path: path.display().to_string(),
            keypoints: features
                .keypoints
                .iter()
                .map(|k| (k.x, k.y, k.angle, k.octave, k.response))
                .collect(),
            descriptors: features
                .descriptors
                .iter()
                .map(|d| d.iter().map(|b| format!("{b:02x}")).collect())
                .collect(),
        }
    }
}

#[cfg(feature = "serde")]
mod serialize {
    use serde::{Serialize, Serializer};

    use super::Survey;

    /// What a survey serializes to.
    #[derive(Serialize)]
    struct Figures {
        images: usize,
        median_ms: f64,
        min_ms: f64,
        mean_keypoints: f64,
        threads: usize,
    }

    impl Serialize for Survey {
        /// The image count, the median and shortest time, the mean keypoints and the threads.
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let figures = Figures {
                images: self.images.len(),
                median_ms: self.median_ms(),
                min_ms: self.min_ms(),
                mean_keypoints: self.mean_keypoints(),
                threads: self.threads,
            };
            figures.serialize(serializer)
        }
    }
}
