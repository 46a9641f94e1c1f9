//! Stereo matching of rectified images as ORB-SLAM2's `Frame::ComputeStereoMatches`: for each
//! left keypoint, the best right keypoint by descriptor among those on the same rows (a band of
//! ±2 scale units) and within the disparity range, then an 11x11 SAD refinement over ±5 pixels on
//! the keypoint's pyramid level, a parabola through the three SAD values around the minimum for
//! the sub-pixel position, and a final rejection of the matches whose SAD exceeds
//! 1.5 · 1.4 · the median.
//!
//! The patches are sampled bilinearly from the level-0 image at the level's pixel centres
//! instead of read from the ORB pyramid (which slam-orb keeps private); both images are sampled
//! the same way, so the SAD compares like with like.

use image::GrayImage;
use slam_orb::{Descriptor, KeyPoint, TH_HIGH, TH_LOW, hamming};

/// Half width of the SAD window (ORB-SLAM2's `w`).
const WINDOW: i32 = 5;
/// Search of the SAD refinement, ± pixels on the keypoint's level (ORB-SLAM2's `L`).
const SEARCH: i32 = 5;
/// Widest strip sampled: the right strip of the SAD search.
const MAX_SAMPLE_WIDTH: usize = (2 * (WINDOW + SEARCH) + 1) as usize;

/// A stereo match of one left keypoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoMatch {
    /// Sub-pixel column of the match in the right image (level 0).
    pub u_right: f32,
    /// Depth `bf / disparity`, metres.
    pub depth: f32,
    /// The right keypoint the descriptor search chose (before the SAD refinement).
    pub right_index: usize,
}

/// The rectified rig's numbers the matching needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoGeometry {
    /// Baseline, metres: no point is closer (the largest disparity is `bf / baseline = fx`).
    pub baseline: f32,
    /// `fx · baseline`.
    pub bf: f32,
}

/// One side of the pair: keypoints, descriptors and the image they came from.
#[derive(Debug, Clone, Copy)]
pub struct StereoSide<'a> {
    /// Keypoints (level-0 coordinates).
    pub keypoints: &'a [KeyPoint],
    /// Their descriptors.
    pub descriptors: &'a [Descriptor],
    /// The rectified image.
    pub image: &'a GrayImage,
}

