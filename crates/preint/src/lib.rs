//! On-manifold IMU preintegration and IMU factors for slam-optim.
//!
//! The samples between two keyframes become one relative-motion measurement `ΔR, Δv, Δp` with
//! its covariance and bias Jacobians (Forster et al., "On-Manifold Preintegration for Real-Time
//! Visual-Inertial Odometry", TRO 2017), the same numbers as GTSAM's manifold
//! `PreintegratedImuMeasurements` / `PreintegratedCombinedMeasurements`.
//!
//! Integration follows GTSAM's manifold scheme sample by sample (each reading held over its `dt`
//! with the rotation before the step), or ORB-SLAM3's rule between two camera times
//! ([`Preintegrated::integrate_between`]); see [`preintegrated`] for the coordinates of the
//! covariance and [`factors`] for the residuals and the pose retraction.
//!
//! ```
//! use nalgebra::Vector3;
//! use slam_preint::{ImuBias, ImuNoise, ImuSample, NavState, Preintegrated, PreintegrationParams};
//!
//! let params = PreintegrationParams::new(ImuNoise::euroc()); // gravity (0, 0, -9.81)
//! // 0.5 s at rest, level: the accelerometer reads +g up.
//! let samples: Vec<_> = (0..=100)
//!     .map(|k| ImuSample::new(k as f64 * 0.005, Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81)))
//!     .collect();
//! let mut pim = Preintegrated::new(params, ImuBias::zero());
//! pim.integrate_between(&samples, 0.0, 0.5)?;
//! let end = pim.predict(&NavState::identity(), &ImuBias::zero());
//! assert!(end.position.norm() < 1e-12 && end.velocity.norm() < 1e-12);
//! assert!(pim.covariance()[(0, 0)] > 0.0); // 9×9, ordered [δθ, δp, δv]
//! // Between keyframes i and j of a slam-optim graph: ImuFactor::new(pose_i, vel_i, pose_j,
//! // vel_j, bias_i, &pim) and BiasRandomWalkFactor::new(bias_i, bias_j, &noise, pim.dt()).
//! # Ok::<(), slam_preint::Error>(())
//! ```

pub mod error;
pub mod factors;
mod lanes;
pub mod noise;
pub mod preintegrated;
mod so3;
mod step;
pub mod types;

pub use error::{Error, Result};
pub use factors::{BiasRandomWalkFactor, CombinedImuFactor, ImuFactor};
pub use noise::ImuNoise;
pub use preintegrated::{
    BiasJacobians, Covariance9, Covariance15, Delta, Preintegrated, PreintegratedDeltas,
    PreintegrationParams,
};
pub use types::{ImuBias, ImuSample, NavState};
