//! Procedural "dead leaves" textures with a mip pyramid for anti-aliased sampling.
//!
//! Dead leaves (overlapping random discs and rotated rectangles whose sizes follow a `r⁻³` power
//! law) is the classic model of natural-image statistics: it is scale invariant, so the image has
//! sharp corners at every distance, which is what a corner detector needs. The texture wraps
//! around (shapes are painted toroidally) so that a large quad can repeat it without a seam.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::rng::{Stream, rng};

/// How a texture is generated.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TextureKind {
    /// Dead leaves: random discs and rectangles of random grey levels, plus fine noise.
    DeadLeaves {
        /// Smallest shape radius, texels.
        min_radius: f64,
        /// Largest shape radius as a fraction of the texture's smaller side.
        max_radius_fraction: f64,
        /// Expected number of shape layers over each texel (coverage), e.g. 3.
        coverage: f64,
        /// Standard deviation of the per-texel noise, in albedo units (0..1).
        noise: f64,
    },
    /// An almost uniform surface (a smooth gradient and faint noise): a low-texture region on
    /// purpose, where a feature tracker finds nothing.
    Plain {
        /// Mean albedo, 0..1.
        albedo: f64,
        /// Standard deviation of the per-texel noise.
        noise: f64,
    },
}

impl TextureKind {
    /// The default dead-leaves parameters: shapes from 1.5 texels to a fifth of the texture.
    pub fn dead_leaves() -> Self {
        TextureKind::DeadLeaves {
            min_radius: 1.5,
            max_radius_fraction: 0.2,
            coverage: 3.0,
            noise: 0.02,
        }
    }
}

/// A grey texture (albedo in 0..1, stored as 8-bit: a quarter of the memory traffic of `f32`,
/// which is what the renderer's texture fetches are bound by) with its mip pyramid
/// (level 0 = full resolution).
#[derive(Debug, Clone)]
pub struct Texture {
    levels: Vec<Level>,
}

/// One mip level, row major with one extra column and row that repeat the first ones, so that
/// the four texels of a bilinear lookup are always two adjacent pairs of two adjacent rows,
/// wrap-around included: no branch on where the lookup falls.
#[derive(Debug, Clone)]
struct Level {
    width: usize,
    height: usize,
    /// Albedo times 255, `(width + 1) x (height + 1)` row major.
    texels: Vec<u8>,
}

/// Fractional bits of the texel coordinates in [`Texture::sample`]: 1/4096 texel, far below
/// what an 8-bit blend resolves.
const FIXED_BITS: u32 = 12;
const FIXED_ONE: i64 = 1 << FIXED_BITS;

/// `i mod n` in `0..n`; the division only runs when `i` is outside the first two periods (a
/// repeating texture is read at most a few periods past its origin).
#[inline]
fn wrap(i: i64, n: usize) -> usize {
    let n_i = n as i64;
    if i >= 0 && i < n_i {
        i as usize
    } else if i >= n_i && i < 2 * n_i {
        (i - n_i) as usize
    } else {
        i.rem_euclid(n_i) as usize
    }
}

/// log2 accurate to about 0.01 (mip-level blending weights need no more), without libm.
#[inline]
fn approx_log2(x: f64) -> f64 {
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000) - 1.0;
    exponent as f64 + m * (1.3465 - 0.3465 * m)
}

impl Level {
    /// A level of `width x height` texels with values `value(x, y)`.
    fn new(width: usize, height: usize, value: impl Fn(usize, usize) -> u8) -> Level {
        let stride = width + 1;
        let mut texels = vec![0; stride * (height + 1)];
        for y in 0..=height {
            for x in 0..=width {
                texels[y * stride + x] = value(x % width, y % height);
            }
        }
        Level {
            width,
            height,
            texels,
        }
    }

    #[inline]
    fn get(&self, x: usize, y: usize) -> u8 {
        self.texels[y * (self.width + 1) + x]
    }

