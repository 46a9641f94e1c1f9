//! Four `f64` lanes holding one 3-vector (the fourth lane stays zero): the unit of the
//! per-sample step in [`crate::step`], which is written once over [`Lanes`]. Two backends: AVX2
//! with FMA (pulp's `V3` token, detected at run time; also compiled with AVX-512VL under
//! slam-simd's `Avx512Vl` token) and a portable one for every other CPU.

/// A 3-vector padded to four lanes.
pub(crate) type Col = [f64; 4];

/// The lane-wise operations the step needs.
pub(crate) trait Lanes: Copy {
    /// Four lanes in registers.
    type V: Copy;
    fn splat(self, x: f64) -> Self::V;
    fn load(self, c: Col) -> Self::V;
    fn store(self, v: Self::V) -> Col;
    fn add(self, a: Self::V, b: Self::V) -> Self::V;
    fn sub(self, a: Self::V, b: Self::V) -> Self::V;
    fn mul(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a·b + c`, fused where the backend has FMA.
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// `c − a·b`, fused where the backend has FMA.
    fn neg_mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V;
}

/// Plain arrays: the compiler maps them to whatever vector unit the target has. Multiply-adds
/// are fused where the target always has FMA (aarch64), as a software FMA would be slow.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

/// `a·b + c`, fused on targets that always have FMA.
#[inline(always)]
fn mul_add(a: f64, b: f64, c: f64) -> f64 {
    if cfg!(any(target_arch = "aarch64", target_feature = "fma")) {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

impl Lanes for Portable {
    type V = Col;
    #[inline(always)]
    fn splat(self, x: f64) -> Col {
        [x; 4]
    }
    #[inline(always)]
    fn load(self, c: Col) -> Col {
        c
    }
    #[inline(always)]
    fn store(self, v: Col) -> Col {
        v
    }
    #[inline(always)]
    fn add(self, a: Col, b: Col) -> Col {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
    }
    #[inline(always)]
    fn sub(self, a: Col, b: Col) -> Col {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
    }
    #[inline(always)]
    fn mul(self, a: Col, b: Col) -> Col {
        [a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]]
    }
    #[inline(always)]
    fn mul_add(self, a: Col, b: Col, c: Col) -> Col {
        [
            mul_add(a[0], b[0], c[0]),
            mul_add(a[1], b[1], c[1]),
            mul_add(a[2], b[2], c[2]),
            mul_add(a[3], b[3], c[3]),
        ]
    }
    #[inline(always)]
    fn neg_mul_add(self, a: Col, b: Col, c: Col) -> Col {
        [
            mul_add(-a[0], b[0], c[0]),
            mul_add(-a[1], b[1], c[1]),
            mul_add(-a[2], b[2], c[2]),
            mul_add(-a[3], b[3], c[3]),
        ]
    }
}

/// AVX2 and FMA on `__m256d`, through pulp's safe wrappers of the intrinsics (a `V3` token
/// exists only on a CPU that has the features).
#[cfg(target_arch = "x86_64")]
impl Lanes for pulp::x86::V3 {
    type V = core::arch::x86_64::__m256d;
    #[inline(always)]
    fn splat(self, x: f64) -> Self::V {
        self.avx._mm256_set1_pd(x)
    }
    #[inline(always)]
    fn load(self, c: Col) -> Self::V {
        pulp::cast(c)
    }
    #[inline(always)]
    fn store(self, v: Self::V) -> Col {
        pulp::cast(v)
    }
    #[inline(always)]
    fn add(self, a: Self::V, b: Self::V) -> Self::V {
        self.avx._mm256_add_pd(a, b)
    }
    #[inline(always)]
    fn sub(self, a: Self::V, b: Self::V) -> Self::V {
        self.avx._mm256_sub_pd(a, b)
    }
    #[inline(always)]
    fn mul(self, a: Self::V, b: Self::V) -> Self::V {
        self.avx._mm256_mul_pd(a, b)
    }
    #[inline(always)]
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        self.fma._mm256_fmadd_pd(a, b, c)
    }
    #[inline(always)]
    fn neg_mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        self.fma._mm256_fnmadd_pd(a, b, c)
    }
}
