//! Descriptor matching: Hamming distance, brute-force nearest neighbours with Lowe's ratio
//! test and cross-check, and ORB-SLAM2's rotation-consistency filter.

use crate::descriptor::Descriptor;

/// ORB-SLAM2's strict distance threshold (`ORBmatcher::TH_LOW`), used for map-point matches.
pub const TH_LOW: u32 = 50;
/// ORB-SLAM2's loose distance threshold (`ORBmatcher::TH_HIGH`), used when tracking.
pub const TH_HIGH: u32 = 100;

/// Number of differing bits of two descriptors (four 64-bit popcounts).
#[inline(always)]
pub fn hamming(a: &Descriptor, b: &Descriptor) -> u32 {
    let mut d = 0;
    for (x, y) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        let mut wx = [0u8; 8];
        let mut wy = [0u8; 8];
        wx.copy_from_slice(x);
        wy.copy_from_slice(y);
        d += (u64::from_le_bytes(wx) ^ u64::from_le_bytes(wy)).count_ones();
    }
    d
}

/// A correspondence between `query[query_idx]` and `train[train_idx]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Match {
    /// Index in the query set.
    pub query_idx: usize,
    /// Index in the train set.
    pub train_idx: usize,
    /// Hamming distance.
    pub distance: u32,
}

/// The two nearest train descriptors of `q`: `(best index, best distance, second distance)`
/// (second is `u32::MAX` with a single train descriptor; the lowest index wins ties).
pub fn two_nearest(q: &Descriptor, train: &[Descriptor]) -> Option<(usize, u32, u32)> {
    // compiled also with the `popcnt` instruction (not in the x86-64 baseline, where
    // `count_ones` is a dozen bit operations)
    #[cfg(target_arch = "x86_64")]
    if let Some(simd) = slam_simd::V2::try_new() {
        return simd.vectorize(
            #[inline(always)]
            || two_nearest_portable(q, train),
        );
    }
    two_nearest_portable(q, train)
}

#[inline(always)]
fn two_nearest_portable(q: &Descriptor, train: &[Descriptor]) -> Option<(usize, u32, u32)> {
    let mut best = (usize::MAX, u32::MAX, u32::MAX);
    for (i, t) in train.iter().enumerate() {
        let d = hamming(q, t);
        if d < best.1 {
            best = (i, d, best.1);
        } else if d < best.2 {
            best.2 = d;
        }
    }
    (best.0 != usize::MAX).then_some(best)
}

/// Brute-force matcher: every query against every train descriptor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BruteForceMatcher {
    /// Keep a match only if `best < ratio * second` (Lowe's test; ORB-SLAM2 uses 0.6 to 0.9).
    /// `None` disables the test.
    pub ratio: Option<f32>,
    /// Keep a match only if the query is also the nearest neighbour of its train descriptor.
    pub cross_check: bool,
    /// Largest accepted distance (e.g. [`TH_LOW`] or [`TH_HIGH`]).
    pub max_distance: u32,
    /// Use rayon over the queries (needs the `parallel` feature; same result).
    pub parallel: bool,
}

impl Default for BruteForceMatcher {
    fn default() -> Self {
        Self {
            ratio: None,
            cross_check: true,
            max_distance: 256,
            parallel: true,
        }
    }
}

impl BruteForceMatcher {
    /// Matches `query` to `train`; at most one match per query, ordered by query index.
    pub fn match_descriptors(&self, query: &[Descriptor], train: &[Descriptor]) -> Vec<Match> {
        let forward = self.nearest_all(query, train);
        let backward = if self.cross_check {
            self.nearest_all(train, query)
        } else {
            Vec::new()
        };
        forward
            .into_iter()
            .enumerate()
            .filter_map(|(qi, n)| {
                let (ti, best, second) = n?;
                if best > self.max_distance {
                    return None;
                }
                if let Some(r) = self.ratio
                    && second != u32::MAX
                    && best as f32 >= r * second as f32
                {
                    return None;
                }
                if self.cross_check && backward[ti].map(|b| b.0) != Some(qi) {
                    return None;
                }
                Some(Match {
                    query_idx: qi,
                    train_idx: ti,
                    distance: best,
                })
            })
            .collect()
    }

    fn nearest_all(&self, a: &[Descriptor], b: &[Descriptor]) -> Vec<Option<(usize, u32, u32)>> {
        #[cfg(feature = "parallel")]
        if self.parallel {
            use rayon::prelude::*;
            return a.par_iter().map(|q| two_nearest(q, b)).collect();
        }
        a.iter().map(|q| two_nearest(q, b)).collect()
    }
}

/// ORB-SLAM2's rotation-consistency check: histogram of the angle differences of the
/// matches, keeping those in the (up to) three most populated bins; the second and third
/// count only if they hold at least a tenth of the first.
#[derive(Debug, Clone)]
pub struct RotationHistogram {
    bins: Vec<Vec<usize>>,
}

impl RotationHistogram {
    /// ORB-SLAM2's `HISTO_LENGTH`.
    pub const DEFAULT_BINS: usize = 30;

