//! Preconditioned conjugate gradients on the (reduced) system matrix, with the inverses of its
//! diagonal blocks (one per kept variable) as the block-Jacobi preconditioner: the iterative
//! alternative to Cholesky for large camera systems, where the factor would fill in.

use super::cholesky::NotPositiveDefinite;
use super::dot;
use super::layout::{Layout, Storage};
use super::schur::invert_spd;

/// Relative residual `‖b − Ax‖ / ‖b‖` at which the iteration stops.
const TOLERANCE: f64 = 1e-10;

/// The diagonal blocks of one layout and the CG work vectors.
pub(crate) struct Pcg {
    /// `(offset, dim)` of each kept variable.
    blocks: Vec<(usize, usize)>,
    /// The inverses of the diagonal blocks, each `dim²` column-major.
    inverses: Vec<f64>,
    scratch: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// `y = A x` for the symmetric matrix whose upper triangle `values` is laid out by `layout`.
fn symmetric_product(layout: &Layout, values: &[f64], x: &[f64], y: &mut [f64]) {
    let n = layout.reduced_dim;
    y.iter_mut().for_each(|v| *v = 0.0);
    // Entry (i, j) of the upper triangle also stands for (j, i).
    let mut add = |i: usize, j: usize, a: f64| {
        y[i] += a * x[j];
        if i != j {
            y[j] += a * x[i];
        }
    };
    for j in 0..n {
        match layout.storage {
            Storage::Dense => (0..=j).for_each(|i| add(i, j, values[j * n + i])),
            Storage::Sparse => (layout.col_ptr[j]..layout.col_ptr[j + 1])
                .for_each(|k| add(layout.row_idx[k], j, values[k])),
        }
    }
}

impl Pcg {
    pub fn new(layout: &Layout) -> Self {
        let blocks: Vec<(usize, usize)> = layout
            .offsets
            .iter()
            .zip(&layout.eliminated)
            .zip(&layout.dims)
            .filter_map(|((o, &e), &d)| o.filter(|_| !e && d > 0).map(|o| (o, d)))
            .collect();
        let len = blocks.iter().map(|(_, d)| d * d).sum();
        let largest = blocks.iter().map(|(_, d)| d * d).max().unwrap_or(0);
        let n = layout.reduced_dim;
        Self {
            blocks,
            inverses: vec![0.0; len],
            scratch: vec![0.0; largest],
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
        }
    }

    /// Solves `A x = b` in place (`rhs` holds `b`, then `x`); fails if a diagonal block is not
    /// positive definite or the iteration meets a non-positive curvature.
    pub fn solve_in_place(
        &mut self,
        layout: &Layout,
        values: &[f64],
        rhs: &mut [f64],
    ) -> Result<(), NotPositiveDefinite> {
        self.invert_diagonal_blocks(layout, values)?;
        let n = layout.reduced_dim;
        self.r.copy_from_slice(rhs);
        let b_norm = self.r.iter().map(|v| v * v).sum::<f64>().sqrt();
        rhs.iter_mut().for_each(|v| *v = 0.0);
        if b_norm == 0.0 {
            return Ok(());
        }
        self.precondition();
        self.p.copy_from_slice(&self.z);
        let mut rz = dot(&self.r, &self.z);
        for _ in 0..n.max(1) {
            symmetric_product(layout, values, &self.p, &mut self.q);
            let curvature = dot(&self.p, &self.q);
            if curvature <= 0.0 || !curvature.is_finite() {
                return Err(NotPositiveDefinite);
            }
            let alpha = rz / curvature;
            for (x, p) in rhs.iter_mut().zip(&self.p) {
                *x += alpha * p;
            }
            for (r, q) in self.r.iter_mut().zip(&self.q) {
                *r -= alpha * q;
            }
            if dot(&self.r, &self.r).sqrt() <= TOLERANCE * b_norm {
                break;
            }
            self.precondition();
            let rz_next = dot(&self.r, &self.z);
            let beta = rz_next / rz;
            rz = rz_next;
            for (p, z) in self.p.iter_mut().zip(&self.z) {
                *p = z + beta * *p;
            }
        }
        Ok(())
    }

    fn invert_diagonal_blocks(
        &mut self,
        layout: &Layout,
        values: &[f64],
    ) -> Result<(), NotPositiveDefinite> {
        let mut start = 0;
        for &(offset, d) in &self.blocks {
            let block = &mut self.inverses[start..start + d * d];
            for j in 0..d {
                // Column offset+j holds rows offset..=offset+j of the block at its end.
                let diagonal = layout.diagonal[offset + j];
                for i in 0..=j {
                    let v = values[diagonal - j + i];
                    block[j * d + i] = v;
                    block[i * d + j] = v;
                }
            }
            if !invert_spd(block, d, &mut self.scratch) {
                return Err(NotPositiveDefinite);
            }
            start += d * d;
        }
        Ok(())
    }

    /// `z = M⁻¹ r` with the block-diagonal preconditioner.
    fn precondition(&mut self) {
        let mut start = 0;
        for &(offset, d) in &self.blocks {
            let inverse = &self.inverses[start..start + d * d];
            for i in 0..d {
                self.z[offset + i] = (0..d)
                    .map(|k| inverse[k * d + i] * self.r[offset + k])
                    .sum();
            }
            start += d * d;
        }
    }
}