    /// Bilinear lookup with wrap-around at `(x, y)` in fixed point (units of `1/FIXED_ONE` texel of
    /// this level, already shifted by half a texel so that texel centres are integers): the
    /// integer part is a shift, the fraction a mask. The blend is in `f32`: the texels are 8-bit,
    /// so single precision loses nothing.
    #[inline(always)]
    fn bilinear(&self, x: i64, y: i64) -> f32 {
        let stride = self.width + 1;
        let xi = wrap(x >> FIXED_BITS, self.width);
        let yi = wrap(y >> FIXED_BITS, self.height);
        let fx = (x & (FIXED_ONE - 1)) as f32 * (1.0 / FIXED_ONE as f32);
        let fy = (y & (FIXED_ONE - 1)) as f32 * (1.0 / FIXED_ONE as f32);
        let i = yi * stride + xi;
        let (top, bottom) = (
            &self.texels[i..i + 2],
            &self.texels[i + stride..i + stride + 2],
        );
        let (a, b) = (top[0] as f32, top[1] as f32);
        let (c, d) = (bottom[0] as f32, bottom[1] as f32);
        let top = a + (b - a) * fx;
        let bottom = c + (d - c) * fx;
        top + (bottom - top) * fy
    }

    /// The next mip level: 2x2 box filter (an odd last row/column wraps around).
    fn downsample(&self) -> Level {
        let width = self.width.div_ceil(2).max(1);
        let height = self.height.div_ceil(2).max(1);
        Level::new(width, height, |x, y| {
            let (x0, x1) = ((2 * x) % self.width, (2 * x + 1) % self.width);
            let (y0, y1) = ((2 * y) % self.height, (2 * y + 1) % self.height);
            let sum = self.get(x0, y0) as u32
                + self.get(x1, y0) as u32
                + self.get(x0, y1) as u32
                + self.get(x1, y1) as u32;
            ((sum + 2) / 4) as u8
        })
    }
}

impl Texture {
    /// Generates a `width x height` texture of `kind`, deterministic in `(seed, index)`.
    ///
    /// Sizes are clamped to at least 4 texels.
    pub fn generate(kind: TextureKind, width: usize, height: usize, seed: u64, index: u64) -> Self {
        let (width, height) = (width.max(4), height.max(4));
        let mut rng = rng(seed, Stream::Texture, index);
        let mut texels = vec![0.0f32; width * height];
        match kind {
            TextureKind::DeadLeaves {
                min_radius,
                max_radius_fraction,
                coverage,
                noise,
            } => {
                let background: f32 = rng.random_range(0.2..0.8);
                texels.fill(background);
                let r_min = min_radius.max(0.5);
                let r_max = (max_radius_fraction * width.min(height) as f64).max(r_min * 1.01);
                paint_leaves(&mut texels, width, height, r_min, r_max, coverage, &mut rng);
                add_noise(&mut texels, noise, &mut rng);
            }
            TextureKind::Plain { albedo, noise } => {
                // A gentle gradient across the quad so that it is not perfectly flat.
                let gx: f64 = rng.random_range(-0.05..0.05);
                let gy: f64 = rng.random_range(-0.05..0.05);
                for y in 0..height {
                    for x in 0..width {
                        let s = x as f64 / width as f64 - 0.5;
                        let t = y as f64 / height as f64 - 0.5;
                        texels[y * width + x] = (albedo + gx * s + gy * t) as f32;
                    }
                }
                add_noise(&mut texels, noise, &mut rng);
            }
        }
        Self::from_texels(width, height, texels)
    }

    /// A texture from level-0 texels (row major, albedo 0..1); builds the mip pyramid.
    ///
    /// Returns `None` when `texels.len() != width * height` or a side is zero.
    pub fn from_texels_checked(width: usize, height: usize, texels: Vec<f32>) -> Option<Self> {
        (width > 0 && height > 0 && texels.len() == width * height)
            .then(|| Self::from_texels(width, height, texels))
    }

    fn from_texels(width: usize, height: usize, texels: Vec<f32>) -> Self {
        let mut levels = vec![Level::new(width, height, |x, y| {
            (texels[y * width + x].clamp(0.0, 1.0) * 255.0).round() as u8
        })];
        while let Some(last) = levels.last() {
            if last.width == 1 && last.height == 1 {
                break;
            }
            let next = last.downsample();
            levels.push(next);
        }
        Texture { levels }
    }

