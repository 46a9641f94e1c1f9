//! Cholesky factorisation of the damped normal equations, dense or sparse.

use super::layout::{Layout, Storage};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side, Spec};
use nalgebra::DMatrix;

/// The matrix is not (numerically) positive definite.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NotPositiveDefinite;

/// The compressed-column pattern of a sparse layout's upper triangle (checked once, here).
fn pattern(layout: &Layout) -> SymbolicSparseColMat<usize> {
    let n = layout.reduced_dim;
    SymbolicSparseColMat::new_checked(n, n, layout.col_ptr.clone(), None, layout.row_idx.clone())
}

/// Mean width of the kept variables' blocks from which the supernodal factorisation is always
/// used: every block column is a ready-made supernode, and faer's dense kernels on 6-wide
/// panels beat column-by-column updates even where the fill is low (a chain like
/// parking-garage: 2.2x faster), while 3-wide Se2 blocks stay faster simplicial.
const SUPERNODAL_BLOCK_WIDTH: usize = 6;

/// faer's choice between simplicial and supernodal, forced to supernodal for wide blocks.
fn supernodal_threshold(layout: &Layout) -> SupernodalThreshold {
    let blocks = (layout.offsets.iter().zip(&layout.eliminated))
        .filter(|(offset, eliminated)| offset.is_some() && !**eliminated)
        .count();
    if blocks > 0 && layout.reduced_dim >= SUPERNODAL_BLOCK_WIDTH * blocks {
        SupernodalThreshold::FORCE_SUPERNODAL
    } else {
        SupernodalThreshold::AUTO
    }
}

/// A reusable Cholesky solver for one [`Layout`].
pub(crate) enum Cholesky {
    Dense {
        factor: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
    },
    Sparse {
        pattern: SymbolicSparseColMat<usize>,
        symbolic: Box<SymbolicCholesky<usize>>,
        l_values: Vec<f64>,
        scratch: MemBuffer,
        factored: bool,
    },
}

impl Cholesky {
    /// Prepares the solver; for sparse storage this runs the AMD ordering and the symbolic
    /// factorisation once.
    pub fn new(layout: &Layout) -> Result<Self, crate::Error> {
        Ok(match layout.storage {
            Storage::Dense => Self::Dense { factor: None },
            Storage::Sparse => {
                let pattern = pattern(layout);
                let symbolic = factorize_symbolic_cholesky(
                    pattern.as_ref(),
                    Side::Upper,
                    SymmetricOrdering::Amd,
                    CholeskySymbolicParams {
                        supernodal_flop_ratio_threshold: supernodal_threshold(layout),
                        ..Default::default()
                    },
                )
                .map_err(|e| crate::Error::LinearSolver(format!("{e:?}")))?;
                let req = StackReq::or(
                    symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Spec::default()),
                    symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
                );
                Self::Sparse {
                    pattern,
                    l_values: vec![0.0; symbolic.len_val()],
                    symbolic: Box::new(symbolic),
                    scratch: MemBuffer::new(req),
                    factored: false,
                }
            }
        })
    }

    /// Factorises the upper-triangle `values` laid out by `layout`.
    pub fn factorize(
        &mut self,
        layout: &Layout,
        values: &[f64],
    ) -> Result<(), NotPositiveDefinite> {
        let n = layout.reduced_dim;
        match self {
            Self::Dense { factor } => {
                let mut m = DMatrix::from_column_slice(n, n, values);
                m.fill_lower_triangle_with_upper_triangle();
                *factor = Some(nalgebra::Cholesky::new(m).ok_or(NotPositiveDefinite)?);
                Ok(())
            }
            Self::Sparse {
                pattern,
                symbolic,
                l_values,
                scratch,
                factored,
            } => {
                let a = SparseColMatRef::new(pattern.as_ref(), values);
                *factored = symbolic
                    .factorize_numeric_llt::<f64>(
                        l_values,
                        a,
                        Side::Upper,
                        LltRegularization::default(),
                        Par::Seq,
                        MemStack::new(scratch),
                        Spec::default(),
                    )
                    .is_ok();
                if *factored {
                    Ok(())
                } else {
                    Err(NotPositiveDefinite)
                }
            }
        }
    }

    /// Whether the last factorisation succeeded.
    pub fn is_factored(&self) -> bool {
        match self {
            Self::Dense { factor } => factor.is_some(),
            Self::Sparse { factored, .. } => *factored,
        }
    }

    /// Solves `A x = rhs` in place with the last successful factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        match self {
            Self::Dense { factor } => {
                if let Some(f) = factor {
                    let mut b = nalgebra::DVectorViewMut::from_slice(rhs, rhs.len());
                    f.solve_mut(&mut b);
                }
            }
            Self::Sparse {
                symbolic,
                l_values,
                scratch,
                factored,
                ..
            } => {
                if *factored {
                    let n = rhs.len();
                    LltRef::new(symbolic, l_values).solve_in_place_with_conj(
                        Conj::No,
                        MatMut::from_column_major_slice_mut(rhs, n, 1),
                        Par::Seq,
                        MemStack::new(scratch),
                    );
                }
            }
        }
    }
}
