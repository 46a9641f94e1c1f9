//! An image database for place recognition (DBoW2's `TemplatedDatabase`, with the removal
//! ORB-SLAM2's `KeyFrameDatabase::erase` needs): the inverted index (word → images with
//! their weight of it) scores a query against every image sharing a word without touching
//! the others; the direct index (each image's feature vector) is kept for BoW-guided
//! matching against a candidate.

use super::scoring::Scoring;
use super::vector::{BowVector, FeatureVector, WordId};

/// Id of an image in a [`Database`]: the order of addition, never reused after a removal.
pub type EntryId = u32;

/// One database image in a query's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct QueryResult {
    /// The image.
    pub entry: EntryId,
    /// Its score against the query (DBoW2's value for the database's scoring).
    pub score: f64,
    /// Number of words it shares with the query (ORB-SLAM2 filters candidates by it).
    pub common_words: u32,
}

/// A stored image.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Entry {
    bow: BowVector,
    features: FeatureVector,
}

/// Bag-of-words vectors of images, indexed for queries.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(from = "Stored", into = "Stored")
)]
pub struct Database {
    scoring: Scoring,
    /// Slot `i` holds entry `i`, `None` once removed.
    entries: Vec<Option<Entry>>,
    /// Word → `(entry, weight)` in ascending entry order.
    inverted: Vec<Vec<(EntryId, f64)>>,
    live: usize,
}

/// What serialization keeps (the inverted index is rebuilt on load).
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct Stored {
    scoring: Scoring,
    entries: Vec<Option<Entry>>,
}

#[cfg(feature = "serde")]
impl From<Stored> for Database {
    fn from(s: Stored) -> Self {
        let mut db = Database::new(s.scoring);
        for e in s.entries {
            match e {
                Some(e) => {
                    db.add(e.bow, e.features);
                }
                None => db.entries.push(None),
            }
        }
        db
    }
}

#[cfg(feature = "serde")]
impl From<Database> for Stored {
    fn from(db: Database) -> Self {
        Stored {
            scoring: db.scoring,
            entries: db.entries,
        }
    }
}

impl Database {
    /// An empty database scoring with `scoring` (the vocabulary's: [`super::Vocabulary::scoring`]).
    pub fn new(scoring: Scoring) -> Self {
        Self {
            scoring,
            entries: Vec::new(),
            inverted: Vec::new(),
            live: 0,
        }
    }

    /// The scoring of queries.
    pub fn scoring(&self) -> Scoring {
        self.scoring
    }

    /// Number of images stored (removed ones excluded).
    pub fn len(&self) -> usize {
        self.live
    }

    /// Whether no image is stored.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Adds an image's vectors (from [`super::Vocabulary::transform`]); returns its id.
    pub fn add(&mut self, bow: BowVector, features: FeatureVector) -> EntryId {
        let id = self.entries.len() as EntryId;
        for &(w, v) in bow.entries() {
            let w = w as usize;
            if w >= self.inverted.len() {
                self.inverted.resize_with(w + 1, Vec::new);
            }
            self.inverted[w].push((id, v));
        }
        self.entries.push(Some(Entry { bow, features }));
        self.live += 1;
        id
    }

    /// Removes an image (a culled keyframe); `false` if there was none with this id.
    pub fn remove(&mut self, id: EntryId) -> bool {
        let Some(entry) = self.entries.get_mut(id as usize).and_then(Option::take) else {
            return false;
        };
        for &(w, _) in entry.bow.entries() {
            let row = &mut self.inverted[w as usize];
            if let Ok(i) = row.binary_search_by_key(&id, |e| e.0) {
                row.remove(i);
            }
        }
        self.live -= 1;
        true
    }

    /// The images holding `word`, with their weight of it, in ascending id order.
    pub fn inverted(&self, word: WordId) -> &[(EntryId, f64)] {
        self.inverted.get(word as usize).map_or(&[], Vec::as_slice)
    }

    /// The bag-of-words vector of an image.
    pub fn bow_vector(&self, id: EntryId) -> Option<&BowVector> {
        Some(&self.entry(id)?.bow)
    }

    /// The feature vector (direct index) of an image.
    pub fn feature_vector(&self, id: EntryId) -> Option<&FeatureVector> {
        Some(&self.entry(id)?.features)
    }

    /// Ids of the stored images, ascending.
    pub fn ids(&self) -> impl Iterator<Item = EntryId> + '_ {
        (0..self.entries.len() as EntryId).filter(|&i| self.entry(i).is_some())
    }

    fn entry(&self, id: EntryId) -> Option<&Entry> {
        self.entries.get(id as usize)?.as_ref()
    }

    /// The `max_results` best images for `query` (all if 0), best first (ties: lower id
    /// first). Only images sharing a word with the query are scored, as in DBoW2.
    pub fn query(&self, query: &BowVector, max_results: usize) -> Vec<QueryResult> {
        self.query_filtered(query, max_results, |_| true)
    }

    /// As [`Database::query`], among the images `keep` accepts (e.g. not the query's
    /// covisible keyframes).
    pub fn query_filtered(
        &self,
        query: &BowVector,
        max_results: usize,
        keep: impl Fn(EntryId) -> bool,
    ) -> Vec<QueryResult> {
        let s = self.scoring;
        let mut acc = vec![0.0f64; self.entries.len()];
        let mut common = vec![0u32; self.entries.len()];
        let mut touched = Vec::new();
        for &(w, q) in query.entries() {
            for &(id, d) in self.inverted(w) {
                let i = id as usize;
                if common[i] == 0 {
                    if !keep(id) {
                        continue;
                    }
                    touched.push(id);
                }
                common[i] += 1;
                acc[i] += s.common_term(q, d);
            }
        }
        let base = s.query_base(query);
        let mut results: Vec<QueryResult> = touched
            .into_iter()
            .map(|id| QueryResult {
                entry: id,
                score: s.finish(acc[id as usize], base),
                common_words: common[id as usize],
            })
            .collect();
        let better = s.higher_is_better();
        results.sort_by(|a, b| {
            let order = if better {
                b.score.total_cmp(&a.score)
            } else {
                a.score.total_cmp(&b.score)
            };
            order.then(a.entry.cmp(&b.entry))
        });
        if max_results > 0 {
            results.truncate(max_results);
        }
        results
    }
}
