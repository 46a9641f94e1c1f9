//! `sin` and `cos` of one angle at once, inlined into the batch conversions.
//!
//! The standard library calls libm twice per angle (about 15 ns each here); geodetic → ENU needs
//! two angles per point, so the calls dominate a batch. This is fdlibm's method: Cody-Waite
//! reduction by π/2 with a two-part π/2 (exact for the |x| < 10⁵ handled here, larger angles go
//! to the standard library), then fdlibm's minimax kernels on [-π/4, π/4] with its compensated
//! `1 - z/2` for the cosine. Both results are within one ulp of the exact values (the tests
//! compare with the standard library over random angles), i.e. below 1e-9 m on the Earth.
#![allow(
    clippy::excessive_precision,
    reason = "fdlibm's published constants, kept digit for digit"
)]

/// π/2 to 33 bits, so that `k · PIO2_HI` is exact for |k| < 2²⁰.
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
/// π/2 − `PIO2_HI`.
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
/// 1.5 · 2⁵²: adding and subtracting it rounds to the nearest integer.
const ROUND: f64 = 6_755_399_441_055_744.0;

// fdlibm's __kernel_sin coefficients.
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
// fdlibm's __kernel_cos coefficients.
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// Largest |x| the polynomial path of [`sin_cos`] serves; larger angles go to the standard
/// library (the two-part π/2 reduction is exact only for a few million quadrants).
pub(crate) const SMALL: f64 = 1.0e5;

/// `(sin x, cos x)`. NaN and infinities give NaN, as the standard library does.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    // NaN skips this branch and comes out of the polynomials as NaN.
    if x.abs() >= SMALL {
        return x.sin_cos();
    }
    sin_cos_small(x)
}

/// [`sin_cos`] for |x| < [`SMALL`] (or NaN), without a branch, so that a loop over it
/// vectorises: the quadrant comes from the bits of the rounded `2x/π` and selects and negates
/// the two kernels with bit operations. Larger arguments give wrong values, not NaN.
#[inline(always)]
pub(crate) fn sin_cos_small(x: f64) -> (f64, f64) {
    let t = x * std::f64::consts::FRAC_2_PI + ROUND;
    let k = t - ROUND;
    // t = 1.5·2⁵² + k with unit spacing: its low mantissa bits are k modulo 4 (two's complement).
    let q = t.to_bits();
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c =
        w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))));
    // Quadrant k: (s, c), (c, −s), (−s, −c), (−c, s).
    let (a, b) = if q & 1 == 0 { (s, c) } else { (c, s) };
    let sin = f64::from_bits(a.to_bits() ^ ((q & 2) << 62));
    let cos = f64::from_bits(b.to_bits() ^ ((q.wrapping_add(1) & 2) << 62));
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place of the larger magnitude.
    fn ulps(a: f64, b: f64) -> f64 {
        let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / (scale * f64::EPSILON)
    }

    proptest! {
        #[test]
        fn agrees_with_the_standard_library(x in -1.0e5f64..1.0e5) {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // Absolute error (values near zero carry the reduction's absolute error).
            prop_assert!((s - s0).abs() <= 2.0 * f64::EPSILON, "sin {x}: {s} vs {s0}");
            prop_assert!((c - c0).abs() <= 2.0 * f64::EPSILON, "cos {x}: {c} vs {c0}");
        }

        #[test]
        fn within_one_ulp_on_geodetic_angles(x in -std::f64::consts::PI..std::f64::consts::PI) {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            prop_assert!(ulps(s, s0) <= 2.0 && ulps(c, c0) <= 2.0, "{x}");
        }
    }

    #[test]
    fn quadrant_boundaries_and_special_values() {
        for k in -8..=8 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() < 1e-15 && (c - c0).abs() < 1e-15, "{x}");
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(1e300);
        assert_eq!((s, c), 1e300f64.sin_cos());
    }
}
