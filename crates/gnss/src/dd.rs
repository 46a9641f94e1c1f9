//! Double-double arithmetic (an unevaluated sum `hi + lo` of two `f64`, about 106 bits) for the
//! few conversions that must be correctly rounded: geodetic → ECEF and the Newton refinement of
//! ECEF → geodetic (see [`crate::wgs84`]). The products are exact through `f64::mul_add`
//! (Knuth's and Dekker's error-free transformations; Shewchuk 1997, Hida-Li-Bailey's QD).
//! Everything is inlined into callers compiled with FMA (see `wgs84`): without it `mul_add` is
//! a call into libm, about ten times slower, with the same (exact) result.

use std::ops::{Add, Mul, Neg, Sub};

/// `hi + lo` with `|lo| ≤ ulp(hi) / 2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Dd {
    pub hi: f64,
    pub lo: f64,
}

/// `a + b = s + e` exactly (Knuth's two-sum).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a + b = s + e` exactly when `|a| ≥ |b|` (Dekker's fast two-sum).
#[inline(always)]
fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

/// `a · b = p + e` exactly.
#[inline(always)]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

impl Dd {
    /// `s + e` as a normalised pair, for `|s| ≥ |e|` (the last step of every operation).
    #[inline(always)]
    fn renormalised(s: f64, e: f64) -> Self {
        let (hi, lo) = fast_two_sum(s, e);
        Self { hi, lo }
    }

    pub const fn from_f64(x: f64) -> Self {
        Self { hi: x, lo: 0.0 }
    }

    /// `x / d` for `f64`s, to double-double precision.
    #[cfg(test)]
    pub fn ratio(x: f64, d: f64) -> Self {
        let q = x / d;
        let r = (-q).mul_add(d, x);
        Self::renormalised(q, r / d)
    }

    /// The nearest `f64` (`hi` of a normalised pair).
    #[inline(always)]
    pub fn to_f64(self) -> f64 {
        self.hi
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        let s = self.hi.sqrt();
        // One Newton step from the f64 root: s + (x − s²) / 2s.
        let (p, e) = two_prod(s, s);
        let r = ((self.hi - p) - e) + self.lo;
        Self::renormalised(s, r / (2.0 * s))
    }

    /// `x / self` for an `f64` numerator.
    #[inline(always)]
    pub fn recip_mul(self, x: f64) -> Self {
        let q = x / self.hi;
        let r = Self::from_f64(x) - self * q;
        Self::renormalised(q, r.hi / self.hi)
    }
}

impl Add for Dd {
    type Output = Dd;
    #[inline(always)]
    fn add(self, b: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, b.hi);
        let (t, f) = two_sum(self.lo, b.lo);
        let (s, e) = fast_two_sum(s, e + t);
        Self::renormalised(s, e + f)
    }
}

impl Add<f64> for Dd {
    type Output = Dd;
    #[inline(always)]
    fn add(self, b: f64) -> Dd {
        let (s, e) = two_sum(self.hi, b);
        Self::renormalised(s, e + self.lo)
    }
}

impl Neg for Dd {
    type Output = Dd;
    #[inline(always)]
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Sub for Dd {
    type Output = Dd;
    #[inline(always)]
    fn sub(self, b: Dd) -> Dd {
        self + (-b)
    }
}

impl Mul for Dd {
    type Output = Dd;
    #[inline(always)]
    fn mul(self, b: Dd) -> Dd {
        let (p, e) = two_prod(self.hi, b.hi);
        let e = e + (self.hi * b.lo + self.lo * b.hi);
        Self::renormalised(p, e)
    }
}

impl Mul<f64> for Dd {
    type Output = Dd;
    #[inline(always)]
    fn mul(self, b: f64) -> Dd {
        let (p, e) = two_prod(self.hi, b);
        Self::renormalised(p, e + self.lo * b)
    }
}

/// π/2 in four parts (fdlibm's `pio2_1`, `pio2_2`, `pio2_3`, `pio2_3t`; their sum is π/2 to
/// 7e-49): the first three have at most 33 significant bits, so `k · part` is exact for
/// |k| < 2²⁰; the last product is split exactly by `two_prod`.
#[allow(
    clippy::excessive_precision,
    reason = "fdlibm's published constants, kept digit for digit"
)]
const PIO2: [f64; 4] = [
    1.570_796_326_734_125_614_17e+00,
    6.077_100_506_303_965_976_60e-11,
    2.022_266_248_711_166_455_80e-21,
    8.478_427_660_368_899_569_97e-32,
];

