//! The covisibility graph: keyframes that see the same points are neighbours, weighted by how
//! many they share, and a spanning tree of parents links every keyframe to the one it shared
//! most with when it was inserted (the tree that loop closing's essential graph will follow).
//!
//! The [`Map`](super::Map) counts the points each pair of keyframes shares as observations come
//! and go ([`CovisibilityGraph::share`], [`CovisibilityGraph::unshare`]: a change costs the
//! point's observers, not a recount of the keyframe's points), and the edges follow from the
//! counts with four properties: they are symmetric; an edge's weight is the number of points
//! the two keyframes share (never 0); every pair sharing at least [`COVISIBILITY_THRESHOLD`]
//! points is an edge; a keyframe that shares any point has at least one edge (the best
//! neighbour when none reaches the threshold, as ORB-SLAM2's `UpdateConnections`).

use std::collections::{BTreeMap, BTreeSet};

use super::ids::KeyFrameId;

/// Shared points that make a covisibility edge (ORB-SLAM2's threshold).
pub const COVISIBILITY_THRESHOLD: usize = 15;

/// Covisibility weights and the spanning tree.
#[derive(Debug, Clone, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CovisibilityGraph {
    /// Points shared by each pair of keyframes that shares any (both directions).
    shared: BTreeMap<KeyFrameId, BTreeMap<KeyFrameId, usize>>,
    /// For a keyframe sharing points but with no pair at the threshold: its best neighbour
    /// (most points, then lowest id), which is an edge of both.
    fallback: BTreeMap<KeyFrameId, KeyFrameId>,
    /// Keyframes whose fallback is the key (the reverse of `fallback`).
    fallback_of: BTreeMap<KeyFrameId, BTreeSet<KeyFrameId>>,
    parents: BTreeMap<KeyFrameId, KeyFrameId>,
    children: BTreeMap<KeyFrameId, BTreeSet<KeyFrameId>>,
}

impl CovisibilityGraph {
    /// The weight of the edge between `a` and `b` (0 when they are not neighbours).
    pub fn weight(&self, a: KeyFrameId, b: KeyFrameId) -> usize {
        let w = self.count(a, b);
        let edge = w >= COVISIBILITY_THRESHOLD
            || self.fallback.get(&a) == Some(&b)
            || self.fallback.get(&b) == Some(&a);
        if w > 0 && edge { w } else { 0 }
    }

