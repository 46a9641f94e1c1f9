#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod blur;
pub mod bow;
mod descriptor;
mod distribute;
mod error;
mod extractor;
mod fast;
pub mod grid;
pub mod images;
pub mod matching;
mod orientation;
mod pattern;
mod pyramid;
mod round;
pub mod survey;
#[cfg(feature = "synthetic")]
pub mod synthetic;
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
