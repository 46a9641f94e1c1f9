//! The map: keyframes and map points in an arena addressed by ids, with ORB-SLAM2's
//! bookkeeping (observations in both directions, each point's medoid descriptor, mean viewing
//! direction and scale-invariance distances, the covisibility graph and its spanning tree), and
//! [`MapStore`], its one owner, which the pipeline's threads share: it holds the [`Atlas`], the
//! active map with the maps set aside before it.
//!
//! The map depends on [`Frame`](crate::Frame) (a keyframe is made from one); a frame refers to
//! map points only by [`MapPointId`].

mod atlas;
mod covisibility;
mod database;
#[cfg(feature = "serde")]
pub mod file;
#[cfg(all(test, feature = "serde"))]
mod file_tests;
pub mod ids;
mod keyframe;
mod map_point;
mod store;
#[cfg(test)]
mod tests;

pub use atlas::{Atlas, MapMerge};
pub use covisibility::{COVISIBILITY_THRESHOLD, CovisibilityGraph};
pub use database::{FEATURE_NODE_DEPTH, KeyFrameDatabase, PlaceCandidate, image_vectors};
#[cfg(feature = "serde")]
pub use file::{FORMAT_VERSION, MAGIC, MapFileProblem, VocabularyFingerprint};
pub use ids::{KeyFrameId, MapId, MapPointId};
pub use keyframe::{KeyFrame, KeyFrameImu};
pub use map_point::MapPoint;
pub use store::{Map, MapReadGuard, MapStore, MapWriteGuard};
