//! The vocabulary tree and the transform of a descriptor set into its bag-of-words vector
//! and feature vector, as DBoW2's `TemplatedVocabulary::transform`.
//!
//! The tree keeps DBoW2's node and word numbering (so feature vectors, files and databases
//! agree with ORB-SLAM2's) and its layout, where the children of a node are consecutive
//! ids: a descent reads one contiguous block of descriptors per level. Descriptors are pushed down in groups, level by level, with the
//! next block prefetched, so the cache misses of the deep levels of a million-word tree
//! overlap instead of queueing.

use super::scoring::{Scoring, Weighting};
use super::vector::{BowVector, FeatureVector, NodeId, WordId};
use crate::descriptor::Descriptor;
use crate::error::{Error, Result};

/// One node of a vocabulary in DBoW2's file form (what a text or binary file lists per line).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    /// Id of the parent node (0 is the root); smaller than the node's own id.
    pub parent: NodeId,
    /// The cluster centre.
    pub descriptor: Descriptor,
    /// The word weight (inverse document frequency with tf-idf; 0 on internal nodes).
    pub weight: f64,
    /// Whether the node is a word (has no children).
    pub is_leaf: bool,
}

/// Branching, depth and the two DBoW2 options of a vocabulary (the text file's first line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TreeShape {
    /// Branching factor k: at most this many children per node.
    pub k: usize,
    /// Depth L: leaves are at most this many levels below the root.
    pub levels: usize,
    /// How bag-of-words vectors are compared.
    pub scoring: Scoring,
    /// How word weights are formed.
    pub weighting: Weighting,
}

impl TreeShape {
    /// ORB-SLAM2's ORBvoc.txt: k = 10, L = 6, L1 scoring, tf-idf.
    pub fn orb_slam2() -> Self {
        Self {
            k: 10,
            levels: 6,
            scoring: Scoring::L1,
            weighting: Weighting::TfIdf,
        }
    }

    /// Checks the ranges: `2 <= k <= 256`, `1 <= levels <= 16`.
    pub fn validate(&self) -> Result<()> {
        if !(2..=256).contains(&self.k) {
            return Err(Error::invalid("k", self.k, "must be in 2..=256"));
        }
        if !(1..=16).contains(&self.levels) {
            return Err(Error::invalid("levels", self.levels, "must be in 1..=16"));
        }
        Ok(())
    }
}

/// Where the descent goes from a node.
#[derive(Debug, Clone, Copy)]
struct Meta {
    /// Id of the first child (the children are consecutive ids), or the word id of a leaf.
    first_or_word: u32,
    /// Number of children (0: a leaf).
    count: u32,
}

/// The nodes of a vocabulary as arrays indexed by node id (0 = root), as files hold them;
/// descriptors already as the four words the popcount reads.
#[derive(Debug, Clone, Default)]
pub(super) struct NodeArrays {
    pub parents: Vec<NodeId>,
    pub is_leaf: Vec<bool>,
    pub descriptors: Vec<[u64; 4]>,
    pub weights: Vec<f64>,
}

/// A vocabulary tree of 256-bit descriptors (DBoW2's `TemplatedVocabulary<FORB>`).
///
/// Nodes are stored by DBoW2 id, and the children of a node are consecutive ids (DBoW2
/// creates all children of a node at once, so every file it writes is laid out so): a
/// node's children are one contiguous block of descriptors, five cache lines for k = 10.
#[derive(Debug, Clone)]
pub struct Vocabulary {
    shape: TreeShape,
    /// Per node (0 = root), in DBoW2's order.
    parents: Vec<NodeId>,
    weights: Vec<f64>,
    desc: Vec<[u64; 4]>,
    meta: Vec<Meta>,
    /// Word → node.
    node_of_word: Vec<NodeId>,
}

/// What one descriptor's descent found.
#[derive(Debug, Clone, Copy)]
struct Descent {
    word: WordId,
    /// The leaf reached (its weight is the word's).
    leaf: NodeId,
    /// The node at the feature-vector level (or the leaf, if shallower).
    node: NodeId,
}

pub(super) fn words_of(d: &Descriptor) -> [u64; 4] {
    let mut w = [0u64; 4];
    for (x, c) in w.iter_mut().zip(d.chunks_exact(8)) {
        let mut b = [0u8; 8];
        b.copy_from_slice(c);
        *x = u64::from_le_bytes(b);
    }
    w
}