    /// Level-0 size in texels.
    pub fn size(&self) -> (usize, usize) {
        (self.levels[0].width, self.levels[0].height)
    }

    /// Level-0 albedo, row major.
    pub fn texels(&self) -> Vec<f32> {
        let l = &self.levels[0];
        (0..l.width * l.height)
            .map(|i| l.get(i % l.width, i / l.width) as f32 / 255.0)
            .collect()
    }

    /// Trilinear (mip-mapped) lookup at texel coordinates `(x, y)` of level 0, for a pixel whose
    /// footprint covers `footprint` level-0 texels: the pre-filtering that keeps distant
    /// surfaces from aliasing.
    #[inline(always)]
    pub fn sample(&self, x: f64, y: f64, footprint: f64) -> f64 {
        let lod = if footprint > 1.0 {
            approx_log2(footprint)
        } else {
            0.0
        };
        let max_level = (self.levels.len() - 1) as f64;
        let lod = lod.min(max_level);
        let l0 = lod as usize; // lod ≥ 0: truncation is the floor
        let frac = lod - l0 as f64;
        // Level-0 coordinates in fixed point; level l is a shift by l (an arithmetic shift
        // floors), then half a texel to put the texel centres on integers.
        let (xq, yq) = ((x * FIXED_ONE as f64) as i64, (y * FIXED_ONE as f64) as i64);
        let at = |level: usize| {
            let half = FIXED_ONE / 2;
            self.levels[level].bilinear((xq >> level) - half, (yq >> level) - half)
        };
        let v0 = at(l0);
        let v = if frac < 1e-3 || l0 + 1 >= self.levels.len() {
            v0
        } else {
            v0 + (at(l0 + 1) - v0) * frac as f32
        };
        v as f64 * (1.0 / 255.0)
    }
}

/// Paints dead leaves until the painted area reaches `coverage` times the texture area.
fn paint_leaves(
    texels: &mut [f32],
    width: usize,
    height: usize,
    r_min: f64,
    r_max: f64,
    coverage: f64,
    rng: &mut impl Rng,
) {
    let target_area = coverage.max(0.0) * (width * height) as f64;
    let (a, b) = (r_min.powi(-2), r_max.powi(-2));
    let mut painted = 0.0;
    while painted < target_area {
        // Inverse CDF of p(r) ∝ r⁻³ on [r_min, r_max]: scale invariant sizes.
        let u: f64 = rng.random();
        let r = (a - u * (a - b)).powf(-0.5);
        let cx = rng.random::<f64>() * width as f64;
        let cy = rng.random::<f64>() * height as f64;
        // Grey levels spread over the whole range, with a slight preference for mid tones.
        let grey = (0.5 * (rng.random::<f32>() + rng.random::<f32>()) * 1.2 - 0.1).clamp(0.0, 1.0);
        if rng.random_bool(0.5) {
            let r2 = r * r;
            painted += std::f64::consts::PI * r2;
            fill_shape(texels, width, height, cx, cy, r, grey, |dx, dy| {
                dx * dx + dy * dy <= r2
            });
        } else {
            let aspect: f64 = rng.random_range(0.25..1.0);
            let angle: f64 = rng.random_range(0.0..std::f64::consts::PI);
            let (hx, hy) = (r, r * aspect);
            let (s, c) = angle.sin_cos();
            painted += 4.0 * hx * hy;
            fill_shape(
                texels,
                width,
                height,
                cx,
                cy,
                (hx * hx + hy * hy).sqrt(),
                grey,
                |dx, dy| (dx * c + dy * s).abs() <= hx && (dy * c - dx * s).abs() <= hy,
            );
        }
    }
}

