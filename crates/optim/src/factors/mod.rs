//! Factors: priors and relative-pose ("between") measurements on Lie-group variables, and the
//! reprojection of world points in a pinhole camera for bundle adjustment, from the camera pose
//! or from the body pose through the camera extrinsic, and the measured position of a point a
//! pose carries (a GPS antenna).

mod between;
mod body_reprojection;
mod observation;
mod position_prior;
mod prior;
mod reprojection;

pub use between::Between;
pub use body_reprojection::{BodyReprojection, TimeShiftedBodyReprojection};
pub use position_prior::PositionPrior;
pub use prior::Prior;
pub use reprojection::Reprojection;
