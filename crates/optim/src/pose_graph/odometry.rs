//! The odometry start: poses composed from the anchors along a spanning tree of the edges that
//! uses as few loop closures (edges between non-consecutive ids) as it can.

use super::IndexedEdge;
use crate::lie::LieGroup;
use std::collections::VecDeque;

/// Whether an edge joins consecutive vertex ids, as odometry does.
pub(crate) fn is_odometry(from: usize, to: usize) -> bool {
    from.abs_diff(to) == 1
}

/// The spanning tree of each vertex reachable from an anchor, found by a 0-1 breadth-first
/// search (odometry edges cost 0, loop closures 1): `parent[v] = Some(edge index)` for a vertex
/// reached through that edge, `None` for anchors and unreachable vertices. `reached[v]` tells
/// them apart.
pub(crate) struct SpanningTree {
    pub(crate) parent: Vec<Option<usize>>,
    pub(crate) reached: Vec<bool>,
    /// Vertices in the order they were reached (anchors first), so that a parent precedes its
    /// children.
    pub(crate) order: Vec<usize>,
}

impl SpanningTree {
    pub(crate) fn new<G, const N: usize>(
        num_vertices: usize,
        edges: &[IndexedEdge<'_, G, N>],
        anchors: &[usize],
    ) -> Self {
        let mut adjacent = vec![Vec::new(); num_vertices];
        for (k, e) in edges.iter().enumerate() {
            adjacent[e.from].push(k);
            adjacent[e.to].push(k);
        }
        let mut distance = vec![usize::MAX; num_vertices];
        let mut parent = vec![None; num_vertices];
        let mut reached = vec![false; num_vertices];
        let mut order = Vec::with_capacity(num_vertices);
        let mut queue = VecDeque::new();
        for &a in anchors {
            distance[a] = 0;
            queue.push_back(a);
        }
        while let Some(v) = queue.pop_front() {
            if reached[v] {
                continue;
            }
            reached[v] = true;
            order.push(v);
            for &k in &adjacent[v] {
                let e = &edges[k];
                let other = if e.from == v { e.to } else { e.from };
                let loop_closure = !is_odometry(e.id_from, e.id_to);
                let d = distance[v] + usize::from(loop_closure);
                if !reached[other] && d < distance[other] {
                    distance[other] = d;
                    parent[other] = Some(k);
                    if loop_closure {
                        queue.push_back(other);
                    } else {
                        queue.push_front(other);
                    }
                }
            }
        }
        Self {
            parent,
            reached,
            order,
        }
    }
}

/// Poses composed along the spanning tree from the anchors' given poses; vertices no anchor
/// reaches keep theirs.
pub(crate) fn compose<G: LieGroup<N>, const N: usize>(
    given: &[G],
    edges: &[IndexedEdge<'_, G, N>],
    tree: &SpanningTree,
) -> Vec<G> {
    let mut poses = given.to_vec();
    for &v in &tree.order {
        if let Some(k) = tree.parent[v] {
            let e = &edges[k];
            poses[v] = if e.to == v {
                poses[e.from].compose(&e.edge.measured)
            } else {
                poses[e.to].compose(&e.edge.measured.inverse())
            };
        }
    }
    poses
}
