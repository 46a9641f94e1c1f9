//! Factors: priors and relative-pose ("between") measurements on Lie-group variables, and the
//! reprojection of world points in a pinhole camera for bundle adjustment.

mod between;
mod prior;
mod reprojection;

pub use between::Between;
pub use prior::Prior;
pub use reprojection::Reprojection;
