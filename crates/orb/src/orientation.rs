//! Keypoint orientation by the intensity centroid of the circular 31-pixel patch
//! (ORB-SLAM2's `IC_Angle`), with OpenCV's `fastAtan2` so angles match to the last bit.

/// Half of the 31-pixel patch.
pub(crate) const HALF_PATCH_SIZE: usize = 15;

/// `umax[v]`: half-width of row `v` of the circular patch, made symmetric in `u` and `v` the
/// way ORB-SLAM2 builds it.
pub(crate) fn umax() -> [usize; HALF_PATCH_SIZE + 1] {
    let hp = HALF_PATCH_SIZE as f64;
    let mut umax = [0usize; HALF_PATCH_SIZE + 1];
    let vmax = (hp * 2f64.sqrt() / 2.0 + 1.0).floor() as usize;
    let vmin = (hp * 2f64.sqrt() / 2.0).ceil() as usize;
    for (v, u) in umax.iter_mut().enumerate().take(vmax + 1) {
        *u = (hp * hp - (v * v) as f64).sqrt().round_ties_even() as usize;
    }
    let mut v0 = 0;
    for v in (vmin..=HALF_PATCH_SIZE).rev() {
        while umax[v0] == umax[v0 + 1] {
            v0 += 1;
        }
        umax[v] = v0;
        v0 += 1;
    }
    umax
}

/// The circular patch of the intensity centroid: ORB-SLAM2's `umax`, and for the SIMD path the
/// per-row weights of a 32-byte window starting 15 pixels left of the centre (the column
/// offset `u` inside row `v`'s half-width, 0 outside) and the row masks (1 inside).
#[derive(Debug, Clone)]
pub(crate) struct Patch {
    umax: [usize; HALF_PATCH_SIZE + 1],
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    weights: [[i8; 32]; HALF_PATCH_SIZE + 1],
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    masks: [[i8; 32]; HALF_PATCH_SIZE + 1],
}

impl Patch {
    pub fn new() -> Self {
        let umax = umax();
        let r = HALF_PATCH_SIZE as i32;
        let inside = |v: usize, j: usize| (j as i32 - r).unsigned_abs() as usize <= umax[v];
        Self {
            weights: std::array::from_fn(|v| {
                std::array::from_fn(|j| {
                    if inside(v, j) {
                        (j as i32 - r) as i8
                    } else {
                        0
                    }
                })
            }),
            masks: std::array::from_fn(|v| std::array::from_fn(|j| i8::from(inside(v, j)))),
            umax,
        }
    }
}

/// Angle in degrees `[0, 360)` of the intensity centroid around pixel `centre` of `buf`
/// (row stride `stride`); the whole patch must lie inside `buf`.
pub(crate) fn ic_angle(buf: &[u8], centre: usize, stride: usize, patch: &Patch) -> f32 {
    let r = HALF_PATCH_SIZE;
    #[cfg(target_arch = "x86_64")]
    {
        // the 32-byte windows of rows -15..=15 reach one pixel further right than the patch
        let fits = centre >= r * stride + r && centre + r * stride + 17 <= buf.len();
        if fits && slam_simd::V3::try_new().is_some() {
            // SAFETY: the token proves the CPU has AVX2; every window is inside `buf` (checked
            // above).
            let (m01, m10) = unsafe { moments_avx2(buf, centre, stride, patch) };
            return fast_atan2(m01 as f32, m10 as f32);
        }
    }
    let mid = &buf[centre - r..=centre + r];
    let mut m10: i32 = mid
        .iter()
        .zip(-(r as i32)..)
        .map(|(&p, u)| u * i32::from(p))
        .sum();
    let mut m01: i32 = 0;
    for v in 1..=r {
        let d = patch.umax[v];
        let plus = &buf[centre + v * stride - d..=centre + v * stride + d];
        let minus = &buf[centre - v * stride - d..=centre - v * stride + d];
        let mut v_sum = 0i32;
        for ((&p, &m), u) in plus.iter().zip(minus).zip(-(d as i32)..) {
            let (p, m) = (i32::from(p), i32::from(m));
            v_sum += p - m;
            m10 += u * (p + m);
        }
        m01 += v as i32 * v_sum;
    }
    fast_atan2(m01 as f32, m10 as f32)
}

