//! Bag of binary words for place recognition, compatible with DBoW2 as ORB-SLAM2 uses it:
//! a vocabulary tree of k-medians clusters of ORB descriptors ([`Vocabulary`], trained by
//! [`Vocabulary::train`] or loaded from ORB-SLAM2's `ORBvoc.txt` or our binary format), the
//! transform of an image's descriptors into a tf-idf weighted [`BowVector`] and a
//! [`FeatureVector`] (its direct index), DBoW2's scores ([`Scoring`]), and an image
//! [`Database`] with an inverted index, removal and BoW-guided matching.
//!
//! ```
//! use slam_orb::bow::{Database, TrainConfig, TreeShape, Vocabulary};
//!
//! // three "images" of 300 pseudo-random descriptors each
//! let mut s = 0x9E37_79B9_7F4A_7C15u64;
//! let mut byte = move || { s ^= s << 13; s ^= s >> 7; s ^= s << 17; s as u8 };
//! let mut image = || -> Vec<[u8; 32]> { (0..300).map(|_| std::array::from_fn(|_| byte())).collect() };
//! let images = vec![image(), image(), image()];
//! let config = TrainConfig { shape: TreeShape { k: 8, levels: 3, ..TreeShape::orb_slam2() }, ..Default::default() };
//! let voc = Vocabulary::train(&images, &config)?;
//! let mut db = Database::new(voc.scoring());
//! for d in &images {
//!     let (bow, features) = voc.transform(d, 2); // feature vector 2 levels above the words
//!     db.add(bow, features);
//! }
//! let (query, _) = voc.transform(&images[1], 2);
//! let best = db.query(&query, 3);
//! assert_eq!(best[0].entry, 1);
//! assert!((best[0].score - 1.0).abs() < 1e-12);
//! # Ok::<(), slam_orb::Error>(())
//! ```

mod binary;
mod commands;
mod database;
mod scoring;
mod text;
mod train;
mod vector;
mod vocabulary;

pub use binary::{MAGIC, VERSION, is_binary};
pub use commands::{
    ConvertReport, ImageMatch, ImageMatches, SelfQuery, TrainReport, VocabularyFormat, convert,
    query_each_other, train_and_save,
};
pub use database::{Database, EntryId, QueryResult};
pub use scoring::{Scoring, Weighting};
pub use train::TrainConfig;
pub use vector::{BowVector, FeatureVector, NodeId, WordId};
pub use vocabulary::{Node, TreeShape, Vocabulary};
