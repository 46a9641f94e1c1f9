//! The scale pyramid: each level resized from the previous one with OpenCV's fixed-point
//! `INTER_LINEAR` and surrounded by a reflected (`BORDER_REFLECT_101`) margin, as ORB-SLAM2's
//! `ComputePyramid` does.

use crate::view::GrayView;

/// Width of the reflected margin around every level (ORB-SLAM2's `EDGE_THRESHOLD`). Keypoints
/// are kept at least this far from the level's edge, so the FAST circle, the 31-pixel
/// orientation patch and the rotated rBRIEF pattern (radius <= 18.4 px) never leave it.
pub(crate) const EDGE_THRESHOLD: usize = 19;

/// OpenCV's `INTER_RESIZE_COEF_BITS`: interpolation weights are integers out of 2048.
const COEF_BITS: u32 = 11;
const COEF_SCALE: f32 = (1 << COEF_BITS) as f32;

/// One pyramid level: `width x height` pixels stored with an `EDGE_THRESHOLD` margin.
#[derive(Debug, Clone)]
pub(crate) struct Level {
    pub width: usize,
    pub height: usize,
    pub stride: usize,
    data: Vec<u8>,
}

impl Level {
    /// Offset of inner pixel (0, 0) in `data`.
    const fn origin(stride: usize) -> usize {
        EDGE_THRESHOLD * stride + EDGE_THRESHOLD
    }

    /// A level whose every byte the caller writes (inner pixels, then [`Level::fill_border`]),
    /// in a buffer from the thread's pool.
    fn with_size(width: usize, height: usize) -> Self {
        let stride = width + 2 * EDGE_THRESHOLD;
        let len = stride * (height + 2 * EDGE_THRESHOLD);
        let mut data = POOL.with_borrow_mut(|pool| {
            // the smallest buffer that fits, else the largest (grown below)
            let fit = (0..pool.len())
                .filter(|&i| pool[i].capacity() >= len)
                .min_by_key(|&i| pool[i].capacity());
            let pick = fit.or_else(|| (0..pool.len()).max_by_key(|&i| pool[i].capacity()));
            pick.map(|i| pool.swap_remove(i)).unwrap_or_default()
        });
        data.resize(len, 0);
        Self {
            width,
            height,
            stride,
            data,
        }
    }

    /// The padded buffer and the index of inner pixel (0, 0) in it.
    pub fn padded(&self) -> (&[u8], usize) {
        (&self.data, Self::origin(self.stride))
    }

    fn row_mut(&mut self, y: usize) -> &mut [u8] {
        let start = Self::origin(self.stride) + y * self.stride;
        &mut self.data[start..start + self.width]
    }

    /// Fills the margin by `BORDER_REFLECT_101` of the inner pixels (`gfedcb|abcdefgh|gfedcba`).
    fn fill_border(&mut self) {
        let (w, h, s, e) = (self.width, self.height, self.stride, EDGE_THRESHOLD);
        // the source column of every margin column, left then right
        let left: Vec<usize> = (1..=e).map(|i| reflect_101(-(i as isize), w)).collect();
        let right: Vec<usize> = (1..=e)
            .map(|i| reflect_101((w - 1 + i) as isize, w))
            .collect();
        for row in self.data[e * s..(e + h) * s].chunks_exact_mut(s) {
            for (i, &src) in left.iter().enumerate() {
                row[e - 1 - i] = row[e + src];
            }
            for (i, &src) in right.iter().enumerate() {
                row[e + w + i] = row[e + src];
            }
        }
        for i in 1..=e {
            let top = reflect_101(-(i as isize), h) + e;
            self.data.copy_within(top * s..(top + 1) * s, (e - i) * s);
            let bottom = reflect_101((h - 1 + i) as isize, h) + e;
            self.data
                .copy_within(bottom * s..(bottom + 1) * s, (e + h - 1 + i) * s);
        }
    }
}