pub(super) fn bytes_of(w: &[u64; 4]) -> Descriptor {
    let mut d = [0u8; 32];
    for (c, x) in d.chunks_exact_mut(8).zip(w) {
        c.copy_from_slice(&x.to_le_bytes());
    }
    d
}

#[inline(always)]
pub(super) fn distance(a: &[u64; 4], b: &[u64; 4]) -> u32 {
    (a[0] ^ b[0]).count_ones()
        + (a[1] ^ b[1]).count_ones()
        + (a[2] ^ b[2]).count_ones()
        + (a[3] ^ b[3]).count_ones()
}

/// Descriptors pushed down together (enough independent misses to hide memory latency).
const GROUP: usize = 16;

impl Vocabulary {
    /// Builds and validates a vocabulary from its nodes in DBoW2's file order: `nodes[i]` is
    /// node `i + 1` (the root, node 0, is implicit). Words are numbered in node order, as
    /// DBoW2 does when it loads a file.
    ///
    /// Errors: a parent that is not an earlier internal node, more than `k` children,
    /// children of a node that are not consecutive ids, a leaf deeper than `levels`, an
    /// internal node without children, a non-finite weight, or no node at all.
    pub fn from_nodes(shape: TreeShape, nodes: &[Node]) -> Result<Self> {
        let mut a = NodeArrays::default();
        a.parents.push(0);
        a.is_leaf.push(false);
        a.descriptors.push([0; 4]);
        a.weights.push(0.0);
        for n in nodes {
            a.parents.push(n.parent);
            a.is_leaf.push(n.is_leaf);
            a.descriptors.push(words_of(&n.descriptor));
            a.weights.push(n.weight);
        }
        Self::from_arrays(shape, a)
    }

    /// [`Vocabulary::from_nodes`] from node arrays that include the root at index 0.
    pub(super) fn from_arrays(shape: TreeShape, a: NodeArrays) -> Result<Self> {
        shape.validate()?;
        let n = a.parents.len();
        if n < 2 {
            return Err(Error::InvalidVocabulary("no nodes below the root".into()));
        }
        if n >= u32::MAX as usize {
            return Err(Error::InvalidVocabulary(format!(
                "{n} nodes do not fit 32-bit ids"
            )));
        }
        let mut meta = vec![
            Meta {
                first_or_word: 0,
                count: 0,
            };
            n
        ];
        let mut node_of_word = Vec::new();
        let mut depth = vec![0u8; n];
        for id in 1..n {
            let p = a.parents[id] as usize;
            let bad = |what: String| Error::InvalidVocabulary(format!("node {id}: {what}"));
            if p >= id {
                return Err(bad(format!("parent {p} is not an earlier node")));
            }
            if a.is_leaf[p] {
                return Err(bad(format!("parent {p} is a leaf")));
            }
            let m = &mut meta[p];
            if m.count == 0 {
                m.first_or_word = id as u32;
            } else if (m.first_or_word + m.count) as usize != id {
                return Err(bad(format!(
                    "the children of node {p} are not consecutive ids (DBoW2 writes them so)"
                )));
            }
            m.count += 1;
            if m.count as usize > shape.k {
                return Err(bad(format!(
                    "parent {p} has more than k = {} children",
                    shape.k
                )));
            }
            let d = depth[p] as usize + 1;
            if d > shape.levels {
                return Err(bad(format!("depth {d} exceeds L = {}", shape.levels)));
            }
            depth[id] = d as u8;
            if !a.weights[id].is_finite() {
                return Err(bad(format!("weight {} is not finite", a.weights[id])));
            }
            if a.is_leaf[id] {
                meta[id].first_or_word = node_of_word.len() as WordId;
                node_of_word.push(id as NodeId);
            }
        }
        if let Some(id) = (0..n).find(|&i| !a.is_leaf[i] && meta[i].count == 0) {
            return Err(Error::InvalidVocabulary(format!(
                "node {id} is marked internal but has no children"
            )));
        }
        Ok(Self {
            shape,
            parents: a.parents,
            weights: a.weights,
            desc: a.descriptors,
            meta,
            node_of_word,
        })
    }

