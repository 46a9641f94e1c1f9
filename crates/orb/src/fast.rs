//! FAST-9 (16-pixel Bresenham circle of radius 3) corner detection with OpenCV's score and
//! non-maximum suppression, arranged for ORB-SLAM2's per-cell detection.
//!
//! A pixel is a corner at threshold `t` when 9 contiguous circle pixels are all brighter than
//! `centre + t` or all darker than `centre - t`. Its *strength* `m` is the largest `t + 1` for
//! which that holds (OpenCV's `cornerScore` returns `m - 1` as the response): the largest,
//! over the 16 arcs of 9, of the arc's smallest brighter (darker) difference. OpenCV's
//! non-maximum suppression at `t` only looks at strengths above `t`, so one map of the level
//! (strengths above the lower of the two thresholds) serves every cell at both thresholds.
//! The map is computed 32 (or 16) pixels at a time with saturated byte arithmetic, after a
//! cheap necessary test skips the chunks without any candidate.

/// Circle offsets `(dx, dy)` in OpenCV's order (clockwise from the top).
const CIRCLE: [(isize, isize); 16] = [
    (0, 3),
    (1, 3),
    (2, 2),
    (3, 1),
    (3, 0),
    (3, -1),
    (2, -2),
    (1, -3),
    (0, -3),
    (-1, -3),
    (-2, -2),
    (-3, -1),
    (-3, 0),
    (-3, 1),
    (-2, 2),
    (-1, 3),
];

/// Corner strengths of a rectangle of an image: the strength `m` of every pixel whose `m`
/// exceeds the *floor* threshold the map was computed with, 0 elsewhere. Values at or below the
/// floor never change a detection at a threshold `t >= floor` (such a pixel is no corner at
/// `t`, and a corner at `t` beats it as it beats OpenCV's 0), so one map per level serves
/// both thresholds of ORB-SLAM2's cells.
#[derive(Debug, Clone)]
pub(crate) struct StrengthMap {
    /// First column and row covered, in image coordinates.
    pub x0: usize,
    pub y0: usize,
    pub width: usize,
    data: Vec<u8>,
}

impl StrengthMap {
    /// Row `y` (image coordinate), columns `x0..x0 + width`.
    #[inline]
    pub fn row(&self, y: usize) -> &[u8] {
        let s = (y - self.y0) * self.width;
        &self.data[s..s + self.width]
    }
}

/// Computes the strength map over columns `x0..x1` and rows `y0..y1` of an image given as
/// `buf` with `stride` and the index `origin` of pixel (0, 0), keeping strengths above
/// `floor`; every pixel of the rectangle must have its whole circle inside `buf`.
pub(crate) fn strength_map(
    buf: &[u8],
    origin: usize,
    stride: usize,
    (x0, x1): (usize, usize),
    (y0, y1): (usize, usize),
    floor: u8,
) -> StrengthMap {
    let width = x1.saturating_sub(x0);
    let height = y1.saturating_sub(y0);
    let mut data = vec![0u8; width * height];
    let offsets: [isize; 16] = CIRCLE.map(|(dx, dy)| dx + dy * stride as isize);
    if width > 0 {
        for (r, out) in data.chunks_exact_mut(width).enumerate() {
            let centre = origin + (y0 + r) * stride + x0;
            // the circle of every pixel of the row lies inside `buf` (the caller's guarantee)
            let lowest = (centre as isize + offsets[8]) as usize;
            let highest = (centre as isize + offsets[0]) as usize + width;
            assert!(lowest <= centre && highest <= buf.len());
            strength_row(buf, centre, &offsets, floor, out);
        }
    }
    StrengthMap {
        x0,
        y0,
        width,
        data,
    }
}

