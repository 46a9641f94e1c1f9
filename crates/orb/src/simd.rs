//! Run-time CPU dispatch of the x86-64 kernels, in the workspace's one style: pulp's tokens.
//! A token exists only on a CPU that has its features (`try_new` detects them once and caches
//! the answer), so holding one is the proof a kernel compiled for them needs. Loops left to the
//! compiler run inside the token's `vectorize` (a clone compiled with its features, no
//! `unsafe`); the hand-written intrinsic kernels keep their own `#[target_feature]` and are
//! called only with the token in hand.

pub(crate) use pulp::x86::{V2, V3};

/// V3 and AVX-512F/BW: the 64-lane FAST strengths and the 16-lane blur. pulp names AVX-512
/// only under its `x86-v4` cargo feature, which would also switch faer's kernels (slam-optim's
/// solver) to AVX-512, so this token adds the detection itself.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512Bw {
    _private: (),
}

impl Avx512Bw {
    /// The token, on a CPU with the features (std caches the detection).
    pub(crate) fn try_new() -> Option<Self> {
        let has = pulp::x86::V3::is_available()
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw");
        has.then_some(Self { _private: () })
    }

    /// `f` compiled with the features: pulp's `vectorize` contract.
    #[inline(always)]
    pub(crate) fn vectorize<R>(self, f: impl FnOnce() -> R) -> R {
        #[target_feature(enable = "avx2,fma,avx512f,avx512bw")]
        fn imp<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: `try_new` checked the features.
        unsafe { imp(f) }
    }
}
