//! Starting values for pose graphs, and loop closures that may be wrong.
//!
//! A pose graph with large rotation drift (MIT, sphere2500 with big noise) leads
//! Levenberg-Marquardt from its odometry start into a poor local minimum. The chordal
//! initialisation (Martinec and Pajdla 2007; Carlone et al. 2015, "Initialization techniques for
//! 3D SLAM: a survey on rotation estimation and its use in pose graph optimization") first
//! solves for all rotations at once, relaxing `R_j = R_i · R_ij` over every edge to a linear
//! least-squares problem in unconstrained matrices and projecting the result back onto the
//! rotations, then solves for the positions with those rotations held, again linearly. Both
//! steps see every loop closure, so the start is already near the global minimum.

mod chordal;
mod linear;
mod odometry;
mod robust;

pub use chordal::ChordalPose;
pub use robust::{GraduatedLoops, RobustLoopSummary};

use crate::error::{Error, Result};
use crate::g2o::{Edge, PoseGraph};
use std::collections::HashMap;

/// Where the optimisation of a pose graph starts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Initialisation {
    /// The poses of the file (composed from the edges in file order when it has none).
    AsGiven,
    /// Poses composed from the anchors along the odometry chain, loop closures only where the
    /// chain is broken.
    Odometry,
    /// Chordal relaxation of the rotations over all edges, then positions by linear least
    /// squares. The default: on every graph measured it reaches the lowest cost of the three (or
    /// the same minimum to 1e-9 relative), far lower on graphs with large rotation drift, and
    /// its cost in time is a few milliseconds to a few tens (docs/BENCHMARKS.md).
    #[default]
    Chordal,
}

impl std::str::FromStr for Initialisation {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "as-given" => Ok(Self::AsGiven),
            "odometry" => Ok(Self::Odometry),
            "chordal" => Ok(Self::Chordal),
            other => Err(Error::InvalidInput(format!(
                "unknown initialisation `{other}` (as-given, odometry or chordal)"
            ))),
        }
    }
}

impl Initialisation {
    /// The name [`FromStr`](std::str::FromStr) reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::AsGiven => "as-given",
            Self::Odometry => "odometry",
            Self::Chordal => "chordal",
        }
    }
}

impl std::fmt::Display for Initialisation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An edge with its ends as indices into the vertex list.
pub(crate) struct IndexedEdge<'a, G, const N: usize> {
    pub(crate) from: usize,
    pub(crate) to: usize,
    pub(crate) id_from: usize,
    pub(crate) id_to: usize,
    pub(crate) edge: &'a Edge<G, N>,
}

impl<G: ChordalPose<N>, const N: usize> PoseGraph<G, N> {
    /// The same graph with its vertices set to the start `init` gives. The anchors (the `FIX`
    /// vertices, or the first one, as [`build`](Self::build) fixes them) keep their given poses;
    /// vertices no edge path connects to an anchor keep theirs too.
    pub fn initialised(&self, init: Initialisation) -> Result<Self> {
        let vertices = self.initial_vertices();
        let index: HashMap<usize, usize> = vertices
            .iter()
            .enumerate()
            .map(|(i, (id, _))| (*id, i))
            .collect();
        let lookup = |id: usize| {
            index
                .get(&id)
                .copied()
                .ok_or_else(|| Error::InvalidInput(format!("the pose graph has no vertex {id}")))
        };
        let mut anchors = Vec::new();
        for id in &self.fixed {
            anchors.push(lookup(*id)?);
        }
        if anchors.is_empty() && !vertices.is_empty() {
            anchors.push(0);
        }
        let mut edges = Vec::with_capacity(self.edges.len());
        for edge in &self.edges {
            edges.push(IndexedEdge {
                from: lookup(edge.from)?,
                to: lookup(edge.to)?,
                id_from: edge.from,
                id_to: edge.to,
                edge,
            });
        }
        let given: Vec<G> = vertices.iter().map(|(_, t_wi)| t_wi.clone()).collect();
        let poses = match init {
            Initialisation::AsGiven => given,
            Initialisation::Odometry => {
                let tree = odometry::SpanningTree::new(given.len(), &edges, &anchors);
                odometry::compose(&given, &edges, &tree)
            }
            Initialisation::Chordal => {
                let tree = odometry::SpanningTree::new(given.len(), &edges, &anchors);
                let mut known: Vec<bool> = tree.reached.iter().map(|r| !r).collect();
                for &a in &anchors {
                    known[a] = true;
                }
                let inside: Vec<(usize, usize, &Edge<G, N>)> = edges
                    .iter()
                    .filter(|e| tree.reached[e.from] && tree.reached[e.to])
                    .map(|e| (e.from, e.to, e.edge))
                    .collect();
                G::chordal(&given, &inside, &known)?
            }
        };
        Ok(Self {
            vertices: vertices
                .iter()
                .zip(poses)
                .map(|((id, _), t_wi)| (*id, t_wi))
                .collect(),
            edges: self.edges.clone(),
            fixed: self.fixed.clone(),
        })
    }
}
