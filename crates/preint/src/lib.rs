//! On-manifold IMU preintegration and IMU factors for slam-optim.
//!
//! The samples between two keyframes become one relative-motion measurement `ΔR, Δv, Δp` with
//! its covariance and bias Jacobians (Forster et al., "On-Manifold Preintegration for Real-Time
//! Visual-Inertial Odometry", TRO 2017), the same numbers as GTSAM's manifold
//! `PreintegratedImuMeasurements` / `PreintegratedCombinedMeasurements`.
//!
//! TODO usage
pub mod error;
pub mod factors;
pub mod noise;
pub mod preintegrated;
mod so3;
pub mod types;

pub use error::{Error, Result};
pub use factors::{BiasRandomWalkFactor, CombinedImuFactor, ImuFactor};
pub use noise::ImuNoise;
pub use preintegrated::{
    BiasJacobians, Covariance9, Covariance15, Delta, Preintegrated, PreintegratedDeltas,
    PreintegrationParams,
};
pub use types::{ImuBias, ImuSample, NavState};
