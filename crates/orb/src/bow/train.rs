//! Training a vocabulary as DBoW2's `TemplatedVocabulary::create`: hierarchical k-medians
//! (k-means++ seeding, Hamming assignment, bitwise-majority centres) down to L levels, then
//! the inverse document frequency of every word over the training images.
//!
//! Every node draws its seeding from its own generator, keyed by the training seed and the
//! node's path in the tree, so the tree does not depend on the order in which subtrees are
//! built: the rayon path (subtrees, and the assignment of large nodes, in parallel) gives
//! the same vocabulary as the serial one.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::scoring::{Scoring, Weighting};
use super::vector::NodeId;
use super::vocabulary::{
    Node, TreeShape, Vocabulary, bytes_of as to_bytes, distance, words_of as to_words,
};
use crate::descriptor::Descriptor;
use crate::error::{Error, Result};

/// Settings of [`Vocabulary::train`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TrainConfig {
    /// Branching, depth, scoring and weighting of the vocabulary to build.
    pub shape: TreeShape,
    /// Seed of the k-means++ draws (same seed and data, same vocabulary).
    pub seed: u64,
    /// Largest number of k-medians refinements per node. DBoW2 iterates until no descriptor
    /// changes cluster; that is also where this stops, unless a node cycles.
    pub max_iterations: usize,
    /// Build subtrees and assign large nodes on rayon's pool (needs the `parallel` feature;
    /// the vocabulary is identical either way).
    pub parallel: bool,
}

impl Default for TrainConfig {
    /// k = 10, L = 5, L1 scoring, tf-idf, seed 0, at most 100 refinements, in parallel.
    fn default() -> Self {
        Self {
            shape: TreeShape {
                k: 10,
                levels: 5,
                scoring: Scoring::L1,
                weighting: Weighting::TfIdf,
            },
            seed: 0,
            max_iterations: 100,
            parallel: true,
        }
    }
}

/// A cluster and the clusters it was split into.
struct Cluster {
    centre: [u64; 4],
    children: Vec<Cluster>,
}

/// Nodes with at least this many descriptors assign them in parallel chunks.
#[cfg(feature = "parallel")]
const PARALLEL_ASSIGN: usize = 8192;

impl Vocabulary {
    /// Trains a vocabulary on the descriptors of a set of images (the images only matter
    /// for the document frequencies of the tf-idf / idf weights).
    pub fn train(images: &[Vec<Descriptor>], config: &TrainConfig) -> Result<Self> {
        config.shape.validate()?;
        let data: Vec<[u64; 4]> = images.iter().flatten().map(to_words).collect();
        if data.is_empty() {
            return Err(Error::invalid(
                "images",
                format!("{} images without descriptors", images.len()),
                "training needs at least one descriptor",
            ));
        }
        if data.len() > u32::MAX as usize {
            return Err(Error::invalid(
                "images",
                format!("{} descriptors", data.len()),
                "at most 2^32 - 1 training descriptors",
            ));
        }
        let trainer = Trainer {
            data: &data,
            config,
        };
        let all: Vec<u32> = (0..data.len() as u32).collect();
        let top = trainer.split(all, 1, mix(config.seed));
        let mut nodes = Vec::new();
        flatten(&top, 0, &mut nodes);
        let mut voc = Vocabulary::from_nodes(config.shape, &nodes)?;
        let weights = trainer.word_weights(&voc, images);
        voc.set_word_weights(&weights);
        Ok(voc)
    }
}

/// Numbers the tree as DBoW2 does: all children of a node get consecutive ids, then each
/// child's subtree follows in order.
fn flatten(children: &[Cluster], parent: NodeId, nodes: &mut Vec<Node>) {
    let first = nodes.len() + 1;
    for c in children {
        nodes.push(Node {
            parent,
            descriptor: to_bytes(&c.centre),
            weight: 0.0,
            is_leaf: c.children.is_empty(),
        });
    }
    for (j, c) in children.iter().enumerate() {
        if !c.children.is_empty() {
            flatten(&c.children, (first + j) as NodeId, nodes);
        }
    }
}

struct Trainer<'a> {
    data: &'a [[u64; 4]],
    config: &'a TrainConfig,
}

