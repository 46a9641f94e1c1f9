//! ORB features as ORB-SLAM2's `ORBextractor` computes them, with descriptors bit-compatible
//! with OpenCV's `cv::ORB`, and binary descriptor matching.
//!
//! ```
//! use slam_orb::{BruteForceMatcher, OrbConfig, OrbExtractor, TH_HIGH};
//!
//! let extractor = OrbExtractor::new(OrbConfig::default())?; // 1200 / 1.2 / 8 / 20 / 7
//! let image = image::GrayImage::from_fn(320, 240, |x, y| {
//!     image::Luma([((x / 8 + y / 8) % 2 * 200 + (x * y) % 37) as u8])
//! });
//! let features = extractor.extract(&image);
//! let matcher = BruteForceMatcher { max_distance: TH_HIGH, ..Default::default() };
//! let matches = matcher.match_descriptors(&features.descriptors, &features.descriptors);
//! assert!(features.len() > 500 && matches.iter().all(|m| m.distance == 0));
//! # Ok::<(), slam_orb::Error>(())
//! ```
//!
//! `OrbConfig::default()` uses FAST's minimum threshold only on pyramid levels whose corners
//! at the initial threshold do not fill their quota ([`Fallback::ShortLevels`]): on real
//! EuRoC frames that gives as many geometrically consistent matches as OpenCV's ORB, while
//! [`OrbConfig::orb_slam2`] selects exactly the keypoints of ORB-SLAM2's `ORBextractor`
//! (weak corners in every empty cell, [`Fallback::EmptyCells`]).
//!
//! [`bow`] turns an image's descriptors into a bag of words (DBoW2-compatible vocabulary,
//! ORB-SLAM2's `ORBvoc.txt` or our binary format) and finds similar images in a database.

mod blur;
pub mod bow;
mod descriptor;
mod distribute;
mod error;
mod extractor;
mod fast;
pub mod grid;
pub mod matching;
mod orientation;
mod pattern;
mod pyramid;
mod round;
mod view;

pub use descriptor::Descriptor;
pub use error::{Error, Result};
pub use extractor::{Fallback, Features, KeyPoint, OrbConfig, OrbExtractor};
pub use grid::FeatureGrid;
pub use matching::{BruteForceMatcher, Match, RotationHistogram, TH_HIGH, TH_LOW, hamming};
pub use orientation::fast_atan2;
pub use view::GrayView;

#[cfg(test)]
mod opencv_reference;
