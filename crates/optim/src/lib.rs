//! Lie groups and a Levenberg-Marquardt factor-graph solver for SLAM.
//!
//! Variables live on manifolds ([`lie::So3`], [`lie::Se3`], [`lie::Sim3`], [`lie::Se2`],
//! `nalgebra::SVector`, or your own type through [`Variable`]); factors implement [`Factor`] with
//! analytic Jacobians (or [`NumericFactor`] for prototyping), optionally behind a
//! [`RobustKernel`]. The [`Solver`] runs Levenberg-Marquardt or Gauss-Newton on dense or sparse
//! Cholesky; [`g2o`] reads and writes pose graphs with exactly GTSAM's objective.
//!
//! ```
//! use slam_optim::factors::Between;
//! use slam_optim::lie::{LieGroup, Se3};
//! use slam_optim::{FactorGraph, Solver, SqrtInformation};
//! use nalgebra::Vector6;
//!
//! let mut graph = FactorGraph::new();
//! let a = graph.add_variable(Se3::identity());
//! let b = graph.add_variable(Se3::exp(&Vector6::new(0.1, 0.0, 0.2, 1.0, 0.5, 0.0)));
//! graph.fix(a);
//! let z = Se3::exp(&Vector6::new(0.0, 0.0, 0.3, 1.0, 0.0, 0.0));
//! graph.add_factor(Between::new(a, b, &z, SqrtInformation::identity()))?;
//! let summary = Solver::default().solve(&mut graph)?;
//! assert!(summary.final_cost < 1e-12);
//! assert!(graph.value(b).unwrap().minus(&z).norm() < 1e-6);
//! # Ok::<(), slam_optim::Error>(())
//! ```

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
pub mod nist;
pub mod noise;
mod parallel;
pub mod pose_only;
pub mod robust;
pub mod solver;
pub mod synthetic;
pub mod variable;

pub use error::{Error, Result};
pub use factor::{EvalError, Factor, NumericFactor, Vars};
pub use graph::FactorGraph;
pub use noise::SqrtInformation;
pub use robust::RobustKernel;
pub use solver::{Algorithm, LinearSolver, Solver, SolverOptions, SolverSummary, Termination};
pub use variable::{Key, Values, Variable, VariableId};