    /// The neighbours of `kf` and their weights, in id order.
    pub fn neighbours(&self, kf: KeyFrameId) -> impl Iterator<Item = (KeyFrameId, usize)> + '_ {
        let fallback = self.fallback.get(&kf).copied();
        let fallback_of = self.fallback_of.get(&kf);
        self.shared
            .get(&kf)
            .into_iter()
            .flat_map(|w| w.iter().map(|(k, n)| (*k, *n)))
            .filter(move |(k, n)| {
                *n >= COVISIBILITY_THRESHOLD
                    || fallback == Some(*k)
                    || fallback_of.is_some_and(|f| f.contains(k))
            })
    }

    /// `kf` and its neighbours (ORB-SLAM2's connected keyframes with the keyframe itself):
    /// the window of local BA, the group of a loop candidate, the side a loop correction moves.
    pub fn neighbourhood(&self, kf: KeyFrameId) -> BTreeSet<KeyFrameId> {
        self.neighbours(kf)
            .map(|n| n.0)
            .chain(std::iter::once(kf))
            .collect()
    }

    /// The neighbours of `kf`, most shared points first (ties by id), at most `n`.
    pub fn best_covisible(&self, kf: KeyFrameId, n: usize) -> Vec<KeyFrameId> {
        let mut v: Vec<(usize, KeyFrameId)> = self.neighbours(kf).map(|(k, w)| (w, k)).collect();
        v.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        v.into_iter().take(n).map(|(_, k)| k).collect()
    }

    /// The spanning-tree parent of `kf` (none for the first keyframe).
    pub fn parent(&self, kf: KeyFrameId) -> Option<KeyFrameId> {
        self.parents.get(&kf).copied()
    }

    /// The spanning-tree children of `kf`, in id order.
    pub fn children(&self, kf: KeyFrameId) -> impl Iterator<Item = KeyFrameId> + '_ {
        self.children.get(&kf).into_iter().flatten().copied()
    }

    /// Every keyframe the graph refers to (with repeats), for checking a loaded map.
    pub(super) fn referenced(&self) -> Vec<KeyFrameId> {
        let mut ids = Vec::new();
        for (a, w) in &self.shared {
            ids.push(*a);
            ids.extend(w.keys());
        }
        for m in [&self.fallback, &self.parents] {
            ids.extend(m.iter().flat_map(|(a, b)| [*a, *b]));
        }
        for m in [&self.fallback_of, &self.children] {
            for (a, set) in m {
                ids.push(*a);
                ids.extend(set);
            }
        }
        ids
    }

    /// Points `a` and `b` share (edge or not).
    fn count(&self, a: KeyFrameId, b: KeyFrameId) -> usize {
        self.shared
            .get(&a)
            .and_then(|w| w.get(&b))
            .copied()
            .unwrap_or(0)
    }

    /// `kf` now sees a point that `others` see too.
    pub(super) fn share(&mut self, kf: KeyFrameId, others: impl IntoIterator<Item = KeyFrameId>) {
        self.change(kf, others, true);
    }

    /// `kf` no longer sees a point that `others` see.
    pub(super) fn unshare(&mut self, kf: KeyFrameId, others: impl IntoIterator<Item = KeyFrameId>) {
        self.change(kf, others, false);
    }

    fn change(&mut self, kf: KeyFrameId, others: impl IntoIterator<Item = KeyFrameId>, add: bool) {
        let mut touched = vec![kf];
        for other in others.into_iter().filter(|o| *o != kf) {
            for (x, y) in [(kf, other), (other, kf)] {
                let row = self.shared.entry(x).or_default();
                let n = row.entry(y).or_insert(0);
                *n = if add { *n + 1 } else { n.saturating_sub(1) };
                if *n == 0 {
                    row.remove(&y);
                }
            }
            touched.push(other);
        }
        for k in touched {
            self.update_fallback(k);
        }
    }

    /// The keyframe `kf` shares most points with (ties: the lowest id).
    fn most_shared(&self, kf: KeyFrameId) -> Option<KeyFrameId> {
        self.shared.get(&kf).and_then(|w| {
            w.iter()
                .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
                .map(|(k, _)| *k)
        })
    }

    /// Recomputes the fallback edge of `kf` from its counts.
    fn update_fallback(&mut self, kf: KeyFrameId) {
        let row = self.shared.get(&kf);
        let strong = row.is_some_and(|w| w.values().any(|n| *n >= COVISIBILITY_THRESHOLD));
        let best = if strong { None } else { self.most_shared(kf) };
        if let Some(old) = self.fallback.remove(&kf)
            && let Some(set) = self.fallback_of.get_mut(&old)
        {
            set.remove(&kf);
        }
        if let Some(best) = best {
            self.fallback.insert(kf, best);
            self.fallback_of.entry(best).or_default().insert(kf);
        }
    }

    /// Takes `other`'s keyframes, whose ids are not this graph's (another map of the atlas,
    /// merged into this one): the two share no points yet, so each keeps its edges and tree.
    pub(super) fn absorb(&mut self, other: CovisibilityGraph) {
        self.shared.extend(other.shared);
        self.fallback.extend(other.fallback);
        self.fallback_of.extend(other.fallback_of);
        self.parents.extend(other.parents);
        self.children.extend(other.children);
    }

    /// Makes the neighbour `kf` shares most points with its spanning-tree parent, if it has no
    /// parent yet (a keyframe's first connection, at insertion).
    pub(super) fn set_parent_to_best(&mut self, kf: KeyFrameId) {
        if self.parents.contains_key(&kf) {
            return;
        }
        if let Some(best) = self.most_shared(kf) {
            self.adopt(kf, best);
        }
    }

    /// Removes `kf` (its points must be detached first, so it shares none): its
    /// children are re-parented as ORB-SLAM2's `KeyFrame::SetBadFlag` does: starting from
    /// `kf`'s parent, the child with the heaviest edge to a keyframe already in the tree takes
    /// that keyframe as parent and joins the candidates, until none is left; children with no
    /// edge to the tree take `kf`'s parent.
    pub(super) fn remove_keyframe(&mut self, kf: KeyFrameId) {
        let others: Vec<KeyFrameId> = self
            .shared
            .get(&kf)
            .map(|w| {
                w.iter()
                    .flat_map(|(k, n)| std::iter::repeat_n(*k, *n))
                    .collect()
            })
            .unwrap_or_default();
        self.unshare(kf, others);
        self.shared.remove(&kf);
        self.fallback.remove(&kf);
        self.fallback_of.remove(&kf);
        let parent = self.parents.remove(&kf);
        if let Some(p) = parent
            && let Some(siblings) = self.children.get_mut(&p)
        {
            siblings.remove(&kf);
        }
        let mut orphans = self.children.remove(&kf).unwrap_or_default();
        let mut candidates: BTreeSet<KeyFrameId> = parent.into_iter().collect();
        while !orphans.is_empty() {
            let best = orphans
                .iter()
                .flat_map(|&child| {
                    let graph = &*self;
                    candidates
                        .iter()
                        .map(move |&c| (graph.weight(child, c), child, c))
                })
                .filter(|(w, ..)| *w > 0)
                .max_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)).then(b.2.cmp(&a.2)));
            let Some((_, child, new_parent)) = best else {
                break;
            };
            orphans.remove(&child);
            self.adopt(child, new_parent);
            candidates.insert(child);
        }
        for child in orphans {
            match parent {
                Some(p) => self.adopt(child, p),
                None => {
                    self.parents.remove(&child);
                }
            }
        }
    }

    fn adopt(&mut self, child: KeyFrameId, parent: KeyFrameId) {
        self.parents.insert(child, parent);
        self.children.entry(parent).or_default().insert(child);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `kf` sees `n` more points that `others` see too.
    fn share(g: &mut CovisibilityGraph, kf: u64, others: &[u64], n: usize) {
        for _ in 0..n {
            g.share(KeyFrameId(kf), others.iter().map(|k| KeyFrameId(*k)));
        }
    }

    #[test]
    fn edges_are_symmetric_thresholded_and_fall_back_to_the_best() {
        let mut g = CovisibilityGraph::default();
        let (a, b, c) = (KeyFrameId(0), KeyFrameId(1), KeyFrameId(2));
        share(&mut g, 1, &[0], 20);
        g.set_parent_to_best(b);
        assert_eq!((g.weight(a, b), g.weight(b, a)), (20, 20));
        assert_eq!(g.parent(b), Some(a));
        // Below the threshold with both: only the best (ties: lowest id).
        share(&mut g, 2, &[0, 1], 10);
        g.set_parent_to_best(c);
        assert_eq!(g.neighbours(c).collect::<Vec<_>>(), vec![(a, 10)]);
        assert_eq!(g.best_covisible(a, 5), vec![b, c]);
        assert_eq!(g.children(a).collect::<Vec<_>>(), vec![b, c]);
        // c loses the points it shared with a: the edge to a goes, b is the best now; the
        // tree stays.
        for _ in 0..10 {
            g.unshare(c, [a]);
        }
        for _ in 0..6 {
            g.unshare(c, [b]);
        }
        assert_eq!(g.weight(a, c), 0);
        assert_eq!(g.weight(b, c), 4);
        assert_eq!(g.parent(c), Some(a));
    }

    #[test]
    fn removing_a_keyframe_reparents_its_children() {
        let mut g = CovisibilityGraph::default();
        // 0 ← 1 ← {2, 3}; 2 and 3 share with 0 and with each other.
        share(&mut g, 1, &[0], 30);
        g.set_parent_to_best(KeyFrameId(1));
        share(&mut g, 2, &[1], 40);
        share(&mut g, 2, &[0], 20);
        g.set_parent_to_best(KeyFrameId(2));
        share(&mut g, 3, &[1], 50);
        share(&mut g, 3, &[2], 25);
        g.set_parent_to_best(KeyFrameId(3));
        assert_eq!(g.parent(KeyFrameId(3)), Some(KeyFrameId(1)));
        g.remove_keyframe(KeyFrameId(1));
        assert_eq!(g.weight(KeyFrameId(1), KeyFrameId(2)), 0);
        // 2 joins the tree at 0 (its edge to it), then 3 at 2.
        assert_eq!(g.parent(KeyFrameId(2)), Some(KeyFrameId(0)));
        assert_eq!(g.parent(KeyFrameId(3)), Some(KeyFrameId(2)));
        assert_eq!(g.parent(KeyFrameId(1)), None);
    }
}
