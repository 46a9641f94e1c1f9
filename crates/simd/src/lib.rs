#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

#[cfg(target_arch = "x86_64")]
pub use pulp::x86::{V2, V3};

/// Defines a token for V3 plus AVX-512 subsets, with pulp's `try_new` / `vectorize` contract.
macro_rules! avx512_token {
    ($(#[$doc:meta])* $name:ident, $enable:literal, $($feature:tt),+) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        #[derive(Debug, Clone, Copy)]
        pub struct $name {
            _private: (),
        }

        #[cfg(target_arch = "x86_64")]
        impl $name {
            /// The token, on a CPU with V3's features and these AVX-512 subsets.
            pub fn try_new() -> Option<Self> {
                let has = V3::is_available() $(&& std::arch::is_x86_feature_detected!($feature))+;
                has.then_some(Self { _private: () })
            }

            /// `f` compiled with the token's features.
            #[inline(always)]
            pub fn vectorize<R>(self, f: impl FnOnce() -> R) -> R {
                #[target_feature(enable = $enable)]
                fn imp<R>(f: impl FnOnce() -> R) -> R {
                    f()
                }
                // SAFETY: a token exists only where `try_new` found the features.
                unsafe { imp(f) }
            }
        }
    };
}

avx512_token!(
    /// AVX2, FMA and AVX-512F/BW (byte and word lanes: slam-orb's 64-lane FAST, 16-lane blur).
    Avx512Bw,
    "avx2,fma,avx512f,avx512bw",
    "avx512f",
    "avx512bw"
);

avx512_token!(
    /// AVX2, FMA and AVX-512F/VL: 256-bit code with 32 vector registers (slam-preint's step).
    Avx512Vl,
    "avx2,fma,avx512f,avx512vl",
    "avx512f",
    "avx512vl"
);

avx512_token!(
    /// AVX2, FMA and AVX-512F/VL/DQ: 8 `f64` lanes with one-instruction `i64` ↔ `f64`
    /// conversions (the clones of [`widest`]).
    Avx512Dq,
    "avx2,fma,avx512f,avx512vl,avx512dq",
    "avx512f",
    "avx512vl",
    "avx512dq"
);

/// `f` compiled for AVX-512 ([`Avx512Dq`]), for AVX2+FMA and for the baseline, run in the
/// widest the CPU has.
#[inline(always)]
pub fn widest<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = Avx512Dq::try_new() {
        return simd.vectorize(f);
    }
    with_v3(f)
}

/// `f` compiled for AVX2+FMA and for the baseline, run in the widest the CPU has (for scalar
/// code: hardware fused multiply-adds where `mul_add` would otherwise call a software one).
#[inline(always)]
pub fn with_v3<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = V3::try_new() {
        return simd.vectorize(f);
    }
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every token the CPU has, and the dispatchers, run the same loop to the same bits.
    #[test]
    fn every_path_gives_the_baseline_bits() {
        let xs: Vec<f64> = (0..1003).map(|i| f64::from(i).sin() * 1e3).collect();
        let run = || xs.iter().map(|x| x * 0.1 + x * x).collect::<Vec<f64>>();
        let baseline = run();
        assert_eq!(widest(run), baseline);
        assert_eq!(with_v3(run), baseline);
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(simd) = Avx512Bw::try_new() {
                assert_eq!(simd.vectorize(run), baseline);
            }
            if let Some(simd) = Avx512Vl::try_new() {
                assert_eq!(simd.vectorize(run), baseline);
            }
            if let Some(simd) = Avx512Dq::try_new() {
                assert_eq!(simd.vectorize(run), baseline);
            }
        }
    }
}
