//! rBRIEF: 256 intensity comparisons of the learned pattern rotated by the keypoint angle,
//! computed exactly as OpenCV's `computeOrbDescriptors` / ORB-SLAM2's `computeOrbDescriptor`.

use crate::pattern::BIT_PATTERN_31;
use crate::round::cv_round;

/// A 256-bit binary descriptor; bit `i` (pattern pair `i`) is bit `i % 8` of byte `i / 8`.
pub type Descriptor = [u8; 32];

/// The 512 pattern points as floats: point `2i` and `2i + 1` are the two ends of pair `i`.
const POINTS: ([f32; 512], [f32; 512]) = {
    let mut xs = [0f32; 512];
    let mut ys = [0f32; 512];
    let mut i = 0;
    while i < 256 {
        let p = BIT_PATTERN_31[i];
        xs[2 * i] = p[0] as f32;
        ys[2 * i] = p[1] as f32;
        xs[2 * i + 1] = p[2] as f32;
        ys[2 * i + 1] = p[3] as f32;
        i += 1;
    }
    (xs, ys)
};

/// Describes the keypoint at pixel `centre` of the blurred image `buf` (row stride `stride`),
/// oriented `angle_deg` degrees; all pattern points (radius <= 18.4) must be inside `buf`.
pub(crate) fn describe(buf: &[u8], centre: usize, stride: usize, angle_deg: f32) -> Descriptor {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2. (Wider vectors only: Rust never contracts the
        // multiply-adds below into FMAs, so the offsets round as OpenCV's.)
        return unsafe { describe_avx2(buf, centre, stride, angle_deg) };
    }
    describe_with(buf, centre, stride, angle_deg)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn describe_avx2(buf: &[u8], centre: usize, stride: usize, angle_deg: f32) -> Descriptor {
    describe_with(buf, centre, stride, angle_deg)
}

#[inline(always)]
fn describe_with(buf: &[u8], centre: usize, stride: usize, angle_deg: f32) -> Descriptor {
    let angle = angle_deg * (std::f64::consts::PI / 180.0) as f32;
    let (a, b) = (f64::from(angle).cos() as f32, f64::from(angle).sin() as f32);
    // Rotated sample offsets, in single precision without fused multiply-adds as OpenCV.
    let stride = stride as i32;
    let (xs, ys) = (&POINTS.0, &POINTS.1);
    let mut offsets = [0i32; 512];
    for ((o, &x), &y) in offsets.iter_mut().zip(xs).zip(ys) {
        *o = cv_round(x * b + y * a) * stride + cv_round(x * a - y * b);
    }
    let value = |o: i32| buf[(centre as isize + o as isize) as usize];
    let mut desc = [0u8; 32];
    for (byte, pairs) in desc.iter_mut().zip(offsets.chunks_exact(16)) {
        for (bit, p) in pairs.chunks_exact(2).enumerate() {
            *byte |= u8::from(value(p[0]) < value(p[1])) << bit;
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
        const { assert!(18 < crate::pyramid::EDGE_THRESHOLD) };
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
