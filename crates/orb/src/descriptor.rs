//! rBRIEF: 256 intensity comparisons of the learned pattern rotated by the keypoint angle,
//! computed exactly as OpenCV's `computeOrbDescriptors` / ORB-SLAM2's `computeOrbDescriptor`.

use crate::pattern::BIT_PATTERN_31;
use crate::round::cv_round;

/// A 256-bit binary descriptor; bit `i` (pattern pair `i`) is bit `i % 8` of byte `i / 8`.
pub type Descriptor = [u8; 32];

/// The pattern points as floats, first ends of the 256 pairs apart from second ends:
/// `(x, y)` of point `k` of pair `i` are `POINTS[k].0[i]`, `POINTS[k].1[i]`.
static POINTS: [([f32; 256], [f32; 256]); 2] = {
    let mut points = [([0f32; 256], [0f32; 256]); 2];
    let mut i = 0;
    while i < 256 {
        let p = BIT_PATTERN_31[i];
        points[0].0[i] = p[0] as f32;
        points[0].1[i] = p[1] as f32;
        points[1].0[i] = p[2] as f32;
        points[1].1[i] = p[3] as f32;
        i += 1;
    }
    points
};

/// Largest rotated offset of a pattern point in either coordinate (radius 18.4, rounded).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
const RADIUS: usize = 18;

/// Describes the keypoint at pixel `centre` of the blurred image `buf` (row stride `stride`),
/// oriented `angle_deg` degrees; all pattern points (radius <= 18.4) must be inside `buf`.
pub(crate) fn describe(buf: &[u8], centre: usize, stride: usize, angle_deg: f32) -> Descriptor {
    #[cfg(target_arch = "x86_64")]
    {
        // the 4-byte gathers read 3 bytes past a point
        let reach = RADIUS * stride + RADIUS;
        let fits = centre >= reach && centre + reach + 4 <= buf.len();
        if fits && slam_simd::V3::try_new().is_some() {
            // SAFETY: the token proves the CPU has AVX2; every gathered word is inside `buf`.
            return unsafe { describe_avx2(buf, centre, stride, angle_deg) };
        }
    }
    let offsets = offsets(stride, angle_deg);
    let value = |o: i32| buf[(centre as isize + o as isize) as usize];
    std::array::from_fn(|byte| {
        (0..8).fold(0u8, |acc, bit| {
            let i = 8 * byte + bit;
            acc | u8::from(value(offsets[0][i]) < value(offsets[1][i])) << bit
        })
    })
}

/// [`describe`] with the offsets in 8 lanes and the comparisons of [`compare_avx2`].
///
/// # Safety
/// As [`compare_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn describe_avx2(buf: &[u8], centre: usize, stride: usize, angle_deg: f32) -> Descriptor {
    let offsets = offsets(stride, angle_deg);
    // SAFETY: the caller's guarantee.
    unsafe { compare_avx2(buf, centre, &offsets) }
}

/// Buffer offsets of both ends of every pair, rotated by `angle_deg`: in single precision
/// without fused multiply-adds, as OpenCV (Rust never contracts `x * b + y * a`).
#[inline(always)]
fn offsets(stride: usize, angle_deg: f32) -> [[i32; 256]; 2] {
    let angle = angle_deg * (std::f64::consts::PI / 180.0) as f32;
    let (a, b) = (f64::from(angle).cos() as f32, f64::from(angle).sin() as f32);
    let stride = stride as i32;
    let mut out = [[0i32; 256]; 2];
    for (o, (xs, ys)) in out.iter_mut().zip(&POINTS) {
        for ((o, &x), &y) in o.iter_mut().zip(xs).zip(ys) {
            *o = cv_round(x * b + y * a) * stride + cv_round(x * a - y * b);
        }
    }
    out
}

/// The 256 comparisons, 8 pairs per step: both ends gathered as 32-bit words (the low byte is
/// the pixel), compared, and the lane signs packed into a descriptor byte.
///
/// # Safety
/// The CPU must have AVX2, and the 4 bytes at `centre + offset` must be inside `buf` for every
/// offset.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn compare_avx2(buf: &[u8], centre: usize, offsets: &[[i32; 256]; 2]) -> Descriptor {
    use std::arch::x86_64::*;
    let base = buf.as_ptr().wrapping_add(centre) as *const i32;
    let mut desc = [0u8; 32];
    // SAFETY: the caller guarantees every gathered word is inside `buf`.
    unsafe {
        let low = _mm256_set1_epi32(0xFF);
        let gather = |o: &[i32]| {
            let idx = _mm256_loadu_si256(o.as_ptr() as *const __m256i);
            _mm256_and_si256(_mm256_i32gather_epi32::<1>(base, idx), low)
        };
        for (byte, (first, second)) in desc
            .iter_mut()
            .zip(offsets[0].chunks_exact(8).zip(offsets[1].chunks_exact(8)))
        {
            let less = _mm256_cmpgt_epi32(gather(second), gather(first));
            *byte = _mm256_movemask_ps(_mm256_castsi256_ps(less)) as u8;
        }
    }
    desc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_radius_fits_the_edge_margin() {
        let r2 = BIT_PATTERN_31
            .iter()
            .flat_map(|p| [(p[0], p[1]), (p[2], p[3])])
            .map(|(x, y)| i32::from(x).pow(2) + i32::from(y).pow(2))
            .max()
            .unwrap_or(0);
        // each rotated coordinate is at most the radius (18.4) and rounds to at most 18, so
        // the reads of a keypoint 19 pixels from the edge stay inside the image
        assert!(f64::from(r2).sqrt() < 18.5);
        assert_eq!((f64::from(r2).sqrt() + 0.5) as usize, RADIUS);
        const { assert!(RADIUS < crate::pyramid::EDGE_THRESHOLD) };
    }

    /// The gathering path equals the scalar one (taken when the buffer is one byte too short
    /// for the 4-byte words), at all angles.
    #[test]
    fn gathered_and_scalar_bits_agree() {
        let w = 64usize;
        let img: Vec<u8> = (0..w * w)
            .map(|i| ((i as u64 * 2_654_435_761) >> 11) as u8)
            .collect();
        let c = 30 * w + 30;
        let short = &img[..c + RADIUS * w + RADIUS + 3];
        for i in 0..720 {
            let angle = i as f32 * 0.5;
            assert_eq!(
                describe(&img, c, w, angle),
                describe(short, c, w, angle),
                "{angle}"
            );
        }
    }

    #[test]
    fn bits_follow_the_pattern_order_and_rotation() {
        // intensity increasing with x: bit i set iff x1 < x2 (angle 0), iff y1 > y2 after
        // a rotation by 90 degrees (x' = -y)
        let w = 64usize;
        let img: Vec<u8> = (0..w * w).map(|i| (i % w * 3) as u8).collect();
        let c = 32 * w + 32;
        let d0 = describe(&img, c, w, 0.0);
        let d90 = describe(&img, c, w, 90.0);
        for (i, p) in BIT_PATTERN_31.iter().enumerate() {
            let bit0 = (d0[i / 8] >> (i % 8)) & 1;
            assert_eq!(bit0 == 1, p[0] < p[2], "bit {i}");
            let bit90 = (d90[i / 8] >> (i % 8)) & 1;
            assert_eq!(bit90 == 1, -p[1] < -p[3], "bit {i} at 90");
        }
    }
}