/// Matches every left keypoint; `None` where no reliable match exists. `scale_factors[l]` is
/// the scale of pyramid level `l`. Runs the keypoints on rayon's pool when `parallel` (same
/// result).
pub fn compute_stereo_matches(
    left: &StereoSide<'_>,
    right: &StereoSide<'_>,
    scale_factors: &[f32],
    geometry: &StereoGeometry,
    parallel: bool,
) -> Vec<Option<StereoMatch>> {
    let rows = left.image.height() as usize;
    let bands = row_bands(right.keypoints, scale_factors, rows);
    let max_disparity = geometry.bf / geometry.baseline;
    let one = |i: usize| -> Option<(StereoMatch, f32)> {
        match_one(
            i,
            left,
            right,
            &bands,
            scale_factors,
            geometry,
            max_disparity,
        )
    };
    let n = left.keypoints.len();
    #[cfg(feature = "parallel")]
    let found: Vec<Option<(StereoMatch, f32)>> = if parallel {
        use rayon::prelude::*;
        (0..n).into_par_iter().map(one).collect()
    } else {
        (0..n).map(one).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let found: Vec<Option<(StereoMatch, f32)>> = {
        let _ = parallel;
        (0..n).map(one).collect()
    };
    reject_by_sad(found)
}

/// For each image row, the right keypoints whose band `y ± 2·scale` covers it.
fn row_bands(keypoints: &[KeyPoint], scale_factors: &[f32], rows: usize) -> Vec<Vec<u32>> {
    let mut bands = vec![Vec::new(); rows];
    for (i, k) in keypoints.iter().enumerate() {
        let scale = scale_factors.get(k.octave as usize).copied().unwrap_or(1.0);
        let r = 2.0 * scale;
        if !(k.y.is_finite() && r.is_finite()) {
            continue;
        }
        let lo = (k.y - r).floor().max(0.0) as usize;
        let hi = ((k.y + r).ceil().max(0.0) as usize).min(rows.saturating_sub(1));
        for band in bands.iter_mut().take(hi + 1).skip(lo) {
            band.push(i as u32);
        }
    }
    bands
}

/// The best match of left keypoint `i` with its SAD, or `None`.
fn match_one(
    i: usize,
    left: &StereoSide<'_>,
    right: &StereoSide<'_>,
    bands: &[Vec<u32>],
    scale_factors: &[f32],
    geometry: &StereoGeometry,
    max_disparity: f32,
) -> Option<(StereoMatch, f32)> {
    let kl = left.keypoints[i];
    let level = kl.octave as i64;
    let candidates = bands.get(kl.y.max(0.0) as usize)?;
    let (min_u, max_u) = (kl.x - max_disparity, kl.x);
    if max_u < 0.0 {
        return None;
    }
    let dl = &left.descriptors[i];
    let mut best = (TH_HIGH, usize::MAX);
    for &j in candidates {
        let kr = &right.keypoints[j as usize];
        if (i64::from(kr.octave) - level).abs() > 1 || kr.x < min_u || kr.x > max_u {
            continue;
        }
        let d = hamming(dl, &right.descriptors[j as usize]);
        if d < best.0 {
            best = (d, j as usize);
        }
    }
    if best.0 >= (TH_HIGH + TH_LOW) / 2 {
        return None;
    }
    let scale = *scale_factors.get(kl.octave as usize)?;
    let ul = (kl.x / scale).round() as i32;
    let vl = (kl.y / scale).round() as i32;
    let ur0 = (right.keypoints[best.1].x / scale).round() as i32;
    let level_size = |img: &GrayImage| {
        (
            (img.width() as f32 / scale).round() as i32,
            (img.height() as f32 / scale).round() as i32,
        )
    };
    let (lw, lh) = level_size(left.image);
    let (rw, _) = level_size(right.image);
    let r = WINDOW + SEARCH;
    if vl - WINDOW < 0 || vl + WINDOW >= lh || ul - WINDOW < 0 || ul + WINDOW >= lw {
        return None;
    }
    if ur0 - r < 0 || ur0 + r >= rw {
        return None;
    }
    let side = (2 * WINDOW + 1) as usize;
    let strip = (2 * r + 1) as usize;
    let mut patch = [0f32; 121];
    sample(
        left.image,
        scale,
        ul - WINDOW,
        vl - WINDOW,
        side,
        side,
        &mut patch,
    );
    let mut band = [0f32; 21 * 11];
    sample(
        right.image,
        scale,
        ur0 - r,
        vl - WINDOW,
        strip,
        side,
        &mut band,
    );
    let centre_l = patch[WINDOW as usize * side + WINDOW as usize];
    let mut sads = [0f32; (2 * SEARCH + 1) as usize];
    for (s, sad) in sads.iter_mut().enumerate() {
        let centre_r = band[WINDOW as usize * strip + s + WINDOW as usize];
        let mut total = 0.0;
        for y in 0..side {
            let row_l = &patch[y * side..(y + 1) * side];
            let row_r = &band[y * strip + s..y * strip + s + side];
            for (a, b) in row_l.iter().zip(row_r) {
                total += ((a - centre_l) - (b - centre_r)).abs();
            }
        }
        *sad = total;
    }
    let (best_s, best_sad) =
        sads.iter().enumerate().fold(
            (0, f32::INFINITY),
            |acc, (s, &v)| if v < acc.1 { (s, v) } else { acc },
        );
    if best_s == 0 || best_s == sads.len() - 1 {
        return None;
    }
    let (d1, d2, d3) = (sads[best_s - 1], sads[best_s], sads[best_s + 1]);
    let denominator = 2.0 * (d1 + d3 - 2.0 * d2);
    let delta = if denominator != 0.0 {
        (d1 - d3) / denominator
    } else {
        0.0
    };
    if !(-1.0..=1.0).contains(&delta) {
        return None;
    }
    let inc = best_s as i32 - SEARCH;
    let mut u_right = scale * ((ur0 + inc) as f32 + delta);
    let mut disparity = kl.x - u_right;
    if !(0.0..max_disparity).contains(&disparity) {
        return None;
    }
    if disparity <= 0.0 {
        disparity = 0.01;
        u_right = kl.x - 0.01;
    }
    Some((
        StereoMatch {
            u_right,
            depth: geometry.bf / disparity,
            right_index: best.1,
        },
        best_sad,
    ))
}

/// Samples `w x h` pixels of the level of `scale` from column `x0`, row `y0` (level pixels):
/// level pixel `(x, y)` is level-0 point `((x + ½)·scale − ½, (y + ½)·scale − ½)`, bilinear.
/// The column taps are the same on every row: computed once (at most [`MAX_SAMPLE_WIDTH`]).
fn sample(img: &GrayImage, scale: f32, x0: i32, y0: i32, w: usize, h: usize, out: &mut [f32]) {
    let (iw, ih) = (img.width() as usize, img.height() as usize);
    let data = img.as_raw();
    let tap = |start: i32, i: usize, len: usize| {
        let s = ((start + i as i32) as f32 + 0.5) * scale - 0.5;
        let f = s.floor();
        let a = (f.max(0.0) as usize).min(len - 1);
        (a, (a + 1).min(len - 1), s - f)
    };
    let w = w.min(MAX_SAMPLE_WIDTH);
    let mut columns = [(0usize, 0usize, 0f32); MAX_SAMPLE_WIDTH];
    for (x, c) in columns.iter_mut().enumerate().take(w) {
        *c = tap(x0, x, iw);
    }
    for (y, row) in out.chunks_exact_mut(w).take(h).enumerate() {
        let (y_a, y_b, wy) = tap(y0, y, ih);
        let (top_row, bottom_row) = (
            &data[y_a * iw..(y_a + 1) * iw],
            &data[y_b * iw..(y_b + 1) * iw],
        );
        for (o, &(x_a, x_b, wx)) in row.iter_mut().zip(&columns[..w]) {
            let p = |r: &[u8], xx: usize| f32::from(r[xx]);
            let top = p(top_row, x_a) * (1.0 - wx) + p(top_row, x_b) * wx;
            let bottom = p(bottom_row, x_a) * (1.0 - wx) + p(bottom_row, x_b) * wx;
            *o = top * (1.0 - wy) + bottom * wy;
        }
    }
}

/// Drops the matches whose SAD is above `1.5 · 1.4 ·` the median SAD (ORB-SLAM2's rule).
fn reject_by_sad(found: Vec<Option<(StereoMatch, f32)>>) -> Vec<Option<StereoMatch>> {
    let mut sads: Vec<f32> = found.iter().flatten().map(|(_, s)| *s).collect();
    if sads.is_empty() {
        return vec![None; found.len()];
    }
    let mid = sads.len() / 2;
    let (_, median, _) = sads.select_nth_unstable_by(mid, f32::total_cmp);
    let threshold = 1.5 * 1.4 * *median;
    found
        .into_iter()
        .map(|m| m.and_then(|(m, sad)| (sad < threshold || sad <= 0.0).then_some(m)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kp(x: f32, y: f32) -> KeyPoint {
        KeyPoint {
            x,
            y,
            size: 31.0,
            angle: 0.0,
            response: 1.0,
            octave: 0,
        }
    }

    /// A textured image and a copy shifted by a fractional disparity.
    fn pair(shift: f32) -> (GrayImage, GrayImage) {
        let f = |x: f32, y: f32| {
            128.0 + 60.0 * (x * 0.31).sin() * (y * 0.17).cos() + 40.0 * (x * 0.07 + y * 0.11).sin()
        };
        let l = GrayImage::from_fn(200, 100, |x, y| image::Luma([f(x as f32, y as f32) as u8]));
        let r = GrayImage::from_fn(200, 100, |x, y| {
            image::Luma([f(x as f32 + shift, y as f32) as u8])
        });
        (l, r)
    }

    fn side<'a>(k: &'a [KeyPoint], d: &'a [Descriptor], image: &'a GrayImage) -> StereoSide<'a> {
        StereoSide {
            keypoints: k,
            descriptors: d,
            image,
        }
    }

    #[test]
    fn recovers_a_sub_pixel_disparity() {
        let shift = 12.4;
        let (l, r) = pair(shift);
        let lk = vec![kp(100.0, 50.0), kp(60.0, 40.0), kp(150.0, 60.0)];
        let rk: Vec<KeyPoint> = lk.iter().map(|k| kp((k.x - shift).round(), k.y)).collect();
        let d = vec![[7u8; 32]; 3];
        let geometry = StereoGeometry {
            baseline: 0.1,
            bf: 40.0,
        };
        let m = compute_stereo_matches(
            &side(&lk, &d, &l),
            &side(&rk, &d, &r),
            &[1.0],
            &geometry,
            false,
        );
        assert_eq!(m.len(), 3);
        let mut matched = 0;
        for (k, m) in lk.iter().zip(&m) {
            if let Some(m) = m {
                matched += 1;
                assert!((k.x - m.u_right - shift).abs() < 0.2, "{}", k.x - m.u_right);
                assert!((m.depth - 40.0 / (k.x - m.u_right)).abs() < 1e-4);
            }
        }
        assert!(matched >= 2);
        // Serial and parallel agree.
        assert_eq!(
            m,
            compute_stereo_matches(
                &side(&lk, &d, &l),
                &side(&rk, &d, &r),
                &[1.0],
                &geometry,
                true
            )
        );
        // Nothing on the right: nothing matched; no keypoints: empty.
        assert!(
            compute_stereo_matches(
                &side(&lk, &d, &l),
                &side(&[], &d, &r),
                &[1.0],
                &geometry,
                false
            )
            .iter()
            .all(Option::is_none)
        );
    }
}
