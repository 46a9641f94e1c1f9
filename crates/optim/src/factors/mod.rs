//! Factors: priors and relative-pose ("between") measurements on Lie-group variables, and the
//! reprojection of world points in a pinhole camera for bundle adjustment, from the camera pose
//! or from the body pose through the camera extrinsic.

mod between;
mod body_reprojection;
mod observation;
mod prior;
mod reprojection;

pub use between::Between;
pub use body_reprojection::{BodyReprojection, TimeShiftedBodyReprojection};
pub use prior::Prior;
pub use reprojection::Reprojection;
