//! The two outputs of a transform: the bag-of-words vector (word → weight) and the feature
//! vector (tree node → indices of the features that passed through it).

use crate::descriptor::Descriptor;
use crate::matching::{BruteForceMatcher, Match};

/// Index of a word (a leaf of the vocabulary tree), in DBoW2's numbering.
pub type WordId = u32;
/// Index of a node of the vocabulary tree (0 is the root), in DBoW2's numbering.
pub type NodeId = u32;

/// A sparse bag-of-words vector: `(word, weight)` pairs sorted by word, no duplicates
/// (DBoW2's `BowVector`, a `std::map<WordId, WordValue>`).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BowVector(pub(crate) Vec<(WordId, f64)>);

impl BowVector {
    /// The `(word, weight)` pairs in ascending word order.
    pub fn entries(&self) -> &[(WordId, f64)] {
        &self.0
    }

    /// Number of distinct words.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether no word has a weight.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Weight of `word` (0 if absent).
    pub fn get(&self, word: WordId) -> f64 {
        self.0
            .binary_search_by_key(&word, |e| e.0)
            .map_or(0.0, |i| self.0[i].1)
    }

    /// Builds a vector from unsorted `(word, weight)` pairs, summing the weights of repeated
    /// words (DBoW2's `addWeight`).
    pub fn from_pairs(mut pairs: Vec<(WordId, f64)>) -> Self {
        // stable, so equal words are summed in input order (the same sum as DBoW2's map)
        pairs.sort_by_key(|e| e.0);
        let mut out: Vec<(WordId, f64)> = Vec::with_capacity(pairs.len());
        for (w, v) in pairs {
            match out.last_mut() {
                Some(last) if last.0 == w => last.1 += v,
                _ => out.push((w, v)),
            }
        }
        Self(out)
    }

    /// Divides every weight by the L1 (`l2 == false`) or L2 norm; a zero vector is unchanged.
    pub(crate) fn normalize(&mut self, l2: bool) {
        let norm = if l2 {
            self.0.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt()
        } else {
            self.0.iter().map(|e| e.1.abs()).sum::<f64>()
        };
        if norm > 0.0 {
            for e in &mut self.0 {
                e.1 /= norm;
            }
        }
    }
}

/// The direct index of one image: for each tree node at the chosen level, the indices of the
/// image's features that descended through it, nodes ascending, indices ascending (DBoW2's
/// `FeatureVector`). Two features can only match if they share a node, which is what makes
/// BoW-guided matching fast.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FeatureVector(pub(crate) Vec<(NodeId, Vec<u32>)>);

impl FeatureVector {
    /// The `(node, feature indices)` pairs in ascending node order.
    pub fn entries(&self) -> &[(NodeId, Vec<u32>)] {
        &self.0
    }

    /// Number of distinct nodes.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether no feature was indexed.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Features of `node` (empty if none).
    pub fn features(&self, node: NodeId) -> &[u32] {
        self.0
            .binary_search_by_key(&node, |e| e.0)
            .map_or(&[], |i| &self.0[i].1)
    }

    /// Builds the index from `(node, feature)` pairs given in ascending feature order.
    pub(crate) fn from_pairs(mut pairs: Vec<(NodeId, u32)>) -> Self {
        pairs.sort_by_key(|e| e.0); // stable: feature indices stay ascending
        let mut out: Vec<(NodeId, Vec<u32>)> = Vec::new();
        for (n, f) in pairs {
            match out.last_mut() {
                Some(last) if last.0 == n => last.1.push(f),
                _ => out.push((n, vec![f])),
            }
        }
        Self(out)
    }

