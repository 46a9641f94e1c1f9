//! The vocabulary tree and the transform of a descriptor set into its bag-of-words vector
//! and feature vector, as DBoW2's `TemplatedVocabulary::transform`.
//!
//! The tree keeps DBoW2's node and word numbering (so feature vectors, files and databases
//! agree with ORB-SLAM2's), but descends through its own layout: the children of a node are
//! one contiguous block of [`Slot`]s holding everything the descent needs (descriptor,
//! the child's own block, word and weight), blocks laid out breadth first so the top levels
//! share a few cache lines. Descriptors are pushed down in groups, level by level, with the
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
            return Err(Error::InvalidParameter {
                name: "k",
                value: self.k.to_string(),
                reason: "must be in 2..=256",
            });
        }
        if !(1..=16).contains(&self.levels) {
            return Err(Error::InvalidParameter {
                name: "levels",
                value: self.levels.to_string(),
                reason: "must be in 1..=16",
            });
        }
        Ok(())
    }
}

/// Marks internal nodes in the node → word map.
const NO_WORD: WordId = WordId::MAX;

/// A child in its parent's block: all the descent reads about it.
#[derive(Debug, Clone, Copy)]
struct Slot {
    /// The child's descriptor as four words for the popcount.
    desc: [u64; 4],
    /// The child's weight (its word weight if a leaf).
    weight: f64,
    /// The child's node id.
    node: NodeId,
    /// First slot of the child's own block.
    first: u32,
    /// Number of children of the child (0: a leaf).
    count: u32,
    /// The child's word id ([`NO_WORD`] if internal).
    word: WordId,
}

/// A vocabulary tree of 256-bit descriptors (DBoW2's `TemplatedVocabulary<FORB>`).
#[derive(Debug, Clone)]
pub struct Vocabulary {
    shape: TreeShape,
    /// Per node (0 = root): parent, descriptor, weight and word id, in DBoW2's order.
    parents: Vec<NodeId>,
    descriptors: Vec<Descriptor>,
    weights: Vec<f64>,
    word_of_node: Vec<WordId>,
    /// Word → node.
    node_of_word: Vec<NodeId>,
    /// Children blocks; the root's block is at 0.
    slots: Vec<Slot>,
    root_count: u32,
}

/// What one descriptor's descent found.
#[derive(Debug, Clone, Copy)]
struct Descent {
    word: WordId,
    weight: f64,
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
    /// Errors: a parent that is not an earlier internal node, more than `k` children, a leaf
    /// deeper than `levels`, an internal node without children, a non-finite weight, or
    /// no node at all.
    pub fn from_nodes(shape: TreeShape, nodes: &[Node]) -> Result<Self> {
        shape.validate()?;
        if nodes.is_empty() {
            return Err(Error::InvalidVocabulary("no nodes below the root".into()));
        }
        if nodes.len() >= u32::MAX as usize - 1 {
            return Err(Error::InvalidVocabulary(format!(
                "{} nodes do not fit 32-bit ids",
                nodes.len()
            )));
        }
        let n = nodes.len() + 1;
        let mut parents = Vec::with_capacity(n);
        let mut descriptors = Vec::with_capacity(n);
        let mut weights = Vec::with_capacity(n);
        let mut word_of_node = Vec::with_capacity(n);
        let mut node_of_word = Vec::new();
        let mut depth = Vec::with_capacity(n);
        let mut n_children = vec![0u32; n];
        parents.push(0);
        descriptors.push([0u8; 32]);
        weights.push(0.0);
        word_of_node.push(NO_WORD);
        depth.push(0usize);
        for (i, node) in nodes.iter().enumerate() {
            let id = i + 1;
            let p = node.parent as usize;
            let bad = |what: String| Error::InvalidVocabulary(format!("node {id}: {what}"));
            if p >= id {
                return Err(bad(format!("parent {p} is not an earlier node")));
            }
            if word_of_node[p] != NO_WORD {
                return Err(bad(format!("parent {p} is a leaf")));
            }
            n_children[p] += 1;
            if n_children[p] as usize > shape.k {
                return Err(bad(format!(
                    "parent {p} has more than k = {} children",
                    shape.k
                )));
            }
            let d = depth[p] + 1;
            if d > shape.levels {
                return Err(bad(format!("depth {d} exceeds L = {}", shape.levels)));
            }
            if !node.weight.is_finite() {
                return Err(bad(format!("weight {} is not finite", node.weight)));
            }
            parents.push(node.parent);
            descriptors.push(node.descriptor);
            weights.push(node.weight);
            depth.push(d);
            if node.is_leaf {
                word_of_node.push(node_of_word.len() as WordId);
                node_of_word.push(id as NodeId);
            } else {
                word_of_node.push(NO_WORD);
            }
        }
        if let Some(id) = (0..n).find(|&i| word_of_node[i] == NO_WORD && n_children[i] == 0) {
            return Err(Error::InvalidVocabulary(format!(
                "node {id} is marked internal but has no children"
            )));
        }
        let mut voc = Self {
            shape,
            parents,
            descriptors,
            weights,
            word_of_node,
            node_of_word,
            slots: Vec::new(),
            root_count: n_children[0],
        };
        voc.lay_out_blocks(&n_children);
        Ok(voc)
    }

