//! Sparse linear least squares over one block of `D` unknowns (times `K` right-hand sides) per
//! vertex, some vertices known: both linear steps of the chordal initialisation (rotations,
//! then positions) are of this form.

use crate::error::{Error, Result};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use nalgebra::SMatrix;

/// The normal equations of `Σ ‖A_i x_i + A_j x_j − c‖²_W` over the free vertices' blocks `x`
/// (`D x K` each), the known vertices' blocks moved to the right-hand side.
pub(crate) struct BlockLeastSquares<const D: usize, const K: usize> {
    /// Column block of each vertex among the unknowns; `None` for a known vertex.
    block: Vec<Option<usize>>,
    /// Each vertex's value: the given one for known vertices (zero for free ones until solved).
    values: Vec<SMatrix<f64, D, K>>,
    /// Lower triangle of `Σ Aᵀ W A` (duplicates are summed when the matrix is built).
    lower: Vec<Triplet<usize, usize, f64>>,
    /// `Σ Aᵀ W (c − A_known x_known)`, `D · free` rows by `K` columns.
    rhs: Mat<f64>,
}

impl<const D: usize, const K: usize> BlockLeastSquares<D, K> {
    /// A problem over `values.len()` vertices; those with `known[i]` keep `values[i]`.
    pub(crate) fn new(values: Vec<SMatrix<f64, D, K>>, known: &[bool]) -> Self {
        let mut free = 0;
        let block = known
            .iter()
            .map(|&k| {
                (!k).then(|| {
                    free += 1;
                    free - 1
                })
            })
            .collect();
        Self {
            block,
            values,
            lower: Vec::new(),
            rhs: Mat::zeros(D * free, K),
        }
    }

    /// Adds the term `‖A_i x_i + A_j x_j − c‖²_W`.
    pub(crate) fn add(
        &mut self,
        (i, a_i): (usize, &SMatrix<f64, D, D>),
        (j, a_j): (usize, &SMatrix<f64, D, D>),
        w: &SMatrix<f64, D, D>,
        c: &SMatrix<f64, D, K>,
    ) {
        let ends = [(i, a_i), (j, a_j)];
        let mut target = *c;
        for (v, a) in ends {
            if self.block[v].is_none() {
                target -= a * self.values[v];
            }
        }
        for (p, (vp, ap)) in ends.iter().enumerate() {
            let Some(bp) = self.block[*vp] else { continue };
            let g = ap.transpose() * w * target;
            for r in 0..D {
                for k in 0..K {
                    self.rhs[(bp * D + r, k)] += g[(r, k)];
                }
            }
            for (vq, aq) in &ends[..=p] {
                let Some(bq) = self.block[*vq] else { continue };
                let h = ap.transpose() * w * *aq;
                self.push_block(bp, bq, &h);
            }
        }
    }

    /// Adds block `(bp, bq)` (and by symmetry `(bq, bp)`) to the lower triangle.
    fn push_block(&mut self, bp: usize, bq: usize, h: &SMatrix<f64, D, D>) {
        for r in 0..D {
            for c in 0..D {
                let (row, col) = (bp * D + r, bq * D + c);
                let (row, col, v) = if row >= col {
                    (row, col, h[(r, c)])
                } else if bp == bq {
                    continue;
                } else {
                    (col, row, h[(r, c)])
                };
                self.lower.push(Triplet::new(row, col, v));
            }
        }
    }

    /// The minimiser: every vertex's block, the known ones as given.
    pub(crate) fn solve(mut self) -> Result<Vec<SMatrix<f64, D, K>>> {
        let n = self.rhs.nrows();
        if n > 0 {
            let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &self.lower)
                .map_err(|e| Error::LinearSolver(format!("{e:?}")))?;
            let llt = matrix.sp_cholesky(Side::Lower).map_err(|_| {
                Error::Degenerate(
                    "the pose graph's linear initialisation is singular (an unconstrained vertex)"
                        .into(),
                )
            })?;
            llt.solve_in_place(self.rhs.as_mut());
        }
        for (v, block) in self.block.iter().enumerate() {
            if let Some(b) = block {
                self.values[v] = SMatrix::from_fn(|r, k| self.rhs[(b * D + r, k)]);
            }
        }
        Ok(self.values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    #[test]
    fn a_chain_with_one_known_end_is_solved_exactly() {
        // x1 − x0 = (1, 2), x2 − x1 = (3, −1), x0 = (5, 5) known.
        let values = vec![Vector2::new(5.0, 5.0), Vector2::zeros(), Vector2::zeros()];
        let mut ls = BlockLeastSquares::<2, 1>::new(values, &[true, false, false]);
        let (minus, plus, w) = (
            -Matrix2::identity(),
            Matrix2::identity(),
            Matrix2::identity(),
        );
        ls.add((0, &minus), (1, &plus), &w, &Vector2::new(1.0, 2.0));
        ls.add(
            (1, &minus),
            (2, &plus),
            &(w * 3.0),
            &Vector2::new(3.0, -1.0),
        );
        let x = ls.solve().unwrap();
        assert!((x[1] - Vector2::new(6.0, 7.0)).amax() < 1e-12);
        assert!((x[2] - Vector2::new(9.0, 6.0)).amax() < 1e-12);
    }

    #[test]
    fn an_unconstrained_vertex_is_reported() {
        let values = vec![Vector2::zeros(); 2];
        let ls = BlockLeastSquares::<2, 1>::new(values, &[false, false]);
        assert!(matches!(ls.solve(), Err(Error::Degenerate(_))));
    }
}
