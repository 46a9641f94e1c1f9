//! The keyframe database (ORB-SLAM2's `KeyFrameDatabase`): the bag-of-words vectors of the
//! map's keyframes in slam-orb's inverted index, addressed by [`KeyFrameId`], for place
//! recognition (loop detection, relocalisation). The [`Map`](super::Map) keeps it in step with
//! its keyframes: an erased keyframe leaves it.

use std::collections::BTreeMap;

use slam_orb::Descriptor;
use slam_orb::bow::{BowVector, Database, EntryId, FeatureVector, Scoring, Vocabulary};

use super::ids::KeyFrameId;

/// Depth of the vocabulary's nodes that index the features for BoW-guided matching
/// (ORB-SLAM2's: four levels above the leaves of its six-level vocabulary).
pub const FEATURE_NODE_DEPTH: usize = 2;

/// The bag-of-words and feature vectors of an image's descriptors, as the database keeps them
/// (features indexed at [`FEATURE_NODE_DEPTH`]).
pub fn image_vectors(
    vocabulary: &Vocabulary,
    descriptors: &[Descriptor],
) -> (BowVector, FeatureVector) {
    let levels_up = vocabulary.shape().levels.saturating_sub(FEATURE_NODE_DEPTH);
    vocabulary.transform(descriptors, levels_up)
}

/// One keyframe's answer to a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaceCandidate {
    /// The keyframe.
    pub keyframe: KeyFrameId,
    /// Its score against the query (the vocabulary's scoring).
    pub score: f64,
    /// Words it shares with the query.
    pub common_words: u32,
}

/// The keyframes' bag-of-words vectors, indexed for queries.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KeyFrameDatabase {
    index: Database,
    entries: BTreeMap<KeyFrameId, EntryId>,
    keyframes: BTreeMap<EntryId, KeyFrameId>,
}

impl KeyFrameDatabase {
    /// An empty database scoring as the vocabulary does.
    pub fn new(scoring: Scoring) -> Self {
        Self {
            index: Database::new(scoring),
            entries: BTreeMap::new(),
            keyframes: BTreeMap::new(),
        }
    }

    /// Keyframes in it.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Whether its two indexes agree with each other and with the inverted index (a loaded
    /// database), and the keyframes in it.
    pub(super) fn checked_keyframes(&self) -> Option<impl Iterator<Item = KeyFrameId> + '_> {
        let agree = self.entries.len() == self.keyframes.len()
            && self.index.len() == self.entries.len()
            && self.entries.iter().all(|(kf, e)| {
                self.keyframes.get(e) == Some(kf) && self.index.bow_vector(*e).is_some()
            });
        agree.then(|| self.entries.keys().copied())
    }

    /// Whether keyframe `kf` is in it.
    pub fn contains(&self, kf: KeyFrameId) -> bool {
        self.entries.contains_key(&kf)
    }

    /// Adds (or replaces) keyframe `kf`'s vectors.
    pub(super) fn add(&mut self, kf: KeyFrameId, bow: BowVector, features: FeatureVector) {
        self.remove(kf);
        let entry = self.index.add(bow, features);
        self.entries.insert(kf, entry);
        self.keyframes.insert(entry, kf);
    }

    /// Adds every keyframe of `other` (a map merged into this one's).
    pub(super) fn absorb(&mut self, other: &KeyFrameDatabase) {
        for kf in other.entries.keys() {
            if let (Some(bow), Some(features)) = (other.bow(*kf), other.features(*kf)) {
                self.add(*kf, bow.clone(), features.clone());
            }
        }
    }

    /// Removes keyframe `kf`, if it is in.
    pub(super) fn remove(&mut self, kf: KeyFrameId) {
        if let Some(entry) = self.entries.remove(&kf) {
            self.index.remove(entry);
            self.keyframes.remove(&entry);
        }
    }

    /// The bag-of-words vector of `kf`.
    pub fn bow(&self, kf: KeyFrameId) -> Option<&BowVector> {
        self.index.bow_vector(*self.entries.get(&kf)?)
    }

    /// The feature vector of `kf` (for BoW-guided matching).
    pub fn features(&self, kf: KeyFrameId) -> Option<&FeatureVector> {
        self.index.feature_vector(*self.entries.get(&kf)?)
    }

    /// Every keyframe sharing a word with `query` that `keep` accepts, best first.
    pub fn query(
        &self,
        query: &BowVector,
        keep: impl Fn(KeyFrameId) -> bool,
    ) -> Vec<PlaceCandidate> {
        let keyframe = |entry: EntryId| self.keyframes.get(&entry).copied();
        self.index
            .query_filtered(query, 0, |entry| keyframe(entry).is_some_and(&keep))
            .into_iter()
            .filter_map(|r| {
                Some(PlaceCandidate {
                    keyframe: keyframe(r.entry)?,
                    score: r.score,
                    common_words: r.common_words,
                })
            })
            .collect()
    }

    /// The score of two vectors (the database's scoring).
    pub fn score(&self, a: &BowVector, b: &BowVector) -> f64 {
        self.index.scoring().score(a, b)
    }
}