/// Strengths (above `floor`, else 0) of the pixels `centre..centre + out.len()` of `buf`.
/// On x86-64, 64 (AVX-512BW), 32 (AVX2) or 16 (SSE2) pixels at a time; a row's last partial
/// chunk is done again as the last full chunk (overlapping writes of equal values), rows narrower
/// than 16 pixels and other architectures pixel by pixel.
fn strength_row(buf: &[u8], centre: usize, offsets: &[isize; 16], floor: u8, out: &mut [u8]) {
    let width = out.len();
    #[cfg(target_arch = "x86_64")]
    if width >= 16 {
        use slam_simd::{Avx512Bw, V3};
        // SAFETY: `strength_map` checked that the circles of all pixels of
        // `centre..centre + width` are inside `buf`; every kernel call covers a sub-range of
        // them. AVX-512 and AVX2 are used only under their token (SSE2 is in the x86-64
        // baseline).
        unsafe {
            if width >= 64 && Avx512Bw::try_new().is_some() {
                let n = avx512_strengths(buf, centre, offsets, floor, out);
                if n < width {
                    let last = width - 64;
                    avx512_strengths(buf, centre + last, offsets, floor, &mut out[last..]);
                }
            } else if width >= 32 && V3::try_new().is_some() {
                let n = avx2_strengths(buf, centre, offsets, floor, out);
                if n < width {
                    let last = width - 32;
                    avx2_strengths(buf, centre + last, offsets, floor, &mut out[last..]);
                }
            } else {
                let n = sse2_strengths(buf, centre, offsets, floor, out);
                if n < width {
                    let last = width - 16;
                    sse2_strengths(buf, centre + last, offsets, floor, &mut out[last..]);
                }
            }
        }
        return;
    }
    for (x, o) in out.iter_mut().enumerate() {
        let m = corner_strength(buf, centre + x, offsets);
        *o = if m > floor { m } else { 0 };
    }
}

/// Defines a SIMD kernel of [`strength_row`] for one vector width: per chunk of lanes, a
/// necessary test at `floor` (any 9-arc holds two neighbouring points of {0, 4, 8, 12}, all
/// brighter or all darker by more than `floor`), and for chunks that pass, the strength
/// `max over 9-arcs of min |difference|` from saturated differences, as [`corner_strength`].
/// Returns how many leading pixels it wrote (a multiple of the lane count).
#[cfg(target_arch = "x86_64")]
macro_rules! simd_strengths {
    ($name:ident, $feature:literal, $lanes:literal, $v:ty, $loadu:ident, $storeu:ident,
     $set1:ident, $zero:ident, $and:ident, $or:ident, $adds:ident, $subs:ident,
     $min:ident, $max:ident, $cmpeq:ident, $andnot:ident, $movemask:ident) => {
        #[target_feature(enable = $feature)]
        unsafe fn $name(
            buf: &[u8],
            centre: usize,
            offsets: &[isize; 16],
            floor: u8,
            out: &mut [u8],
        ) -> usize {
            use std::arch::x86_64::*;
            let chunks = out.len() / $lanes;
            let base = buf.as_ptr();
            unsafe {
                let load = |p: usize, k: usize| -> $v {
                    $loadu(base.offset(p as isize + offsets[k]) as *const $v)
                };
                let fv = $set1(floor as i8);
                let zero = $zero();
                // a > b (unsigned) as a lane mask: the saturated difference is not 0
                let gt = |a: $v, b: $v| $andnot($cmpeq($subs(a, b), zero), $set1(-1));
                for c in 0..chunks {
                    let p = centre + c * $lanes;
                    let v = $loadu(base.add(p) as *const $v);
                    let hi = $adds(v, fv);
                    let lo = $subs(v, fv);
                    let q = [0, 4, 8, 12].map(|k| load(p, k));
                    let mut any = zero;
                    for i in 0..4 {
                        let (a, b) = (q[i], q[(i + 1) % 4]);
                        any = $or(any, $and(gt(a, hi), gt(b, hi)));
                        any = $or(any, $and(gt(lo, a), gt(lo, b)));
                    }
                    let dst = out.as_mut_ptr().add(c * $lanes) as *mut $v;
                    if $movemask(any) == 0 {
                        $storeu(dst, zero);
                        continue;
                    }
                    let circle: [$v; 16] = std::array::from_fn(|k| load(p, k));
                    // strength of one polarity: max over the 16 arcs of 9 of the arc's minimum
                    let arcs = |s: [$v; 16]| -> $v {
                        let m2: [$v; 16] = std::array::from_fn(|k| $min(s[k], s[(k + 1) & 15]));
                        let m4: [$v; 16] = std::array::from_fn(|k| $min(m2[k], m2[(k + 2) & 15]));
                        let mut best = zero;
                        for k in 0..16 {
                            let m8 = $min(m4[k], m4[(k + 4) & 15]);
                            best = $max(best, $min(m8, s[(k + 8) & 15]));
                        }
                        best
                    };
                    let bright = arcs(circle.map(|x| $subs(x, v)));
                    let dark = arcs(circle.map(|x| $subs(v, x)));
                    let m = $max(bright, dark);
                    $storeu(dst, $and(m, gt(m, fv)));
                }
            }
            chunks * $lanes
        }
    };
}

