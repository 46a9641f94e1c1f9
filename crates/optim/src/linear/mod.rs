//! The normal equations `(JᵀJ + λD) δ = −Jᵀr`: their block-sparse layout, assembly from the
//! linearised factors, elimination of landmark-like variables by the Schur complement, and
//! Cholesky solvers or preconditioned conjugate gradients (dense for small systems, faer's sparse supernodal or simplicial Cholesky
//! with AMD ordering for large ones, symbolic analysis done once).

mod cholesky;
mod layout;
mod pcg;
mod schur;
mod system;

pub(crate) use cholesky::Cholesky;
pub(crate) use layout::{FactorLayout, Layout, Storage};
pub(crate) use schur::damping;
pub(crate) use system::NormalEquations;

/// The inner product of two equally long slices.
fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}