/// `(sin x, cos x)` to double-double precision (absolute error below 1e-21, far below the
/// 1.1e-16 of an ulp) for |x| < 10⁵; larger angles fall back to the standard library's `f64`
/// values. NaN gives NaN.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (Dd, Dd) {
    if x.abs() >= 1.0e5 || x.is_nan() {
        let (s, c) = x.sin_cos();
        return (Dd::from_f64(s), Dd::from_f64(c));
    }
    let k = (x * std::f64::consts::FRAC_2_PI).round();
    // x − k·π/2: each product is exact, the first difference is exact (Sterbenz), the others
    // accumulate in double-double.
    let mut r = Dd::from_f64(x - k * PIO2[0]);
    r = r + (-k * PIO2[1]);
    r = r + (-k * PIO2[2]);
    let (p, e) = two_prod(-k, PIO2[3]);
    r = r + Dd { hi: p, lo: e };
    let (s, c) = kernel(r);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// sin and cos of |r| ≤ π/4 by their Taylor series: the terms to z³ (z = r²) in
/// double-double, the tail (below 4e-6 of the result) in `f64`, where its rounding is below
/// 5e-22 — a millionth of an ulp, all that correct rounding needs; the series stop at r²³/23!
/// and r²²/22! (the first omitted term, r²⁴/24!, is below 5e-27).
#[inline(always)]
fn kernel(r: Dd) -> (Dd, Dd) {
    const HEAD: usize = 3;
    let z = r * r;
    let zf = z.hi;
    // Tails: Σ_{n>HEAD} (−1)ⁿ z^(n−HEAD−1) / (2n+1)! and / (2n)!.
    let mut st = 0.0;
    let mut ct = 0.0;
    for n in (HEAD + 1..=11).rev() {
        st = st * zf + sign(n) * INV_FACTORIAL[2 * n + 1].hi;
        ct = ct * zf + sign(n) * INV_FACTORIAL[2 * n].hi;
    }
    let mut s = Dd::from_f64(st);
    let mut c = Dd::from_f64(ct);
    for n in (0..=HEAD).rev() {
        s = INV_FACTORIAL[2 * n + 1] * sign(n) + z * s;
        c = INV_FACTORIAL[2 * n] * sign(n) + z * c;
    }
    (r * s, c)
}

#[inline(always)]
fn sign(n: usize) -> f64 {
    if n.is_multiple_of(2) { 1.0 } else { -1.0 }
}

