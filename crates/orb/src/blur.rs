//! The 7x7, sigma = 2 Gaussian blur applied before description, reproducing OpenCV's
//! `GaussianBlur` on a pyramid sub-image bit for bit (the path `cv::ORB` takes: single
//! precision separable filter, fused multiply-adds, symmetric column pass, round half to even).

use crate::pyramid::Level;
use crate::round::cv_round;

/// `cv::getGaussianKernel(7, 2.0, CV_32F)`: `exp(-(i-3)^2 / 8)` normalised in double
/// precision, then rounded to `f32`.
fn kernel() -> [f32; 7] {
    let w: [f64; 7] = std::array::from_fn(|i| {
        let x = i as f64 - 3.0;
        (-(x * x) / (2.0 * 2.0 * 2.0)).exp()
    });
    let sum: f64 = w.iter().sum();
    w.map(|v| (v / sum) as f32)
}

/// `a * b + c` rounded once, the operation of OpenCV's vectorised filter loops.
trait MulAdd {
    fn mul_add(a: f32, b: f32, c: f32) -> f32;
}

/// Hardware fused multiply-add (only used where the CPU has it).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
struct Fused;
impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

/// The same in double precision: the product of two `f32` is exact in `f64`, so the result
/// equals the fused one except for double-rounding ties (none in the row pass, whose exact
/// sums fit 53 bits).
struct Emulated;
impl MulAdd for Emulated {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        (f64::from(a) * f64::from(b) + f64::from(c)) as f32
    }
}

/// Blurs the inner image of `level` (reading its reflected margin), returning the blurred
/// inner image with the level's stride and margin layout (margin left at 0).
pub(crate) fn gaussian_7x7(level: &Level) -> Vec<u8> {
    let mut out = Vec::new();
    gaussian_7x7_into(level, &mut out);
    out
}

/// [`gaussian_7x7`] into a reused buffer: grown to the padded level if shorter (never shrunk,
/// so that the levels of the next image need no zeroing), only the inner image is written (the
/// margin and any tail keep whatever the buffer held; nothing reads them, keypoints are at
/// least `EDGE_THRESHOLD` pixels from the edge).
pub(crate) fn gaussian_7x7_into(level: &Level, out: &mut Vec<u8>) {
    #[cfg(target_arch = "x86_64")]
    {
        use slam_simd::{Avx512Bw, V3};
        if let Some(simd) = Avx512Bw::try_new() {
            return blur_avx512(simd, level, out);
        }
        if let Some(simd) = V3::try_new() {
            return blur_fma(simd, level, out);
        }
    }
    blur::<Emulated>(level, out)
}

/// The fused filter in 8 lanes.
#[cfg(target_arch = "x86_64")]
fn blur_fma(simd: slam_simd::V3, level: &Level, out: &mut Vec<u8>) {
    simd.vectorize(
        #[inline(always)]
        || blur::<Fused>(level, out),
    )
}

/// The fused filter in 16 lanes (the same operations per pixel, so the same bits).
#[cfg(target_arch = "x86_64")]
fn blur_avx512(simd: slam_simd::Avx512Bw, level: &Level, out: &mut Vec<u8>) {
    simd.vectorize(
        #[inline(always)]
        || blur::<Fused>(level, out),
    )
}

#[inline(always)]
fn blur<M: MulAdd>(level: &Level, out: &mut Vec<u8>) {
    let k = kernel();
    let (w, h, s) = (level.width, level.height, level.stride);
    let (src, origin) = level.padded();
    if out.len() < src.len() {
        out.resize(src.len(), 0);
    }
    // Horizontal pass over rows -3..h+3 with sequential taps as OpenCV's row filter, into a
    // ring of the 7 rows the vertical pass needs (small enough to stay in the L1 cache).
    let mut ring = vec![0f32; 7 * w];
    let mut line = vec![0f32; w + 6];
    for r in 0..h + 6 {
        let start = origin + r * s - 3 * s - 3;
        for (f, &p) in line.iter_mut().zip(&src[start..start + w + 6]) {
            *f = f32::from(p);
        }
        let t = &mut ring[(r % 7) * w..(r % 7 + 1) * w];
        // the 7 taps of a pixel in registers, pixels side by side in vector lanes
        let tap = |i: usize| &line[i..i + w];
        let (l0, l1, l2, l3, l4, l5, l6) = (tap(0), tap(1), tap(2), tap(3), tap(4), tap(5), tap(6));
        for x in 0..w {
            let mut a = k[0] * l0[x];
            a = M::mul_add(k[1], l1[x], a);
            a = M::mul_add(k[2], l2[x], a);
            a = M::mul_add(k[3], l3[x], a);
            a = M::mul_add(k[4], l4[x], a);
            a = M::mul_add(k[5], l5[x], a);
            a = M::mul_add(k[6], l6[x], a);
            t[x] = a;
        }
        if r < 6 {
            continue;
        }
        // Vertical pass for row y = r - 6, symmetric as OpenCV's column filter:
        // k3 * c + k2 * (r-1 + r+1) + k1 * (...) + k0 * (...).
        let y = r - 6;
        let row = |d: usize| &ring[((y + d) % 7) * w..((y + d) % 7 + 1) * w];
        let (r0, r1, r2, r3, r4, r5, r6) = (row(0), row(1), row(2), row(3), row(4), row(5), row(6));
        let dst = &mut out[origin + y * s..origin + y * s + w];
        for x in 0..w {
            let mut acc = k[3] * r3[x];
            acc = M::mul_add(k[2], r2[x] + r4[x], acc);
            acc = M::mul_add(k[1], r1[x] + r5[x], acc);
            acc = M::mul_add(k[0], r0[x] + r6[x], acc);
            dst[x] = cv_round(acc).clamp(0, 255) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_opencvs() {
        // cv2.getGaussianKernel(7, 2, cv2.CV_32F)
        let expected = [
            0.070_159_33_f32,
            0.131_074_88,
            0.190_712_82,
            0.216_105_94,
            0.190_712_82,
            0.131_074_88,
            0.070_159_33,
        ];
        for (a, b) in kernel().iter().zip(expected) {
            assert!((a - b).abs() < 1e-7, "{a} {b}");
        }
    }

    #[test]
    fn fused_and_emulated_agree() {
        let data: Vec<u8> = (0..97 * 61u32)
            .map(|i| ((i * 2_654_435_761) >> 24) as u8)
            .collect();
        let view = crate::view::GrayView::new(&data, 97, 61, 97).unwrap();
        let levels = crate::pyramid::build(&view, &[1.0]);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        blur::<Emulated>(&levels[0], &mut a);
        blur::<Fused>(&levels[0], &mut b);
        assert_eq!(a, b);
        #[cfg(target_arch = "x86_64")]
        {
            use slam_simd::{Avx512Bw, V3};
            if let Some(simd) = V3::try_new() {
                blur_fma(simd, &levels[0], &mut b);
                assert_eq!(a, b);
            }
            if let Some(simd) = Avx512Bw::try_new() {
                blur_avx512(simd, &levels[0], &mut b);
                assert_eq!(a, b);
            }
        }
    }
}