#[cfg(target_arch = "x86_64")]
simd_strengths!(
    sse2_strengths,
    "sse2",
    16,
    __m128i,
    _mm_loadu_si128,
    _mm_storeu_si128,
    _mm_set1_epi8,
    _mm_setzero_si128,
    _mm_and_si128,
    _mm_or_si128,
    _mm_adds_epu8,
    _mm_subs_epu8,
    _mm_min_epu8,
    _mm_max_epu8,
    _mm_cmpeq_epi8,
    _mm_andnot_si128,
    _mm_movemask_epi8
);

#[cfg(target_arch = "x86_64")]
simd_strengths!(
    avx2_strengths,
    "avx2",
    32,
    __m256i,
    _mm256_loadu_si256,
    _mm256_storeu_si256,
    _mm256_set1_epi8,
    _mm256_setzero_si256,
    _mm256_and_si256,
    _mm256_or_si256,
    _mm256_adds_epu8,
    _mm256_subs_epu8,
    _mm256_min_epu8,
    _mm256_max_epu8,
    _mm256_cmpeq_epi8,
    _mm256_andnot_si256,
    _mm256_movemask_epi8
);

/// AVX-512BW's byte comparison as a lane mask in a vector, like SSE2's and AVX2's `cmpeq`.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512bw")]
fn cmpeq_avx512(
    a: std::arch::x86_64::__m512i,
    b: std::arch::x86_64::__m512i,
) -> std::arch::x86_64::__m512i {
    use std::arch::x86_64::*;
    _mm512_movm_epi8(_mm512_cmpeq_epi8_mask(a, b))
}

/// The sign bits of a vector's bytes, like SSE2's and AVX2's `movemask`.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512bw")]
fn movemask_avx512(a: std::arch::x86_64::__m512i) -> u64 {
    std::arch::x86_64::_mm512_movepi8_mask(a)
}

#[cfg(target_arch = "x86_64")]
simd_strengths!(
    avx512_strengths,
    "avx512f,avx512bw",
    64,
    __m512i,
    _mm512_loadu_si512,
    _mm512_storeu_si512,
    _mm512_set1_epi8,
    _mm512_setzero_si512,
    _mm512_and_si512,
    _mm512_or_si512,
    _mm512_adds_epu8,
    _mm512_subs_epu8,
    _mm512_min_epu8,
    _mm512_max_epu8,
    cmpeq_avx512,
    _mm512_andnot_si512,
    movemask_avx512
);

/// The strength `m` (OpenCV's score + 1; 0 when no arc of 9 is brighter or darker at all) of
/// the pixel at `p`: the largest `t + 1` for which it is a corner at threshold `t`.
#[inline]
fn corner_strength(buf: &[u8], p: usize, offsets: &[isize; 16]) -> u8 {
    let v = buf[p];
    let c: [u8; 16] = offsets.map(|o| buf[(p as isize + o) as usize]);
    let arcs = |s: [u8; 16]| -> u8 {
        (0..16)
            .map(|k| (0..9).map(|j| s[(k + j) & 15]).min().unwrap_or(0))
            .max()
            .unwrap_or(0)
    };
    arcs(c.map(|x| x.saturating_sub(v))).max(arcs(c.map(|x| v.saturating_sub(x))))
}