/// The moments `(m01, m10)` of the patch, one row pair per step: `u * p` and the row sums as
/// `maddubs` products with the row's weights and mask (at most 2 * 255 * 15 per 16-bit
/// lane), then widened to 32 bits. Integer arithmetic, so equal to the scalar loop.
///
/// # Safety
/// The CPU must have AVX2, and `buf` must hold the 32 bytes from 15 pixels left of the centre
/// on every row within 15 of the centre's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn moments_avx2(buf: &[u8], centre: usize, stride: usize, patch: &Patch) -> (i32, i32) {
    use std::arch::x86_64::*;
    let r = HALF_PATCH_SIZE;
    let base = buf.as_ptr().wrapping_add(centre - r);
    // SAFETY: the caller guarantees the rows' windows are inside `buf`.
    unsafe {
        let row = |off: isize| _mm256_loadu_si256(base.offset(off) as *const __m256i);
        let table = |t: &[i8; 32]| _mm256_loadu_si256(t.as_ptr() as *const __m256i);
        let ones = _mm256_set1_epi16(1);
        let mut m10 =
            _mm256_madd_epi16(_mm256_maddubs_epi16(row(0), table(&patch.weights[0])), ones);
        let mut m01 = _mm256_setzero_si256();
        for v in 1..=r {
            let off = (v * stride) as isize;
            let (plus, minus) = (row(off), row(-off));
            let (w, mask) = (table(&patch.weights[v]), table(&patch.masks[v]));
            let u = _mm256_add_epi16(
                _mm256_maddubs_epi16(plus, w),
                _mm256_maddubs_epi16(minus, w),
            );
            m10 = _mm256_add_epi32(m10, _mm256_madd_epi16(u, ones));
            let d = _mm256_sub_epi16(
                _mm256_maddubs_epi16(plus, mask),
                _mm256_maddubs_epi16(minus, mask),
            );
            m01 = _mm256_add_epi32(m01, _mm256_madd_epi16(d, _mm256_set1_epi16(v as i16)));
        }
        let sum = |x: __m256i| {
            let s = _mm_add_epi32(_mm256_castsi256_si128(x), _mm256_extracti128_si256::<1>(x));
            let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b01_00_11_10>(s));
            let s = _mm_add_epi32(s, _mm_shuffle_epi32::<0b10_11_00_01>(s));
            _mm_cvtsi128_si32(s)
        };
        (sum(m01), sum(m10))
    }
}

/// OpenCV's `cv::fastAtan2`: `atan2(y, x)` in degrees `[0, 360)` by a 7th-order polynomial
/// (about 0.01 degree accurate), bit-identical to OpenCV so that descriptors rotate the same.
pub fn fast_atan2(y: f32, x: f32) -> f32 {
    const DEG: f32 = (180.0 / std::f64::consts::PI) as f32;
    let p1 = 0.999_787_87_f32 * DEG;
    let p3 = -0.325_808_4_f32 * DEG;
    let p5 = 0.155_578_66_f32 * DEG;
    let p7 = -0.044_326_555_f32 * DEG;
    let (ax, ay) = (x.abs(), y.abs());
    let eps = f64::EPSILON as f32;
    let poly = |c: f32| {
        let c2 = c * c;
        (((p7 * c2 + p5) * c2 + p3) * c2 + p1) * c
    };
    let mut a = if ax >= ay {
        poly(ay / (ax + eps))
    } else {
        90.0 - poly(ax / (ay + eps))
    };
    if x < 0.0 {
        a = 180.0 - a;
    }
    if y < 0.0 {
        a = 360.0 - a;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn umax_is_the_symmetric_circle_of_orb_slam2() {
        assert_eq!(
            umax(),
            [15, 15, 15, 15, 14, 14, 14, 13, 13, 12, 11, 10, 9, 8, 6, 3]
        );
    }

    #[test]
    fn fast_atan2_is_close_to_atan2() {
        for i in 0..3600 {
            let t = (i as f64 / 10.0).to_radians();
            let (y, x) = ((t.sin() * 1000.0) as f32, (t.cos() * 1000.0) as f32);
            let exact = (f64::from(y).atan2(f64::from(x)).to_degrees() + 360.0) % 360.0;
            let diff = (f64::from(fast_atan2(y, x)) - exact).abs();
            assert!(diff.min(360.0 - diff) < 0.02, "{i}: {diff}");
        }
    }

    #[test]
    fn centroid_points_to_the_bright_side() {
        // bright right half: angle 0; bright bottom half (y down): angle 90
        let (w, h) = (41usize, 41usize);
        let right: Vec<u8> = (0..w * h)
            .map(|i| if i % w > 20 { 200 } else { 10 })
            .collect();
        let down: Vec<u8> = (0..w * h)
            .map(|i| if i / w > 20 { 200 } else { 10 })
            .collect();
        let c = 20 * w + 20;
        let patch = Patch::new();
        let a = ic_angle(&right, c, w, &patch);
        assert!(a.min(360.0 - a) < 0.05, "{a}");
        assert!((ic_angle(&down, c, w, &patch) - 90.0).abs() < 0.05);
    }

    /// The SIMD moments equal the scalar ones (the same patch in a buffer one byte too short
    /// for the 32-byte windows takes the scalar path).
    #[test]
    fn simd_and_scalar_angles_agree() {
        let (w, h) = (53usize, 40usize);
        let patch = Patch::new();
        for seed in 0..20u64 {
            let img: Vec<u8> = (0..w * h)
                .map(|i| ((i as u64 * 2_654_435_761 + seed * 97) >> 13) as u8)
                .collect();
            for (x, y) in [(15, 15), (16, 15), (20, 20), (w - 18, h - 16)] {
                let c = y * w + x;
                let simd = ic_angle(&img, c, w, &patch);
                let mut no_simd = img.clone();
                no_simd.truncate(c + 15 * w + 16); // too short for the 32-byte windows
                assert_eq!(simd, ic_angle(&no_simd, c, w, &patch), "{x} {y}");
            }
        }
    }
}