    /// The nodes both images have, with each image's features there (a merge of the two
    /// sorted lists, as ORB-SLAM2's `SearchByBoW` walks them).
    pub fn common_nodes<'a>(
        &'a self,
        other: &'a FeatureVector,
    ) -> impl Iterator<Item = (NodeId, &'a [u32], &'a [u32])> + 'a {
        let (mut i, mut j) = (0, 0);
        std::iter::from_fn(move || {
            while i < self.0.len() && j < other.0.len() {
                let (a, b) = (&self.0[i], &other.0[j]);
                match a.0.cmp(&b.0) {
                    std::cmp::Ordering::Less => i += 1,
                    std::cmp::Ordering::Greater => j += 1,
                    std::cmp::Ordering::Equal => {
                        i += 1;
                        j += 1;
                        return Some((a.0, a.1.as_slice(), b.1.as_slice()));
                    }
                }
            }
            None
        })
    }

    /// BoW-guided matching: `matcher` runs only between the features of the same node, and
    /// the result holds indices into the full descriptor sets (`query` of this image, `train`
    /// of `other`'s), ordered by query index. Indices outside the descriptor sets are skipped.
    pub fn match_descriptors(
        &self,
        query: &[Descriptor],
        other: &FeatureVector,
        train: &[Descriptor],
        matcher: &BruteForceMatcher,
    ) -> Vec<Match> {
        let serial = BruteForceMatcher {
            parallel: false,
            ..*matcher
        };
        let gather = |idx: &[u32], all: &[Descriptor]| -> (Vec<usize>, Vec<Descriptor>) {
            idx.iter()
                .filter_map(|&i| all.get(i as usize).map(|d| (i as usize, *d)))
                .unzip()
        };
        let mut out = Vec::new();
        for (_, qa, tb) in self.common_nodes(other) {
            let (qi, qd) = gather(qa, query);
            let (ti, td) = gather(tb, train);
            out.extend(
                serial
                    .match_descriptors(&qd, &td)
                    .into_iter()
                    .map(|m| Match {
                        query_idx: qi[m.query_idx],
                        train_idx: ti[m.train_idx],
                        distance: m.distance,
                    }),
            );
        }
        out.sort_by_key(|m| m.query_idx);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_merged_in_word_order() {
        let v = BowVector::from_pairs(vec![(5, 1.0), (2, 0.5), (5, 2.0), (9, 0.25)]);
        assert_eq!(v.entries(), &[(2, 0.5), (5, 3.0), (9, 0.25)]);
        assert_eq!(v.get(5), 3.0);
        assert_eq!(v.get(4), 0.0);
        let mut l1 = v.clone();
        l1.normalize(false);
        assert!((l1.entries().iter().map(|e| e.1).sum::<f64>() - 1.0).abs() < 1e-15);
        let mut l2 = v;
        l2.normalize(true);
        assert!((l2.entries().iter().map(|e| e.1 * e.1).sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn common_nodes_walk_both_lists() {
        let a = FeatureVector::from_pairs(vec![(3, 0), (1, 1), (3, 2), (7, 3)]);
        let b = FeatureVector::from_pairs(vec![(7, 0), (3, 1), (2, 2)]);
        assert_eq!(a.features(3), &[0, 2]);
        let common: Vec<_> = a.common_nodes(&b).collect();
        assert_eq!(
            common,
            vec![
                (3, &[0u32, 2][..], &[1u32][..]),
                (7, &[3u32][..], &[0u32][..])
            ]
        );
    }

    #[test]
    fn guided_matching_only_pairs_features_of_one_node() {
        let d = |b: u8| [b; 32];
        let query = vec![d(1), d(2), d(3)];
        let train = vec![d(3), d(1), d(2)];
        // feature 1 of the query and 2 of the train are in different nodes: no match
        let fq = FeatureVector::from_pairs(vec![(10, 0), (11, 1), (12, 2)]);
        let ft = FeatureVector::from_pairs(vec![(12, 0), (10, 1), (13, 2)]);
        let m = fq.match_descriptors(&query, &ft, &train, &BruteForceMatcher::default());
        let pairs: Vec<_> = m.iter().map(|m| (m.query_idx, m.train_idx)).collect();
        assert_eq!(pairs, vec![(0, 1), (2, 0)]);
        assert!(m.iter().all(|m| m.distance == 0));
    }
}
