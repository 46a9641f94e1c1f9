#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod error;
pub mod factors;
mod lanes;
pub mod noise;
pub mod preintegrated;
mod so3;
mod step;
pub mod types;

pub use error::{Error, Result};
pub use factors::{
    BiasPrior, BiasRandomWalkFactor, CombinedImuFactor, ImuFactor, InertialStateKeys,
};
pub use noise::ImuNoise;
pub use preintegrated::{
    BiasJacobians, Covariance9, Covariance15, Delta, Preintegrated, PreintegratedDeltas,
    PreintegrationParams,
};
pub use types::{ImuBias, ImuSample, NavState};