    /// Sets the weight of every word (`weights[w]` for word `w`), as training does once the
    /// tree is built.
    pub(crate) fn set_word_weights(&mut self, weights: &[f64]) {
        for (w, &v) in weights.iter().enumerate() {
            self.weights[self.node_of_word[w] as usize] = v;
        }
    }

    /// Branching, depth, scoring and weighting.
    pub fn shape(&self) -> TreeShape {
        self.shape
    }

    /// The scoring the vectors of this vocabulary are normalised for.
    pub fn scoring(&self) -> Scoring {
        self.shape.scoring
    }

    /// Number of words (leaves).
    pub fn word_count(&self) -> usize {
        self.node_of_word.len()
    }

    /// Number of nodes, the root included.
    pub fn node_count(&self) -> usize {
        self.parents.len()
    }

    /// Node `id` in file form (`None` for the root and past the end).
    pub fn node(&self, id: NodeId) -> Option<Node> {
        let i = id as usize;
        (i > 0 && i < self.parents.len()).then(|| self.node_at(i))
    }

    /// All nodes but the root in id order, as [`Vocabulary::from_nodes`] takes them.
    pub fn nodes(&self) -> impl ExactSizeIterator<Item = Node> + '_ {
        (1..self.parents.len()).map(|i| self.node_at(i))
    }

    fn node_at(&self, i: usize) -> Node {
        Node {
            parent: self.parents[i],
            descriptor: bytes_of(&self.desc[i]),
            weight: self.weights[i],
            is_leaf: self.meta[i].count == 0,
        }
    }

    /// Weight of `word` (`None` past the end).
    pub fn word_weight(&self, word: WordId) -> Option<f64> {
        let node = *self.node_of_word.get(word as usize)?;
        Some(self.weights[node as usize])
    }

    /// The node of `word` (`None` past the end).
    pub fn word_node(&self, word: WordId) -> Option<NodeId> {
        self.node_of_word.get(word as usize).copied()
    }

    /// The word of one descriptor and its weight (DBoW2's single-feature `transform`).
    pub fn transform_one(&self, descriptor: &Descriptor) -> (WordId, f64) {
        let mut out = Vec::with_capacity(1);
        self.descend(std::slice::from_ref(descriptor), 0, &mut out);
        (out[0].word, self.weights[out[0].leaf as usize])
    }

    /// The bag-of-words vector of an image's descriptors (weighted and normalised as the
    /// vocabulary's weighting and scoring require) and its feature vector at `levels_up`
    /// levels above the leaves (ORB-SLAM2 uses 4; `levels_up >= L` puts every feature at the
    /// root). Features whose word has weight 0 are left out of both, as in DBoW2. A leaf
    /// shallower than the feature-vector level indexes its features itself (DBoW2 leaves
    /// that node undefined).
    pub fn transform(
        &self,
        descriptors: &[Descriptor],
        levels_up: usize,
    ) -> (BowVector, FeatureVector) {
        let level = self.shape.levels.saturating_sub(levels_up);
        let mut found = Vec::with_capacity(descriptors.len());
        self.descend(descriptors, level, &mut found);
        let kept = found
            .iter()
            .enumerate()
            .map(|(i, d)| (i as u32, d, self.weights[d.leaf as usize]))
            .filter(|e| e.2 > 0.0);
        let fv = FeatureVector::from_pairs(kept.clone().map(|(i, d, _)| (d.node, i)).collect());
        let bow = self.weigh(kept.map(|(_, d, w)| (d.word, w)).collect());
        (bow, fv)
    }

    /// The bag-of-words vector alone (as [`Vocabulary::transform`] without the feature
    /// vector).
    pub fn bow_vector(&self, descriptors: &[Descriptor]) -> BowVector {
        let mut found = Vec::with_capacity(descriptors.len());
        self.descend(descriptors, 0, &mut found);
        self.weigh(
            found
                .iter()
                .map(|d| (d.word, self.weights[d.leaf as usize]))
                .filter(|e| e.1 > 0.0)
                .collect(),
        )
    }

    /// The score of two vectors with the vocabulary's scoring.
    pub fn score(&self, a: &BowVector, b: &BowVector) -> f64 {
        self.shape.scoring.score(a, b)
    }

    /// The words of every descriptor, without weights (for the document frequencies of
    /// training).
    pub(crate) fn words(&self, descriptors: &[Descriptor]) -> Vec<WordId> {
        let mut found = Vec::with_capacity(descriptors.len());
        self.descend(descriptors, 0, &mut found);
        found.into_iter().map(|d| d.word).collect()
    }

    /// DBoW2's weighting of the `(word, leaf weight)` pairs of the kept features.
    fn weigh(&self, pairs: Vec<(WordId, f64)>) -> BowVector {
        let norm = self.shape.scoring.normalization();
        let mut v = if self.shape.weighting.counts_frequency() {
            let mut v = BowVector::from_pairs(pairs);
            if norm.is_none() && !v.is_empty() {
                // DBoW2 divides by the number of distinct words (not features) here
                let n = v.len() as f64;
                for e in &mut v.0 {
                    e.1 /= n;
                }
            }
            v
        } else {
            // each word counts once (all its features carry the same weight)
            let mut once = pairs;
            once.sort_by_key(|e| e.0);
            once.dedup_by_key(|e| e.0);
            BowVector(once)
        };
        if let Some(l2) = norm {
            v.normalize(l2);
        }
        v
    }

    /// Pushes every descriptor to its leaf, recording the node reached at depth `level`.
    fn descend(&self, descriptors: &[Descriptor], level: usize, out: &mut Vec<Descent>) {
        // compiled also with the `popcnt` instruction
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = slam_simd::V2::try_new() {
            return simd.vectorize(
                #[inline(always)]
                || self.descend_portable(descriptors, level, out),
            );
        }
        self.descend_portable(descriptors, level, out)
    }

    #[inline(always)]
    fn descend_portable(&self, descriptors: &[Descriptor], level: usize, out: &mut Vec<Descent>) {
        for group in descriptors.chunks(GROUP) {
            let n = group.len();
            let mut query = [[0u64; 4]; GROUP];
            for (q, d) in query.iter_mut().zip(group) {
                *q = words_of(d);
            }
            let root = self.meta[0];
            let mut block = [(root.first_or_word, root.count); GROUP];
            let mut found = [Descent {
                word: 0,
                leaf: 0,
                node: 0,
            }; GROUP];
            let mut depth = 0;
            let mut active = n;
            while active > 0 {
                depth += 1;
                active = 0;
                for i in 0..n {
                    let (first, count) = block[i];
                    if count == 0 {
                        continue;
                    }
                    let (first, count) = (first as usize, count as usize);
                    let children = &self.desc[first..first + count];
                    let q = &query[i];
                    let mut best = 0;
                    let mut best_d = distance(q, &children[0]);
                    for (j, c) in children.iter().enumerate().skip(1) {
                        let d = distance(q, c);
                        if d < best_d {
                            best_d = d;
                            best = j;
                        }
                    }
                    let node = first + best;
                    let m = self.meta[node];
                    if depth <= level {
                        found[i].node = node as NodeId;
                    }
                    if m.count == 0 {
                        found[i].word = m.first_or_word;
                        found[i].leaf = node as NodeId;
                        block[i] = (0, 0);
                    } else {
                        block[i] = (m.first_or_word, m.count);
                        self.prefetch_children(m);
                        active += 1;
                    }
                }
            }
            out.extend_from_slice(&found[..n]);
        }
    }

    /// Asks for the cache lines the next level will read: the children's descriptors and
    /// where to go from each.
    #[inline(always)]
    fn prefetch_children(&self, m: Meta) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let range = m.first_or_word as usize..(m.first_or_word + m.count) as usize;
            // every cache line the block touches, from the one holding its first byte
            let lines = |block: *const i8, bytes: usize| {
                let skew = block as usize % 64;
                let first = block.wrapping_sub(skew);
                for off in (0..skew + bytes).step_by(64) {
                    // SAFETY: a prefetch is a hint that never faults, whatever the address.
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(first.wrapping_add(off)) };
                }
            };
            let d = &self.desc[range.clone()];
            lines(d.as_ptr().cast(), std::mem::size_of_val(d));
            let t = &self.meta[range];
            lines(t.as_ptr().cast(), std::mem::size_of_val(t));
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = m;
    }
}
