//! The damped normal equations `(JᵀJ + λD) δ = −Jᵀr` of one linearisation, solved directly or
//! through the Schur complement of the eliminated variables.

use super::cholesky::{Cholesky, NotPositiveDefinite};
use super::layout::Layout;
use super::pcg::Pcg;
use super::schur::{Schur, damping};
use crate::linearization::Linearization;

/// The assembled system and the solvers that reuse their symbolic analysis across iterations.
pub(crate) struct NormalEquations {
    /// `Jᵀr` over all of δ.
    pub gradient: Vec<f64>,
    /// The diagonal of `JᵀJ` over all of δ (Marquardt's damping scale).
    pub diagonal: Vec<f64>,
    /// Upper triangle of the kept variables' `JᵀJ` in the layout's storage.
    hessian: Vec<f64>,
    damped: Vec<f64>,
    solver: MatrixSolver,
    schur: Option<Schur>,
}

/// How the (reduced) system matrix is solved.
enum MatrixSolver {
    Cholesky(Cholesky),
    Iterative(Pcg),
}

impl NormalEquations {
    /// Work space for `layout`, solved by Cholesky (the sparse symbolic analysis runs once) or
    /// by conjugate gradients.
    pub fn new(layout: &Layout, iterative: bool) -> crate::Result<Self> {
        Ok(Self {
            gradient: vec![0.0; layout.dim],
            diagonal: vec![0.0; layout.dim],
            hessian: vec![0.0; layout.len],
            damped: vec![0.0; layout.len],
            solver: if iterative {
                MatrixSolver::Iterative(Pcg::new(layout))
            } else {
                MatrixSolver::Cholesky(Cholesky::new(layout)?)
            },
            schur: Schur::new(layout),
        })
    }

    /// Sums the factors' contributions (in factor order, so deterministically).
    pub fn assemble(&mut self, layout: &Layout, lin: &Linearization, parallel: bool) {
        self.hessian.iter_mut().for_each(|x| *x = 0.0);
        self.gradient.iter_mut().for_each(|x| *x = 0.0);
        for (i, f) in layout.factors.iter().enumerate() {
            layout.scatter(
                f,
                lin.residual(i),
                lin.jacobian(i),
                &mut self.hessian,
                &mut self.gradient,
            );
        }
        for (d, &index) in self.diagonal.iter_mut().zip(&layout.diagonal) {
            *d = self.hessian[index];
        }
        if let Some(schur) = &mut self.schur {
            schur.assemble(layout, lin, parallel);
            schur.write_diagonal(&mut self.diagonal);
        }
    }

    /// Factorises the undamped matrix (covariances; built without elimination and with
    /// `iterative = false`) and returns the factor to solve with.
    pub fn factorize_undamped(
        &mut self,
        layout: &Layout,
    ) -> Result<&mut Cholesky, NotPositiveDefinite> {
        match &mut self.solver {
            MatrixSolver::Cholesky(cholesky) => {
                cholesky.factorize(layout, &self.hessian)?;
                Ok(cholesky)
            }
            MatrixSolver::Iterative(_) => Err(NotPositiveDefinite),
        }
    }

    /// Solves `F δ = −Jᵀr` into `step` with the factor `F` of the last [`solve`](Self::solve),
    /// without factorising the current matrix (the Schur complement takes the blocks of the
    /// last reduction instead of reducing it again). `false` without such a factor or when
    /// conjugate gradients solve the system (their iterations need the current matrix).
    pub fn solve_with_last_factor(&mut self, layout: &Layout, step: &mut [f64]) -> bool {
        let MatrixSolver::Cholesky(cholesky) = &mut self.solver else {
            return false;
        };
        if !cholesky.is_factored() {
            return false;
        }
        for (s, g) in step.iter_mut().zip(&self.gradient) {
            *s = -g;
        }
        let reduced = layout.reduced_dim;
        if let Some(schur) = &self.schur
            && !schur.reduce_rhs_with_last(&self.gradient, &mut step[..reduced])
        {
            return false;
        }
        cholesky.solve_in_place(&mut step[..reduced]);
        if let Some(schur) = &mut self.schur {
            schur.back_substitute_with_last(&self.gradient, step);
        }
        true
    }

    /// Solves `(JᵀJ + λ·diag) δ = −Jᵀr` into `step` (all of δ).
    pub fn solve(
        &mut self,
        layout: &Layout,
        lambda: f64,
        step: &mut [f64],
        parallel: bool,
    ) -> Result<(), NotPositiveDefinite> {
        self.damped.copy_from_slice(&self.hessian);
        for (&index, &d) in layout.diagonal.iter().zip(&self.diagonal) {
            self.damped[index] += damping(lambda, d);
        }
        let reduced = layout.reduced_dim;
        for (s, g) in step.iter_mut().zip(&self.gradient) {
            *s = -g;
        }
        if let Some(schur) = &mut self.schur
            && !schur.reduce(
                layout,
                lambda,
                &self.gradient,
                &mut self.damped,
                &mut step[..reduced],
                parallel,
            )
        {
            return Err(NotPositiveDefinite);
        }
        match &mut self.solver {
            MatrixSolver::Cholesky(cholesky) => {
                cholesky.factorize(layout, &self.damped)?;
                cholesky.solve_in_place(&mut step[..reduced]);
            }
            MatrixSolver::Iterative(pcg) => {
                pcg.solve_in_place(layout, &self.damped, &mut step[..reduced])?;
            }
        }
        if let Some(schur) = &mut self.schur {
            schur.back_substitute(&self.gradient, step, parallel);
        }
        Ok(())
    }
}