/// Sets every texel whose centre is inside `inside(dx, dy)` (offsets from the shape's centre)
/// within the bounding radius `extent`; wraps around the texture's edges.
#[allow(clippy::too_many_arguments)]
fn fill_shape(
    texels: &mut [f32],
    width: usize,
    height: usize,
    cx: f64,
    cy: f64,
    extent: f64,
    grey: f32,
    inside: impl Fn(f64, f64) -> bool,
) {
    let x0 = (cx - extent).floor() as i64;
    let x1 = (cx + extent).ceil() as i64;
    let y0 = (cy - extent).floor() as i64;
    let y1 = (cy + extent).ceil() as i64;
    for y in y0..=y1 {
        let dy = y as f64 + 0.5 - cy;
        let row = y.rem_euclid(height as i64) as usize * width;
        for x in x0..=x1 {
            if inside(x as f64 + 0.5 - cx, dy) {
                texels[row + x.rem_euclid(width as i64) as usize] = grey;
            }
        }
    }
}

fn add_noise(texels: &mut [f32], sigma: f64, rng: &mut impl Rng) {
    if sigma <= 0.0 {
        return;
    }
    for t in texels.iter_mut() {
        let n: f64 = StandardNormal.sample(rng);
        *t = (*t as f64 + sigma * n).clamp(0.0, 1.0) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deterministic_by_seed_and_index() {
        let k = TextureKind::dead_leaves();
        let a = Texture::generate(k, 64, 48, 7, 3);
        let b = Texture::generate(k, 64, 48, 7, 3);
        let c = Texture::generate(k, 64, 48, 7, 4);
        assert_eq!(a.texels(), b.texels());
        assert_ne!(a.texels(), c.texels());
    }

    #[test]
    fn dead_leaves_spread_over_grey_levels() {
        let t = Texture::generate(TextureKind::dead_leaves(), 256, 256, 1, 0);
        let px = t.texels();
        let mean = px.iter().map(|&v| v as f64).sum::<f64>() / px.len() as f64;
        let var = px.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / px.len() as f64;
        assert!(var.sqrt() > 0.15, "std {}", var.sqrt());
        // Many distinct shapes: count horizontal steps larger than 0.1.
        let steps = px.windows(2).filter(|w| (w[0] - w[1]).abs() > 0.1).count();
        assert!(steps > 256 * 256 / 20, "steps {steps}");
    }

    #[test]
    fn mip_levels_preserve_the_mean_and_trilinear_interpolates() {
        let t = Texture::generate(TextureKind::dead_leaves(), 128, 128, 2, 0);
        let mean0: f64 = t.texels().iter().map(|&v| v as f64).sum::<f64>() / (128.0 * 128.0);
        let top = t.levels.last().unwrap();
        assert_eq!((top.width, top.height), (1, 1));
        // Seven levels of 8-bit rounding: within 4 grey levels.
        assert!((top.get(0, 0) as f64 / 255.0 - mean0).abs() < 4.0 / 255.0);
        // At a texel centre with footprint 1 the lookup is the texel itself.
        assert!((t.sample(10.5, 20.5, 1.0) - t.texels()[20 * 128 + 10] as f64).abs() < 1e-7);
        // A huge footprint gives the mean.
        assert!((t.sample(3.0, 4.0, 1e9) - mean0).abs() < 4.0 / 255.0);
    }

    #[test]
    fn fast_helpers_agree_with_libm() {
        for &(i, n) in &[(-1i64, 5usize), (7, 5), (3, 5), (-11, 5), (12, 5), (10, 5)] {
            assert_eq!(wrap(i, n) as i64, i.rem_euclid(n as i64));
        }
        for k in 0..1000 {
            let x = 1.0 + k as f64 * 0.37;
            assert!((approx_log2(x) - x.log2()).abs() < 0.01, "{x}");
        }
    }

    #[test]
    fn plain_texture_is_low_contrast() {
        let kind = TextureKind::Plain {
            albedo: 0.6,
            noise: 0.005,
        };
        let t = Texture::generate(kind, 64, 64, 3, 0);
        assert!(t.texels().iter().all(|&v| (v - 0.6).abs() < 0.1));
    }

    #[test]
    fn from_texels_checks_its_size() {
        assert!(Texture::from_texels_checked(2, 2, vec![0.0; 3]).is_none());
        assert!(Texture::from_texels_checked(0, 2, vec![]).is_none());
        assert!(Texture::from_texels_checked(2, 2, vec![0.5; 4]).is_some());
    }
}