/// Packs 8 bytes that are each 0 or 1 into the low 8 bits of a word (byte `i` to bit `i`):
/// the multiplication gathers every byte's bit into the top byte without carries.
#[inline]
fn pack8(bytes: [u8; 8]) -> u64 {
    u64::from_le_bytes(bytes).wrapping_mul(0x0102_0408_1020_4080) >> 56
}

/// The pixels of a [`StrengthMap`] above a threshold that beat all 8 neighbours, as one bit
/// per pixel (row-major, `words` 64-bit words per row). Pixels on the edge of the map are
/// never set: they lie on the edge of every cell rectangle containing them, where
/// [`detect_in`] checks the neighbours itself.
#[derive(Debug, Clone)]
pub(crate) struct Maxima {
    threshold: u8,
    words: usize,
    bits: Vec<u64>,
}

impl Maxima {
    /// Bits of the map columns `from..to` (at most 64) of map row `r`, bit 0 = column `from`.
    #[inline]
    fn window(&self, r: usize, from: usize, to: usize) -> u64 {
        let row = &self.bits[r * self.words..(r + 1) * self.words];
        let (w, off) = (from / 64, from % 64);
        let mut v = row[w] >> off;
        if off > 0 && w + 1 < row.len() {
            v |= row[w + 1] << (64 - off);
        }
        let len = to - from;
        if len < 64 { v & ((1u64 << len) - 1) } else { v }
    }
}

impl StrengthMap {
    /// The strict local maxima above `t` (which must be at least the map's floor).
    pub fn maxima(&self, t: u8) -> Maxima {
        let (w, h) = (self.width, self.data.len() / self.width.max(1));
        let words = w.div_ceil(64).max(1);
        let mut bits = vec![0u64; words * h];
        // one flag per pixel, padded to whole words of 8
        let mut flags = vec![0u8; w.div_ceil(8) * 8];
        for y in 1..h.saturating_sub(1) {
            let rows = [y - 1, y, y + 1].map(|r| &self.data[r * w..(r + 1) * w]);
            let bits_row = &mut bits[y * words..(y + 1) * words];
            // columns 1..done through SIMD, the rest below
            #[cfg(target_arch = "x86_64")]
            let done = maxima_simd(rows, t, bits_row);
            #[cfg(not(target_arch = "x86_64"))]
            let done = 1;
            let [up, mid, down] = rows;
            flags.fill(0);
            for j in done..w.saturating_sub(1) {
                let m = mid[j];
                let beats = (m > t)
                    & (m > up[j - 1])
                    & (m > up[j])
                    & (m > up[j + 1])
                    & (m > mid[j - 1])
                    & (m > mid[j + 1])
                    & (m > down[j - 1])
                    & (m > down[j])
                    & (m > down[j + 1]);
                flags[j] = u8::from(beats);
            }
            for (k, chunk) in flags.chunks_exact(8).enumerate().skip(done / 8) {
                let mut b = [0u8; 8];
                b.copy_from_slice(chunk);
                bits_row[k / 8] |= pack8(b) << (8 * (k % 8));
            }
        }
        Maxima {
            threshold: t,
            words,
            bits,
        }
    }
}

/// The maxima bits of map row `rows[1]` (with its neighbours `rows[0]`, `rows[2]`) for columns
/// `1..done`, 32 (AVX2, where the CPU has it) then 16 at a time; returns `done` (1 when the
/// row is too short).
#[cfg(target_arch = "x86_64")]
fn maxima_simd(rows: [&[u8]; 3], t: u8, bits_row: &mut [u64]) -> usize {
    let mut j = 1;
    if slam_simd::V3::try_new().is_some() {
        // SAFETY: the token proves the CPU has AVX2.
        j = unsafe { maxima_avx2(rows, t, bits_row, j) };
    }
    // SAFETY: SSE2 is in the x86-64 baseline.
    unsafe { maxima_sse2(rows, t, bits_row, j) }
}