    /// Lays the children blocks out breadth first (children in id order within a block).
    fn lay_out_blocks(&mut self, n_children: &[u32]) {
        let n = self.parents.len();
        // children lists in CSR form, ids ascending
        let mut start = vec![0u32; n + 1];
        for i in 0..n {
            start[i + 1] = start[i] + n_children[i];
        }
        let mut fill = start.clone();
        let mut kids = vec![0 as NodeId; n - 1];
        for id in 1..n {
            let p = self.parents[id] as usize;
            kids[fill[p] as usize] = id as NodeId;
            fill[p] += 1;
        }
        // breadth-first block positions
        let mut block_of = vec![0u32; n];
        let mut queue = std::collections::VecDeque::from([0usize]);
        let mut next = 0u32;
        while let Some(p) = queue.pop_front() {
            block_of[p] = next;
            next += n_children[p];
            for &c in &kids[start[p] as usize..start[p + 1] as usize] {
                if n_children[c as usize] > 0 {
                    queue.push_back(c as usize);
                }
            }
        }
        let mut slots = vec![
            Slot {
                desc: [0; 4],
                weight: 0.0,
                node: 0,
                first: 0,
                count: 0,
                word: NO_WORD,
            };
            n - 1
        ];
        for p in 0..n {
            let children = &kids[start[p] as usize..start[p + 1] as usize];
            for (j, &c) in children.iter().enumerate() {
                let c = c as usize;
                slots[block_of[p] as usize + j] = Slot {
                    desc: words_of(&self.descriptors[c]),
                    weight: self.weights[c],
                    node: c as NodeId,
                    first: block_of[c],
                    count: n_children[c],
                    word: self.word_of_node[c],
                };
            }
        }
        self.slots = slots;
    }

    /// Sets the weight of every word (`weights[w]` for word `w`), as training does once the
    /// tree is built.
    pub(crate) fn set_word_weights(&mut self, weights: &[f64]) {
        for (w, &v) in weights.iter().enumerate() {
            self.weights[self.node_of_word[w] as usize] = v;
        }
        for s in &mut self.slots {
            s.weight = self.weights[s.node as usize];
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
            descriptor: self.descriptors[i],
            weight: self.weights[i],
            is_leaf: self.word_of_node[i] != NO_WORD,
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
        (out[0].word, out[0].weight)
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
            .filter(|(_, d)| d.weight > 0.0)
            .map(|(i, d)| (i as u32, d));
        let fv = FeatureVector::from_pairs(kept.clone().map(|(i, d)| (d.node, i)).collect());
        let bow = self.weigh(kept.map(|(_, d)| (d.word, d.weight)).collect());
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
                .filter(|d| d.weight > 0.0)
                .map(|d| (d.word, d.weight))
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
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("popcnt") {
                // SAFETY: the CPU has the instruction the function is compiled for.
                return unsafe { self.descend_popcnt(descriptors, level, out) };
            }
        }
        self.descend_portable(descriptors, level, out)
    }

    /// [`Vocabulary::descend_portable`] compiled with the `popcnt` instruction.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "popcnt")]
    fn descend_popcnt(&self, descriptors: &[Descriptor], level: usize, out: &mut Vec<Descent>) {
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
            let mut block = [(0u32, self.root_count); GROUP];
            let mut found = [Descent {
                word: NO_WORD,
                weight: 0.0,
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
                    let children = &self.slots[first as usize..(first + count) as usize];
                    let q = &query[i];
                    let mut best = 0;
                    let mut best_d = distance(q, &children[0].desc);
                    for (j, c) in children.iter().enumerate().skip(1) {
                        let d = distance(q, &c.desc);
                        if d < best_d {
                            best_d = d;
                            best = j;
                        }
                    }
                    let s = &children[best];
                    block[i] = (s.first, s.count);
                    if depth <= level {
                        found[i].node = s.node;
                    }
                    if s.count == 0 {
                        found[i].word = s.word;
                        found[i].weight = s.weight;
                    } else {
                        self.prefetch_block(s.first, s.count);
                        active += 1;
                    }
                }
            }
            out.extend_from_slice(&found[..n]);
        }
    }

    /// Asks for the cache lines of a block that will be read at the next level.
    #[inline(always)]
    fn prefetch_block(&self, first: u32, count: u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let block = &self.slots[first as usize..(first + count) as usize];
            let bytes = std::mem::size_of_val(block);
            let base = block.as_ptr().cast::<i8>();
            for off in (0..bytes).step_by(64) {
                // SAFETY: a prefetch never faults, and `off` stays inside the block.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(base.add(off)) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (first, count);
    }
}