impl Trainer<'_> {
    /// The children of a node at depth `level - 1` holding descriptors `members`
    /// (DBoW2's `HKmeansStep`): one per descriptor if there are at most k, else the
    /// non-empty k-medians clusters, each split again below L if it has two or more members.
    fn split(&self, members: Vec<u32>, level: usize, key: u64) -> Vec<Cluster> {
        let k = self.config.shape.k;
        let groups: Vec<([u64; 4], Vec<u32>)> = if members.len() <= k {
            members
                .into_iter()
                .map(|m| (self.data[m as usize], vec![m]))
                .collect()
        } else {
            self.k_medians(&members, key)
        };
        let deeper = level < self.config.shape.levels;
        let build = |(j, (centre, group)): (usize, ([u64; 4], Vec<u32>))| Cluster {
            centre,
            children: if deeper && group.len() > 1 {
                self.split(group, level + 1, mix(key ^ (j as u64 + 1)))
            } else {
                Vec::new()
            },
        };
        #[cfg(feature = "parallel")]
        if self.config.parallel {
            use rayon::prelude::*;
            return groups.into_par_iter().enumerate().map(build).collect();
        }
        groups.into_iter().enumerate().map(build).collect()
    }

    /// k-medians of more than k descriptors: k-means++ seeds, then alternate assignment and
    /// bitwise-majority centres until the assignment is stable. Empty clusters are dropped.
    fn k_medians(&self, members: &[u32], key: u64) -> Vec<([u64; 4], Vec<u32>)> {
        let mut centres = self.seeds(members, key);
        let mut assignment = self.assign(members, &centres);
        for _ in 0..self.config.max_iterations {
            for (c, centre) in centres.iter_mut().enumerate() {
                let group = members
                    .iter()
                    .zip(&assignment)
                    .filter(|&(_, &a)| a as usize == c)
                    .map(|(&m, _)| &self.data[m as usize]);
                if let Some(m) = majority(group) {
                    *centre = m;
                }
            }
            let next = self.assign(members, &centres);
            if next == assignment {
                break;
            }
            assignment = next;
        }
        let mut groups = vec![Vec::new(); centres.len()];
        for (&m, &a) in members.iter().zip(&assignment) {
            groups[a as usize].push(m);
        }
        centres
            .into_iter()
            .zip(groups)
            .filter(|(_, g)| !g.is_empty())
            .collect()
    }

    /// k-means++ seeding: the first seed uniformly, each next one with probability
    /// proportional to the squared distance to the nearest seed so far. (DBoW2's comment
    /// says the same, its code draws proportionally to the distance itself, which often
    /// puts two seeds in one cluster and leaves another without.) Fewer than k seeds if all
    /// remaining descriptors equal a seed.
    fn seeds(&self, members: &[u32], key: u64) -> Vec<[u64; 4]> {
        let mut rng = ChaCha8Rng::seed_from_u64(key);
        let point = |i: usize| &self.data[members[i] as usize];
        let first = *point(rng.random_range(0..members.len()));
        let mut seeds = vec![first];
        let squared = |d: u32| u64::from(d) * u64::from(d);
        let mut nearest: Vec<u64> = (0..members.len())
            .map(|i| squared(distance(point(i), &first)))
            .collect();
        while seeds.len() < self.config.shape.k {
            let total: u64 = nearest.iter().sum();
            if total == 0 {
                break;
            }
            let cut = rng.random_range(1..=total);
            let mut run = 0u64;
            let pick = nearest
                .iter()
                .position(|&d| {
                    run += d;
                    run >= cut
                })
                .unwrap_or(members.len() - 1);
            let seed = *point(pick);
            seeds.push(seed);
            for (i, d) in nearest.iter_mut().enumerate() {
                *d = (*d).min(squared(distance(point(i), &seed)));
            }
        }
        seeds
    }

    /// Index of the nearest centre of every member (the first one on ties).
    fn assign(&self, members: &[u32], centres: &[[u64; 4]]) -> Vec<u16> {
        let nearest = |&m: &u32| {
            let p = &self.data[m as usize];
            let mut best = (0u16, distance(p, &centres[0]));
            for (c, centre) in centres.iter().enumerate().skip(1) {
                let d = distance(p, centre);
                if d < best.1 {
                    best = (c as u16, d);
                }
            }
            best.0
        };
        #[cfg(feature = "parallel")]
        if self.config.parallel && members.len() >= PARALLEL_ASSIGN {
            use rayon::prelude::*;
            return members.par_iter().map(nearest).collect();
        }
        members.iter().map(nearest).collect()
    }

    /// Word weights: `ln(N / Nᵢ)` with N training images and Nᵢ of them containing word i
    /// (0 for a word no image reaches) for tf-idf and idf, else 1.
    fn word_weights(&self, voc: &Vocabulary, images: &[Vec<Descriptor>]) -> Vec<f64> {
        let n_words = voc.word_count();
        if !self.config.shape.weighting.uses_idf() {
            return vec![1.0; n_words];
        }
        let distinct = |d: &Vec<Descriptor>| {
            let mut w = voc.words(d);
            w.sort_unstable();
            w.dedup();
            w
        };
        #[cfg(feature = "parallel")]
        let per_image: Vec<Vec<u32>> = if self.config.parallel {
            use rayon::prelude::*;
            images.par_iter().map(distinct).collect()
        } else {
            images.iter().map(distinct).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let per_image: Vec<Vec<u32>> = images.iter().map(distinct).collect();
        let mut docs = vec![0u32; n_words];
        for w in per_image.iter().flatten() {
            docs[*w as usize] += 1;
        }
        let n = images.len() as f64;
        docs.iter()
            .map(|&d| if d > 0 { (n / f64::from(d)).ln() } else { 0.0 })
            .collect()
    }
}