/// Levels return their buffers to a per-thread pool, so that extracting frame after frame
/// allocates (and zeroes) no pyramid memory after the first frame.
impl Drop for Level {
    fn drop(&mut self) {
        let data = std::mem::take(&mut self.data);
        // (not during the thread's own teardown, when the pool may be gone)
        let _ = POOL.try_with(|pool| {
            let mut pool = pool.borrow_mut();
            if pool.len() < POOL_SIZE {
                pool.push(data);
            }
        });
    }
}

/// Buffers kept per thread: the levels of two pyramids.
const POOL_SIZE: usize = 64;

thread_local! {
    static POOL: std::cell::RefCell<Vec<Vec<u8>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// OpenCV's `borderInterpolate` for `BORDER_REFLECT_101`, also for margins wider than the image.
pub(crate) fn reflect_101(mut p: isize, n: usize) -> usize {
    let n = n as isize;
    if n == 1 {
        return 0;
    }
    while p < 0 || p >= n {
        p = if p < 0 { -p } else { 2 * (n - 1) - p };
    }
    p as usize
}

/// Image size of every level as ORB-SLAM2 computes it: `cvRound(cols * (1 / scale))` in `f32`.
pub(crate) fn level_size(width: usize, height: usize, inv_scale: f32) -> (usize, usize) {
    let w = (width as f32 * inv_scale).round_ties_even() as usize;
    let h = (height as f32 * inv_scale).round_ties_even() as usize;
    (w, h)
}

/// Builds the pyramid of `image` for the given inverse scale factors (`inv_scales[0] == 1`).
/// Stops early at the first level that would be smaller than 2x2 pixels.
pub(crate) fn build(image: &GrayView<'_>, inv_scales: &[f32]) -> Vec<Level> {
    let (w0, h0) = (image.width(), image.height());
    let mut levels: Vec<Level> = Vec::with_capacity(inv_scales.len());
    if w0 == 0 || h0 == 0 {
        return levels;
    }
    let mut first = Level::with_size(w0, h0);
    for y in 0..h0 {
        first.row_mut(y).copy_from_slice(image.row(y));
    }
    first.fill_border();
    levels.push(first);
    for &inv in &inv_scales[1..] {
        let (w, h) = level_size(w0, h0, inv);
        if w < 2 || h < 2 {
            break;
        }
        let Some(prev) = levels.last() else { break };
        let mut level = Level::with_size(w, h);
        resize_linear(prev, &mut level);
        level.fill_border();
        levels.push(level);
    }
    levels
}

/// The first source index and the two fixed-point weights of each destination coordinate,
/// as OpenCV's `resize` computes them for `INTER_LINEAR` (weights sum to 2048; at the last
/// source pixel the second weight is 0, so the second tap may read one pixel past the row).
fn linear_taps(src: usize, dst: usize) -> Vec<(usize, i16, i16)> {
    let scale = 1.0 / (dst as f64 / src as f64);
    (0..dst)
        .map(|d| {
            let f = ((d as f64 + 0.5) * scale - 0.5) as f32;
            let mut s = f.floor() as isize;
            let mut frac = f - s as f32;
            if s < 0 {
                s = 0;
                frac = 0.0;
            }
            if s >= src as isize - 1 {
                s = src as isize - 1;
                frac = 0.0;
            }
            let a0 = ((1.0 - frac) * COEF_SCALE).round_ties_even() as i16;
            let a1 = (frac * COEF_SCALE).round_ties_even() as i16;
            (s as usize, a0, a1)
        })
        .collect()
}

/// `cv::resize(src, dst, dst.size(), 0, 0, INTER_LINEAR)` on 8-bit images: a horizontal pass
/// into 2048-scaled sums, then OpenCV's vertical rounding
/// `((b0 * (r0 >> 4)) >> 16) + ((b1 * (r1 >> 4)) >> 16) + 2) >> 2`. The horizontal pass keeps
/// `sum >> 4` (at most 255 * 2048 / 16 = 32640) in 16 bits, which makes the vertical products
/// 16 x 16 -> high 16 bits (`pmulhw`), as OpenCV's own vector path computes them.
fn resize_linear(src: &Level, dst: &mut Level) {
    let xs = linear_taps(src.width, dst.width);
    let ys = linear_taps(src.height, dst.height);
    let (buf, origin) = src.padded();
    // every tap reads pixels `s` and `s + 1 <= src.width` of a row extended by one pixel
    assert!(xs.iter().all(|&(s, _, _)| s < src.width));
    #[cfg(target_arch = "x86_64")]
    let blocks = slam_simd::V2::try_new().map(|_| shuffle_blocks(&xs));
    let horizontal = |y: usize, out: &mut [i16]| {
        // the row and the margin pixels after it: the last tap reads one with weight 0, the
        // 16-byte loads of the shuffled blocks up to 15
        let start = origin + y * src.stride;
        let row = &buf[start..start + src.width + 16];
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if let Some(blocks) = &blocks {
            // SAFETY: the token proves SSSE3; every block's load `s0..s0 + 16` lies in `row`
            // (`s0 < src.width`)
            unsafe { horizontal_ssse3(row, blocks, out) };
            done = blocks.len() * 8;
        }
        for (o, &(s, a0, a1)) in out.iter_mut().zip(&xs).skip(done) {
            // SAFETY: `s + 1 <= src.width < row.len()` (asserted above)
            let (p, q) = unsafe { (*row.get_unchecked(s), *row.get_unchecked(s + 1)) };
            let v = i32::from(p) * i32::from(a0) + i32::from(q) * i32::from(a1);
            *o = (v >> 4) as i16;
        }
    };
    let (mut r0, mut r1) = (vec![0i16; dst.width], vec![0i16; dst.width]);
    let mut cached: (usize, usize) = (usize::MAX, usize::MAX);
    for (dy, &(y0, b0, b1)) in ys.iter().enumerate() {
        let y1 = (y0 + 1).min(src.height - 1);
        if cached != (y0, y1) {
            if cached.1 == y0 {
                std::mem::swap(&mut r0, &mut r1);
            } else {
                horizontal(y0, &mut r0);
            }
            horizontal(y1, &mut r1);
            cached = (y0, y1);
        }
        vertical(b0, b1, &r0, &r1, dst.row_mut(dy));
    }
}

/// Eight consecutive outputs of the horizontal pass whose taps lie in 16 source bytes from
/// `s0`: a byte shuffle puts their pixel pairs side by side, then one multiply-add per half.
#[cfg(target_arch = "x86_64")]
struct ShuffleBlock {
    s0: usize,
    shuffle: [u8; 16],
    weights: [i16; 16],
}

/// The leading blocks of 8 taps that a 16-byte window covers (all of them for the pyramid's
/// scale factors below 2); the rest of the row goes pixel by pixel.
#[cfg(target_arch = "x86_64")]
fn shuffle_blocks(taps: &[(usize, i16, i16)]) -> Vec<ShuffleBlock> {
    taps.chunks_exact(8)
        .map_while(|t| {
            let s0 = t[0].0;
            (t[7].0 + 1 - s0 < 16).then(|| {
                let mut shuffle = [0u8; 16];
                let mut weights = [0i16; 16];
                for (k, &(s, a0, a1)) in t.iter().enumerate() {
                    shuffle[2 * k] = (s - s0) as u8;
                    shuffle[2 * k + 1] = (s + 1 - s0) as u8;
                    weights[2 * k] = a0;
                    weights[2 * k + 1] = a1;
                }
                ShuffleBlock {
                    s0,
                    shuffle,
                    weights,
                }
            })
        })
        .collect()
}

/// The horizontal pass for the outputs of `blocks` (`8 * blocks.len()` leading outputs).
///
/// # Safety
/// The CPU must have SSSE3, `row` must hold 16 bytes from every block's `s0`, and `out` at
/// least `8 * blocks.len()` values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "ssse3")]
unsafe fn horizontal_ssse3(row: &[u8], blocks: &[ShuffleBlock], out: &mut [i16]) {
    use std::arch::x86_64::*;
    let zero = _mm_setzero_si128();
    for (b, block) in blocks.iter().enumerate() {
        // SAFETY: the caller's guarantees for the load at `s0` and the store at `8 * b`
        unsafe {
            let load = |p: *const u8| _mm_loadu_si128(p as *const __m128i);
            let v = load(row.as_ptr().add(block.s0));
            let pairs = _mm_shuffle_epi8(v, load(block.shuffle.as_ptr()));
            let w = block.weights.as_ptr() as *const u8;
            let lo = _mm_madd_epi16(_mm_unpacklo_epi8(pairs, zero), load(w));
            let hi = _mm_madd_epi16(_mm_unpackhi_epi8(pairs, zero), load(w.add(16)));
            let sums = _mm_packs_epi32(_mm_srai_epi32(lo, 4), _mm_srai_epi32(hi, 4));
            _mm_storeu_si128(out.as_mut_ptr().add(8 * b) as *mut __m128i, sums);
        }
    }
}

/// The vertical pass of [`resize_linear`] for one row: `(mulhi(b0, p) + mulhi(b1, q) + 2) >> 2`
/// clamped to 0..=255; SSE2 (part of the x86-64 baseline) 16 pixels at a time, the rest (and
/// other architectures) pixel by pixel.
fn vertical(b0: i16, b1: i16, r0: &[i16], r1: &[i16], out: &mut [u8]) {
    let n = out.len().min(r0.len()).min(r1.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        while done + 16 <= n {
            // SAFETY: reads 16 values of r0 and r1 and writes 16 bytes of out from `done`,
            // all below n
            unsafe {
                let (bv0, bv1) = (_mm_set1_epi16(b0), _mm_set1_epi16(b1));
                let two = _mm_set1_epi16(2);
                let ld = |r: &[i16], k: usize| _mm_loadu_si128(r.as_ptr().add(k) as *const __m128i);
                let half = |k: usize| {
                    let s = _mm_add_epi16(
                        _mm_mulhi_epi16(bv0, ld(r0, k)),
                        _mm_mulhi_epi16(bv1, ld(r1, k)),
                    );
                    _mm_srai_epi16(_mm_add_epi16(s, two), 2)
                };
                let v = _mm_packus_epi16(half(done), half(done + 8));
                _mm_storeu_si128(out.as_mut_ptr().add(done) as *mut __m128i, v);
            }
            done += 16;
        }
    }
    let mulhi = |b: i16, r: i16| ((i32::from(b) * i32::from(r)) >> 16) as i16;
    for ((o, &p), &q) in out[done..n].iter_mut().zip(&r0[done..n]).zip(&r1[done..n]) {
        let v = (mulhi(b0, p) + mulhi(b1, q) + 2) >> 2;
        *o = v.clamp(0, 255) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect_101_matches_opencv_examples() {
        // gfedcb|abcdefgh|gfedcba
        let n = 8;
        let left: Vec<usize> = (1..=6).map(|i| reflect_101(-i, n)).collect();
        assert_eq!(left, vec![1, 2, 3, 4, 5, 6]);
        let right: Vec<usize> = (8..=14).map(|i| reflect_101(i, n)).collect();
        assert_eq!(right, vec![6, 5, 4, 3, 2, 1, 0]);
        assert_eq!(reflect_101(-5, 3), 1);
        assert_eq!(reflect_101(7, 1), 0);
    }

    #[test]
    fn border_is_reflected_and_inner_copied() {
        let data: Vec<u8> = (0..30u8).collect();
        let view = GrayView::new(&data, 6, 5, 6).unwrap();
        let levels = build(&view, &[1.0]);
        let l = &levels[0];
        let (buf, o) = l.padded();
        let at = |x: isize, y: isize| buf[(o as isize + y * l.stride as isize + x) as usize];
        for y in -19..24isize {
            for x in -19..25isize {
                let (sx, sy) = (reflect_101(x, 6), reflect_101(y, 5));
                assert_eq!(at(x, y), data[sy * 6 + sx], "({x},{y})");
            }
        }
    }
}
