//! Four `f64` lanes holding one 3-vector (the fourth lane stays zero): the unit of the
//! per-sample step in [`crate::step`], which is written once over [`Lanes`]. Two backends: AVX2
//! with FMA (pulp's `V3` token, detected at run time) and a portable one for every other CPU.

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

/// Plain arrays of the three used lanes: the compiler maps them to whatever vector unit the
/// target has (computing the padding lane too was 40 % slower on SSE2).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl Lanes for Portable {
    type V = [f64; 3];
    #[inline(always)]
    fn splat(self, x: f64) -> Self::V {
        [x; 3]
    }
    #[inline(always)]
    fn load(self, c: Col) -> Self::V {
        [c[0], c[1], c[2]]
    }
    #[inline(always)]
    fn store(self, v: Self::V) -> Col {
        [v[0], v[1], v[2], 0.0]
    }
    #[inline(always)]
    fn add(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
    }
    #[inline(always)]
    fn sub(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }
    #[inline(always)]
    fn mul(self, a: Self::V, b: Self::V) -> Self::V {
        [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
    }
    #[inline(always)]
    fn mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        self.add(self.mul(a, b), c)
    }
    #[inline(always)]
    fn neg_mul_add(self, a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        self.sub(c, self.mul(a, b))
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