    /// An empty histogram of `n_bins` bins of `360 / n_bins` degrees (at least one bin).
    pub fn new(n_bins: usize) -> Self {
        Self {
            bins: vec![Vec::new(); n_bins.max(1)],
        }
    }

    /// Records match `id` whose keypoints have angles `angle1`, `angle2` (degrees).
    /// Non-finite angles are ignored.
    pub fn add(&mut self, id: usize, angle1: f32, angle2: f32) {
        let rot = (angle1 - angle2).rem_euclid(360.0);
        if !rot.is_finite() {
            return;
        }
        let n = self.bins.len();
        let bin = (rot * n as f32 / 360.0).round() as usize % n;
        self.bins[bin].push(id);
    }

    /// Ids of the matches in the kept bins, in ascending order.
    pub fn consistent(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.bins.len()).collect();
        // most populated first; the lower bin wins ties
        order.sort_by_key(|&b| std::cmp::Reverse(self.bins[b].len()));
        let top = self.bins[order[0]].len();
        let mut kept: Vec<usize> = Vec::new();
        for (rank, &b) in order.iter().take(3).enumerate() {
            let len = self.bins[b].len();
            if len == 0 || (rank > 0 && (len as f32) < 0.1 * top as f32) {
                break;
            }
            kept.extend(&self.bins[b]);
        }
        kept.sort_unstable();
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn desc(seed: u64) -> Descriptor {
        let mut d = [0u8; 32];
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        for b in &mut d {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            *b = s as u8;
        }
        d
    }

    proptest! {
        #[test]
        fn hamming_is_a_metric(a in any::<[u8; 32]>(), b in any::<[u8; 32]>(), c in any::<[u8; 32]>()) {
            prop_assert_eq!(hamming(&a, &a), 0);
            prop_assert_eq!(hamming(&a, &b), hamming(&b, &a));
            prop_assert!(hamming(&a, &c) <= hamming(&a, &b) + hamming(&b, &c));
            let bitwise: u32 = a.iter().zip(&b).map(|(x, y)| (x ^ y).count_ones()).sum();
            prop_assert_eq!(hamming(&a, &b), bitwise);
        }
    }

    #[test]
    fn finds_perturbed_copies_and_rejects_ambiguous() {
        let train: Vec<Descriptor> = (0..50).map(desc).collect();
        let mut query: Vec<Descriptor> = train.iter().rev().cloned().collect();
        for (i, q) in query.iter_mut().enumerate() {
            q[i % 32] ^= 0b101; // 2 bits off
        }
        let m = BruteForceMatcher {
            ratio: Some(0.8),
            ..BruteForceMatcher::default()
        }
        .match_descriptors(&query, &train);
        assert_eq!(m.len(), 50);
        for x in &m {
            assert_eq!(x.train_idx, 49 - x.query_idx);
            assert_eq!(x.distance, 2);
        }
        // two identical train descriptors: the ratio test rejects, plain matching keeps
        let twins = vec![train[0], train[0]];
        let strict = BruteForceMatcher {
            ratio: Some(0.9),
            cross_check: false,
            ..BruteForceMatcher::default()
        };
        assert!(strict.match_descriptors(&train[..1], &twins).is_empty());
        let loose = BruteForceMatcher {
            cross_check: false,
            ..BruteForceMatcher::default()
        };
        assert_eq!(loose.match_descriptors(&train[..1], &twins).len(), 1);
        assert!(loose.match_descriptors(&[], &twins).is_empty());
        assert!(loose.match_descriptors(&twins, &[]).is_empty());
    }

    #[test]
    fn cross_check_drops_one_sided_matches() {
        let a = desc(1);
        let mut near = a;
        near[0] ^= 1;
        let mut far = a;
        far[0] ^= 0x0F;
        // both queries prefer train 0, which prefers query `near`
        let m = BruteForceMatcher::default().match_descriptors(&[far, near], &[a]);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].query_idx, 1);
    }

    #[test]
    fn serial_and_parallel_agree() {
        let q: Vec<Descriptor> = (0..300).map(desc).collect();
        let t: Vec<Descriptor> = (150..500).map(desc).collect();
        let m = BruteForceMatcher {
            ratio: Some(0.9),
            ..BruteForceMatcher::default()
        };
        let serial = BruteForceMatcher {
            parallel: false,
            ..m
        };
        assert_eq!(
            m.match_descriptors(&q, &t),
            serial.match_descriptors(&q, &t)
        );
    }

    #[test]
    fn rotation_histogram_keeps_the_dominant_rotations() {
        let mut h = RotationHistogram::new(RotationHistogram::DEFAULT_BINS);
        for i in 0..100 {
            h.add(i, 10.0 + (i % 3) as f32, 0.0); // ~ +11 deg: one bin
        }
        for i in 100..140 {
            h.add(i, 0.0, 90.0); // 270 deg
        }
        for i in 140..145 {
            h.add(i, 180.0, 0.0); // 5 outliers: below 10 % of the top bin
        }
        h.add(145, 359.9, 0.0); // wraps to bin 0
        let kept = h.consistent();
        assert_eq!(kept.len(), 140);
        assert!(kept.iter().all(|&i| i < 140));
    }
}