/// `1 / k!` for k = 0..=23 in double-double (mpmath, 60 digits; the test
/// `inverse_factorials` recomputes them).
const INV_FACTORIAL: [Dd; 24] = [
    Dd { hi: 1.0, lo: 0.0 },
    Dd { hi: 1.0, lo: 0.0 },
    Dd { hi: 0.5, lo: 0.0 },
    Dd {
        hi: 0.16666666666666666,
        lo: 9.25185853854297e-18,
    },
    Dd {
        hi: 0.041666666666666664,
        lo: 2.3129646346357427e-18,
    },
    Dd {
        hi: 0.008333333333333333,
        lo: 1.1564823173178714e-19,
    },
    Dd {
        hi: 0.001388888888888889,
        lo: -5.300543954373577e-20,
    },
    Dd {
        hi: 0.0001984126984126984,
        lo: 1.7209558293420705e-22,
    },
    Dd {
        hi: 2.48015873015873e-05,
        lo: 2.1511947866775882e-23,
    },
    Dd {
        hi: 2.7557319223985893e-06,
        lo: -1.858393274046472e-22,
    },
    Dd {
        hi: 2.755731922398589e-07,
        lo: 2.3767714622250297e-23,
    },
    Dd {
        hi: 2.505210838544172e-08,
        lo: -1.448814070935912e-24,
    },
    Dd {
        hi: 2.08767569878681e-09,
        lo: -1.20734505911326e-25,
    },
    Dd {
        hi: 1.6059043836821613e-10,
        lo: 1.2585294588752098e-26,
    },
    Dd {
        hi: 1.1470745597729725e-11,
        lo: 2.0655512752830745e-28,
    },
    Dd {
        hi: 7.647163731819816e-13,
        lo: 7.03872877733453e-30,
    },
    Dd {
        hi: 4.779477332387385e-14,
        lo: 4.399205485834081e-31,
    },
    Dd {
        hi: 2.8114572543455206e-15,
        lo: 1.6508842730861433e-31,
    },
    Dd {
        hi: 1.5619206968586225e-16,
        lo: 1.1910679660273754e-32,
    },
    Dd {
        hi: 8.22063524662433e-18,
        lo: 2.2141894119604265e-34,
    },
    Dd {
        hi: 4.110317623312165e-19,
        lo: 1.4412973378659527e-36,
    },
    Dd {
        hi: 1.9572941063391263e-20,
        lo: -1.3643503830087908e-36,
    },
    Dd {
        hi: 8.896791392450574e-22,
        lo: -7.911402614872376e-38,
    },
    Dd {
        hi: 3.868170170630684e-23,
        lo: -8.843177655482344e-40,
    },
];

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn inverse_factorials() {
        // 1/k! = (1/(k−1)!) / k, the division done as q + (x − q·k)/k in double-double.
        let mut f = Dd::from_f64(1.0);
        for (k, c) in INV_FACTORIAL.iter().enumerate().skip(1) {
            let q = f.hi / k as f64;
            let rest = f - Dd::from_f64(q) * k as f64;
            f = Dd::from_f64(q) + rest.hi / k as f64;
            let d = *c - f;
            assert!((d.hi + d.lo).abs() <= 1e-30 * c.hi, "{k}: {c:?} vs {f:?}");
        }
    }

    #[test]
    fn exact_products_and_sums() {
        let a = Dd::ratio(1.0, 3.0);
        let b = a * 3.0;
        assert!((b.hi - 1.0).abs() <= f64::EPSILON && (b.hi - 1.0 + b.lo).abs() < 1e-31);
        let r = Dd::from_f64(2.0).sqrt();
        let sq = r * r;
        assert!((sq.hi - 2.0 + sq.lo).abs() < 1e-30, "{sq:?}");
        let q = Dd::from_f64(3.0).recip_mul(1.0);
        assert!((q - a).hi.abs() < 1e-32);
    }

    proptest! {
        /// sin² + cos² = 1 to double-double precision, and the high parts are the standard
        /// library's values to the ulp (both are rounded versions of the same numbers).
        #[test]
        fn pythagoras_and_agreement(x in -1.0e5f64..1.0e5) {
            let (s, c) = sin_cos(x);
            let one = s * s + c * c;
            prop_assert!((one.hi - 1.0 + one.lo).abs() < 1e-21, "{x}: {one:?}");
            let (s0, c0) = x.sin_cos();
            prop_assert!((s.hi - s0).abs() <= f64::EPSILON && (c.hi - c0).abs() <= f64::EPSILON);
        }

        /// sin(a + b) = sin a cos b + cos a sin b with b exactly 2⁻³⁰ (an identity that checks
        /// the low parts, not only the high ones).
        #[test]
        fn addition_theorem(a in -3.2f64..3.2) {
            let b = (2.0f64).powi(-30);
            let (sa, ca) = sin_cos(a);
            let (sb, cb) = sin_cos(b);
            let (sab, _) = sin_cos(a + b);
            // a + b is exact unless a is tiny: skip those.
            prop_assume!((a + b) - a == b);
            let d = sab - (sa * cb + ca * sb);
            prop_assert!((d.hi + d.lo).abs() < 1e-21, "{a}: {d:?}");
        }
    }
}
