//! Lie groups and a Levenberg-Marquardt factor-graph solver for SLAM.
//!
//! Variables live on manifolds ([`lie::So3`], [`lie::Se3`], [`lie::Sim3`], [`lie::Se2`],
//! `nalgebra::SVector`, or your own type through [`Variable`]); factors implement [`Factor`] with
//! analytic Jacobians (or [`NumericFactor`] for prototyping), optionally behind a
//! [`RobustKernel`]. The [`Solver`] runs Levenberg-Marquardt or Gauss-Newton on dense or sparse
//! Cholesky, or conjugate gradients; variables marked with [`FactorGraph::eliminate`]
//! (bundle-adjustment landmarks) are removed by the Schur complement. [`g2o`] reads and writes
//! pose graphs with exactly GTSAM's objective, [`bal`] BAL bundle-adjustment problems with
//! Ceres's, and [`pose_only`] is the per-frame tracking fast path.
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
//!
//! Bundle adjustment: `T_cw` poses, points eliminated, ORB-SLAM2's reprojection factors.
//!
//! ```
//! use slam_optim::camera::Measurement;
//! use slam_optim::factors::Reprojection;
//! use slam_optim::lie::{LieGroup, Se3};
//! use slam_optim::synthetic::EUROC_RECTIFIED;
//! use slam_optim::{FactorGraph, Solver};
//! use nalgebra::{Vector2, Vector3, Vector6};
//!
//! let mut graph = FactorGraph::new();
//! let left = graph.add_variable(Se3::identity());
//! let right = graph.add_variable(Se3::exp(&Vector6::new(0.0, 0.01, 0.0, -0.5, 0.0, 0.0)));
//! graph.fix(left);
//! graph.fix(right);
//! let point = graph.add_variable(Vector3::new(0.3, -0.2, 4.0));
//! graph.eliminate(point);
//! for (pose, pixel) in [(left, Vector2::new(400.0, 230.0)), (right, Vector2::new(340.0, 230.0))] {
//!     let m = Measurement::Mono(pixel);
//!     graph.add_factor(Reprojection::new(pose, point, EUROC_RECTIFIED, m, 1.0))?;
//! }
//! let summary = Solver::default().solve(&mut graph)?;
//! assert!(summary.final_cost < summary.initial_cost);
//! # Ok::<(), slam_optim::Error>(())
//! ```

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
pub mod pose_only;
pub mod robust;
pub mod solver;
#[cfg(feature = "synthetic")]
pub mod synthetic;
pub mod variable;

pub use error::{Error, Result};
pub use factor::{EvalError, Factor, NumericFactor, Vars};
pub use graph::FactorGraph;
pub use noise::SqrtInformation;
pub use robust::RobustKernel;
pub use solver::{Algorithm, LinearSolver, Solver, SolverOptions, SolverSummary, Termination};
pub use variable::{Key, Values, Variable, VariableId};
