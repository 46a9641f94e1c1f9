//! The start of a monocular map (ORB-SLAM2's `Initializer` and `CreateInitialMapMonocular`):
//! from the keypoint matches of a reference frame and a later one, a homography and a
//! fundamental matrix are fitted by RANSAC on the same samples, the model their scores favour
//! is decomposed into the motions it admits, and the reconstruction is accepted only when one
//! motion clearly triangulates the most points with enough parallax; then a bundle adjustment
//! of the two views and their points, and the scale chosen so that the median depth in the
//! reference view is 1. Until then [`initialise`] says why not ([`NotYet`]) and tracking waits.

mod bundle;
mod initialiser;
mod matching;
#[cfg(test)]
mod tests;

pub use initialiser::{
    InitialPoint, MonocularStartConfig, NotYet, TwoViewModel, TwoViewStart, initialise,
};
pub use matching::search_for_initialisation;
