//! The covisibility graph: keyframes that see the same points are neighbours, weighted by how
//! many they share, and a spanning tree of parents links every keyframe to the one it shared
//! most with when it was inserted (the tree that loop closing's essential graph will follow).
//!
//! The [`Map`](super::Map) recomputes a keyframe's edges from its shared points whenever its
//! observations change ([`CovisibilityGraph::connect`]), which keeps four properties: the
//! edges are symmetric; an edge's weight is the number of points the two keyframes share (never
//! 0); every pair sharing at least [`COVISIBILITY_THRESHOLD`] points is an edge; a keyframe that
//! shares any point has at least one edge (the best neighbour when none reaches the threshold,
//! as ORB-SLAM2's `UpdateConnections`).

use std::collections::{BTreeMap, BTreeSet};

use super::ids::KeyFrameId;

/// Shared points that make a covisibility edge (ORB-SLAM2's threshold).
pub const COVISIBILITY_THRESHOLD: usize = 15;

/// Covisibility weights and the spanning tree.
#[derive(Debug, Clone, Default)]
pub struct CovisibilityGraph {
    weights: BTreeMap<KeyFrameId, BTreeMap<KeyFrameId, usize>>,
    parents: BTreeMap<KeyFrameId, KeyFrameId>,
    children: BTreeMap<KeyFrameId, BTreeSet<KeyFrameId>>,
}

impl CovisibilityGraph {
    /// The weight of the edge between `a` and `b` (0 when they are not neighbours).
    pub fn weight(&self, a: KeyFrameId, b: KeyFrameId) -> usize {
        self.weights
            .get(&a)
            .and_then(|w| w.get(&b))
            .copied()
            .unwrap_or(0)
    }

    /// The neighbours of `kf` and their weights, in id order.
    pub fn neighbours(&self, kf: KeyFrameId) -> impl Iterator<Item = (KeyFrameId, usize)> + '_ {
        self.weights
            .get(&kf)
            .into_iter()
            .flat_map(|w| w.iter().map(|(k, n)| (*k, *n)))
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

    /// Sets the edges of `kf` from `shared` (keyframe → points shared with `kf`, without `kf`
    /// itself): its old edges take their new weights or go when nothing is shared any more,
    /// every pair reaching the threshold becomes an edge, and a keyframe left without an edge
    /// gets its best neighbour (most points, then lowest id). With `first`, that best
    /// neighbour also becomes its spanning-tree parent.
    pub(super) fn connect(
        &mut self,
        kf: KeyFrameId,
        shared: &BTreeMap<KeyFrameId, usize>,
        first: bool,
    ) {
        let old: Vec<KeyFrameId> = self.neighbours(kf).map(|(k, _)| k).collect();
        for other in old {
            match shared.get(&other) {
                Some(&w) => self.set(kf, other, w),
                None => self.remove(kf, other),
            }
        }
        for (&other, &w) in shared {
            if w >= COVISIBILITY_THRESHOLD {
                self.set(kf, other, w);
            }
        }
        let best = shared
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            .map(|(k, w)| (*k, *w));
        let Some((best, w)) = best else { return };
        if self.neighbours(kf).next().is_none() {
            self.set(kf, best, w);
        }
        if first && best != kf && !self.parents.contains_key(&kf) {
            self.adopt(kf, best);
        }
    }

    /// Removes `kf`: its edges go, and its children are re-parented as ORB-SLAM2's
    /// `KeyFrame::SetBadFlag` does: starting from `kf`'s parent, the child with the heaviest
    /// edge to a keyframe already in the tree takes that keyframe as parent and joins the
    /// candidates, until none is left; children with no edge to the tree take `kf`'s parent.
    pub(super) fn remove_keyframe(&mut self, kf: KeyFrameId) {
        for (other, _) in self.neighbours(kf).collect::<Vec<_>>() {
            self.remove(kf, other);
        }
        self.weights.remove(&kf);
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

    fn set(&mut self, a: KeyFrameId, b: KeyFrameId, w: usize) {
        self.weights.entry(a).or_default().insert(b, w);
        self.weights.entry(b).or_default().insert(a, w);
    }

    fn remove(&mut self, a: KeyFrameId, b: KeyFrameId) {
        for (x, y) in [(a, b), (b, a)] {
            if let Some(w) = self.weights.get_mut(&x) {
                w.remove(&y);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shared(pairs: &[(u64, usize)]) -> BTreeMap<KeyFrameId, usize> {
        pairs.iter().map(|(k, w)| (KeyFrameId(*k), *w)).collect()
    }

    #[test]
    fn edges_are_symmetric_thresholded_and_fall_back_to_the_best() {
        let mut g = CovisibilityGraph::default();
        let (a, b, c) = (KeyFrameId(0), KeyFrameId(1), KeyFrameId(2));
        g.connect(b, &shared(&[(0, 20)]), true);
        assert_eq!((g.weight(a, b), g.weight(b, a)), (20, 20));
        assert_eq!(g.parent(b), Some(a));
        // Below the threshold with both: only the best (ties: lowest id).
        g.connect(c, &shared(&[(0, 10), (1, 10)]), true);
        assert_eq!(g.neighbours(c).collect::<Vec<_>>(), vec![(a, 10)]);
        assert_eq!(g.best_covisible(a, 5), vec![b, c]);
        assert_eq!(g.children(a).collect::<Vec<_>>(), vec![b, c]);
        // c's points change: the edge to a goes, b is the best now; the tree stays.
        g.connect(c, &shared(&[(1, 4)]), false);
        assert_eq!(g.weight(a, c), 0);
        assert_eq!(g.weight(b, c), 4);
        assert_eq!(g.parent(c), Some(a));
    }
}