/// Defines a kernel of [`maxima_simd`] for one vector width: from column `j` on, whole chunks
/// of lanes whose neighbours are inside the rows; returns the first column not done.
#[cfg(target_arch = "x86_64")]
macro_rules! simd_maxima {
    ($name:ident, $feature:literal, $lanes:literal, $v:ty, $loadu:ident, $set1:ident,
     $zero:ident, $or:ident, $subs:ident, $cmpeq:ident, $movemask:ident) => {
        #[target_feature(enable = $feature)]
        unsafe fn $name(rows: [&[u8]; 3], t: u8, bits_row: &mut [u64], mut j: usize) -> usize {
            use std::arch::x86_64::*;
            let w = rows[1].len();
            while j + $lanes < w {
                // SAFETY: the loads read columns j - 1 .. j + lanes + 1 <= w of rows of length w
                let not_greater = unsafe {
                    let load = |r: &[u8], c: usize| $loadu(r.as_ptr().add(c) as *const $v);
                    let m = load(rows[1], j);
                    let zero = $zero();
                    // m <= n exactly where the saturated difference m - n is 0
                    let le = |n: $v| $cmpeq($subs(m, n), zero);
                    let mut acc = le($set1(t as i8));
                    for r in rows {
                        acc = $or(acc, le(load(r, j - 1)));
                        acc = $or(acc, le(load(r, j + 1)));
                    }
                    acc = $or(acc, le(load(rows[0], j)));
                    acc = $or(acc, le(load(rows[2], j)));
                    $movemask(acc) as u32
                };
                let beats = u64::from(!not_greater) & (u64::MAX >> (64 - $lanes));
                let (word, off) = (j / 64, j % 64);
                bits_row[word] |= beats << off;
                if off > 64 - $lanes {
                    bits_row[word + 1] |= beats >> (64 - off);
                }
                j += $lanes;
            }
            j
        }
    };
}

#[cfg(target_arch = "x86_64")]
simd_maxima!(
    maxima_sse2,
    "sse2",
    16,
    __m128i,
    _mm_loadu_si128,
    _mm_set1_epi8,
    _mm_setzero_si128,
    _mm_or_si128,
    _mm_subs_epu8,
    _mm_cmpeq_epi8,
    _mm_movemask_epi8
);

#[cfg(target_arch = "x86_64")]
simd_maxima!(
    maxima_avx2,
    "avx2",
    32,
    __m256i,
    _mm256_loadu_si256,
    _mm256_set1_epi8,
    _mm256_setzero_si256,
    _mm256_or_si256,
    _mm256_subs_epu8,
    _mm256_cmpeq_epi8,
    _mm256_movemask_epi8
);

/// FAST with non-maximum suppression inside the rectangle `x0..x1, y0..y1` alone (OpenCV's
/// `cv::FAST` on that sub-image: pixels outside count as non-corners), keeping corners with
/// strength above `t` (at least the threshold of `maxima`, so that one set of maxima serves
/// every higher threshold). Pushes `(x, y, response)` in row-major order.
/// Inside the rectangle the neighbours are the map's, so the precomputed maxima answer; on
/// its edge, the neighbours in the rectangle are compared here.
pub(crate) fn detect_in(
    map: &StrengthMap,
    maxima: &Maxima,
    (x0, x1): (usize, usize),
    (y0, y1): (usize, usize),
    t: u8,
    out: &mut Vec<(usize, usize, u8)>,
) {
    if x1 <= x0 || y1 <= y0 {
        return;
    }
    debug_assert!(t >= maxima.threshold);
    let (c0, c1) = (x0 - map.x0, x1 - map.x0);
    let rect = (c0, c1, y0, y1);
    for y in y0..y1 {
        let row = map.row(y);
        if y == y0 || y + 1 == y1 || c1 - c0 <= 2 {
            for (j, &m) in row.iter().enumerate().take(c1).skip(c0) {
                if m > t && beats_neighbours_in(map, rect, j, y) {
                    out.push((map.x0 + j, y, m - 1));
                }
            }
            continue;
        }
        if row[c0] > t && beats_neighbours_in(map, rect, c0, y) {
            out.push((map.x0 + c0, y, row[c0] - 1));
        }
        let r = y - map.y0;
        let mut from = c0 + 1;
        while from < c1 - 1 {
            let to = (from + 64).min(c1 - 1);
            let mut bits = maxima.window(r, from, to);
            while bits != 0 {
                let j = from + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                if row[j] > t {
                    out.push((map.x0 + j, y, row[j] - 1));
                }
            }
            from = to;
        }
        let last = c1 - 1;
        if row[last] > t && beats_neighbours_in(map, rect, last, y) {
            out.push((map.x0 + last, y, row[last] - 1));
        }
    }
}