/// Bitwise majority of a set of descriptors (DBoW2's `FORB::meanValue`: a bit is set when
/// at least half of the descriptors, rounded up, have it); `None` for an empty set. Counts
/// eight bits per addition: each byte is spread to one bit per byte lane of a `u64`.
fn majority<'a>(descriptors: impl Iterator<Item = &'a [u64; 4]>) -> Option<[u64; 4]> {
    let mut counts = [0u32; 256];
    let mut lanes = [0u64; 32];
    let mut pending = 0u32;
    let mut n = 0u32;
    let flush = |lanes: &mut [u64; 32], counts: &mut [u32; 256]| {
        for (byte, lane) in lanes.iter_mut().enumerate() {
            for bit in 0..8 {
                counts[byte * 8 + bit] += ((*lane >> (8 * bit)) & 0xff) as u32;
            }
            *lane = 0;
        }
    };
    for d in descriptors {
        for (byte, lane) in lanes.iter_mut().enumerate() {
            let b = (d[byte / 8] >> (8 * (byte % 8))) as u8;
            *lane += SPREAD[b as usize];
        }
        n += 1;
        pending += 1;
        if pending == 255 {
            flush(&mut lanes, &mut counts);
            pending = 0;
        }
    }
    if n == 0 {
        return None;
    }
    flush(&mut lanes, &mut counts);
    let half = n / 2 + n % 2;
    let mut out = [0u64; 4];
    for (i, &c) in counts.iter().enumerate() {
        if c >= half {
            out[i / 64] |= 1 << (i % 64);
        }
    }
    Some(out)
}

/// `SPREAD[b]` has bit `i` of `b` as the low bit of byte lane `i`.
const SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let mut i = 0;
        while i < 8 {
            t[b] |= (((b >> i) & 1) as u64) << (8 * i);
            i += 1;
        }
        b += 1;
    }
    t
};

/// SplitMix64's finaliser: a well-spread key for every node path.
fn mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn majority_is_the_per_bit_vote_with_ties_set() {
        let a = [0b1100u64, u64::MAX, 0, 1 << 63];
        let b = [0b1010u64, 0, 0, 1 << 63];
        // two descriptors: a bit set in either one is a tie, so it is set
        assert_eq!(
            majority([a, b].iter()),
            Some([0b1110, u64::MAX, 0, 1 << 63])
        );
        let c = [0b0001u64, 0, 0, 0];
        assert_eq!(majority([a, b, c].iter()), Some([0b1000, 0, 0, 1 << 63]));
        assert_eq!(majority(std::iter::empty()), None);
        // more than 255 descriptors go through the flush
        let many = vec![a; 600];
        assert_eq!(majority(many.iter().chain([b; 599].iter())), Some(a));
    }

    #[test]
    fn conversions_round_trip() {
        let d: Descriptor = std::array::from_fn(|i| (i * 37 + 5) as u8);
        assert_eq!(to_bytes(&to_words(&d)), d);
        assert_eq!(SPREAD[0b1000_0001], 0x0100_0000_0000_0001);
    }
}
