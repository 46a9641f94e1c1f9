//! The normal equations `(JᵀJ + λD) δ = −Jᵀr`: their block-sparse layout, assembly from the
//! linearised factors, elimination of landmark-like variables by the Schur complement, and
//! Cholesky solvers or preconditioned conjugate gradients (dense for small systems, faer's sparse supernodal or simplicial Cholesky
//! with AMD ordering for large ones, symbolic analysis done once).

mod cholesky;
mod layout;
mod pcg;
mod schur;
mod system;

pub(crate) use layout::{FactorLayout, Layout, Storage};
pub(crate) use schur::damping;
pub(crate) use system::NormalEquations;

/// The inner product of two equally long slices. Jacobian columns of reprojections have two or
/// three rows, and poses six coordinates: those lengths skip the loop (summing in the same
/// order as it).
#[inline]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    match (x, y) {
        ([x0, x1], [y0, y1]) => x0 * y0 + x1 * y1,
        ([x0, x1, x2], [y0, y1, y2]) => x0 * y0 + x1 * y1 + x2 * y2,
        ([x0, x1, x2, x3, x4, x5], [y0, y1, y2, y3, y4, y5]) => {
            x0 * y0 + x1 * y1 + x2 * y2 + x3 * y3 + x4 * y4 + x5 * y5
        }
        _ => x.iter().zip(y).map(|(a, b)| a * b).sum(),
    }
}

/// A factor's column-major Jacobian with `rows`-long columns. Kernels that take one are
/// inlined where the row count is a constant (2 or 3 for reprojections), so that the columns'
/// bounds and the inner products unroll.
#[derive(Clone, Copy)]
pub(crate) struct Columns<'a> {
    jacobian: &'a [f64],
    rows: usize,
}

impl<'a> Columns<'a> {
    #[inline(always)]
    pub fn new(jacobian: &'a [f64], rows: usize) -> Self {
        Self { jacobian, rows }
    }

    /// Column `c`.
    #[inline(always)]
    pub fn get(&self, c: usize) -> &'a [f64] {
        &self.jacobian[c * self.rows..(c + 1) * self.rows]
    }

    /// The `n` columns from `first`, sliced once: with constant sizes, taking columns of the
    /// block needs no bounds check.
    #[inline(always)]
    pub fn block(&self, first: usize, n: usize) -> Self {
        Self::new(
            &self.jacobian[first * self.rows..(first + n) * self.rows],
            self.rows,
        )
    }
}