/// Whether the pixel at map column `j`, row `y` beats its 8 neighbours, those outside the
/// rectangle `(c0, c1, y0, y1)` (map columns, image rows) counting as 0.
#[inline(never)]
fn beats_neighbours_in(
    map: &StrengthMap,
    (c0, c1, y0, y1): (usize, usize, usize, usize),
    j: usize,
    y: usize,
) -> bool {
    let m = map.row(y)[j];
    let at = |j: usize, y: usize| -> u8 {
        if j < c0 || j >= c1 || y < y0 || y >= y1 {
            0
        } else {
            map.row(y)[j]
        }
    };
    let (jm, ym) = (j.wrapping_sub(1), y.wrapping_sub(1));
    [
        (jm, ym),
        (j, ym),
        (j + 1, ym),
        (jm, y),
        (j + 1, y),
        (jm, y + 1),
        (j, y + 1),
        (j + 1, y + 1),
    ]
    .iter()
    .all(|&(nj, ny)| m > at(nj, ny))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noisy(w: usize, h: usize) -> Vec<u8> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                ((x * x + 7 * y * y + 3 * x * y) / 5 % 256) as u8
                    ^ ((i * 2_654_435_761) >> 27) as u8
            })
            .collect()
    }

    /// The SIMD rows (both widths, with their overlapping last chunk) equal the scalar
    /// strengths pixel by pixel, for rows of every width from 1 to 70.
    #[test]
    fn simd_rows_equal_scalar_strengths() {
        let (w, h) = (77usize, 23usize);
        let img = noisy(w, h);
        let offsets: [isize; 16] = CIRCLE.map(|(dx, dy)| dx + dy * w as isize);
        let mut corners = 0;
        for floor in [0u8, 7, 20, 60] {
            for width in 1..=w - 6 {
                for y in 3..h - 3 {
                    let mut row = vec![0xAAu8; width];
                    strength_row(&img, y * w + 3, &offsets, floor, &mut row);
                    for (i, &m) in row.iter().enumerate() {
                        let s = corner_strength(&img, y * w + 3 + i, &offsets);
                        assert_eq!(m, if s > floor { s } else { 0 }, "{floor} ({}, {y})", i + 3);
                        corners += usize::from(m > 0);
                    }
                }
            }
        }
        assert!(corners > 1000);
    }

    #[test]
    fn pack8_gathers_one_bit_per_byte() {
        for v in 0..=255u8 {
            let bytes: Vec<u8> = (0..8).map(|i| (v >> i) & 1).collect();
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes);
            assert_eq!(pack8(b), u64::from(v));
        }
    }

    /// Non-maximum suppression inside a rectangle by its definition: a pixel of the rectangle
    /// above `t` beating all 8 neighbours, neighbours outside the rectangle counting as 0.
    fn detect_by_definition(
        map: &StrengthMap,
        (x0, x1): (usize, usize),
        (y0, y1): (usize, usize),
        t: u8,
    ) -> Vec<(usize, usize, u8)> {
        let at = |x: isize, y: isize| -> u8 {
            let inside = x >= x0 as isize && x < x1 as isize && y >= y0 as isize && y < y1 as isize;
            if inside {
                map.row(y as usize)[x as usize - map.x0]
            } else {
                0
            }
        };
        let mut out = Vec::new();
        for y in y0..y1 {
            for x in x0..x1 {
                let m = at(x as isize, y as isize);
                let max = (-1..=1)
                    .flat_map(|dy| (-1..=1).map(move |dx| (dx, dy)))
                    .filter(|&d| d != (0, 0))
                    .all(|(dx, dy)| m > at(x as isize + dx, y as isize + dy));
                if m > t && max {
                    out.push((x, y, m - 1));
                }
            }
        }
        out
    }

    /// ORB-SLAM2's per-cell FAST at a threshold equals suppression on a map of a lower floor
    /// (what makes one map per level valid for both thresholds and all overlapping cells),
    /// and the word-wise scan equals the definition on rectangles of all shapes.
    #[test]
    fn suppression_depends_only_on_corners_above_the_threshold() {
        // widths where the maxima take the AVX2, SSE2 and scalar paths
        for (w, h) in [(80usize, 60usize), (121, 60)] {
            let img: Vec<u8> = (0..w * h)
                .map(|i| ((i * 2_654_435_761) >> 26) as u8 ^ ((i % w) * 3) as u8)
                .collect();
            let (xr, yr) = ((3, w - 3), (3, h - 3));
            let low = strength_map(&img, 0, w, xr, yr, 7);
            let high = strength_map(&img, 0, w, xr, yr, 20);
            for (cx, cy) in [
                ((3, w - 3), (3, h - 3)),
                ((10, 41), (5, 36)),
                ((40, 77), (20, 57)),
                ((3, 4), (3, 57)),
                ((30, 39), (20, 21)),
            ] {
                for t in [7u8, 20, 35] {
                    let (mut a, mut b) = (Vec::new(), Vec::new());
                    detect_in(&low, &low.maxima(7), cx, cy, t, &mut a);
                    assert_eq!(
                        a,
                        detect_by_definition(&low, cx, cy, t),
                        "{cx:?} {cy:?} {t}"
                    );
                    if t >= 20 {
                        detect_in(&high, &high.maxima(20), cx, cy, t, &mut b);
                        assert_eq!(a, b);
                    }
                }
            }
            let mut all = Vec::new();
            detect_in(&low, &low.maxima(7), xr, yr, 20, &mut all);
            assert!(all.len() > 50);
        }
    }

    /// Brute-force definition: the largest t for which 9 contiguous pixels are all > v + t or
    /// all < v - t, plus one.
    fn strength_by_definition(v: i16, circle: &[i16; 16]) -> u8 {
        let mut best = 0;
        for t in 0..=255i16 {
            let corner = (0..16).any(|s| {
                (0..9).all(|k| circle[(s + k) % 16] - v > t)
                    || (0..9).all(|k| v - circle[(s + k) % 16] > t)
            });
            if corner {
                best = t + 1;
            }
        }
        best as u8
    }

    proptest::proptest! {
        #[test]
        fn strength_equals_definition(raw in proptest::collection::vec(0u8..=255, 49)) {
            // a 7x7 patch, centre 128 at (3, 3), circle pixels mostly far from the centre so
            // that corners are frequent
            let mut pixels: Vec<u8> = raw.iter().map(|&x| if x < 128 { x / 2 } else { 192 + x % 64 }).collect();
            pixels[24] = 128;
            let offsets: [isize; 16] = CIRCLE.map(|(dx, dy)| dx + dy * 7);
            let centre = 3 * 7 + 3;
            let v = i16::from(pixels[centre]);
            let circle = offsets.map(|o| i16::from(pixels[(centre as isize + o) as usize]));
            proptest::prop_assert_eq!(corner_strength(&pixels, centre, &offsets), strength_by_definition(v, &circle));
        }
    }
}
