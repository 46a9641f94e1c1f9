#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod align;
pub mod bal;
pub mod camera;
pub mod covariance;
mod error;
pub mod factor;
pub mod factors;
pub mod g2o;
pub mod graph;
pub mod lie;
mod linear;
mod linearization;
#[cfg(feature = "nist")]
pub mod nist;
pub mod noise;
mod parallel;
pub mod pose_graph;
pub mod pose_only;
pub mod reports;
pub mod robust;
pub mod solver;
#[cfg(feature = "synthetic")]
pub mod synthetic;
pub mod variable;

pub use error::{Error, Result};
pub use factor::{EvalError, EvalResult, Factor, JacobianOut, NumericFactor, Vars};
pub use graph::FactorGraph;
pub use noise::SqrtInformation;
pub use robust::RobustKernel;
pub use solver::{Algorithm, LinearSolver, Solver, SolverOptions, SolverSummary, Termination};
pub use variable::{Key, TiltRotation, Values, Variable, VariableId};
