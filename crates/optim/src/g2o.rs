//! Pose graphs in g2o's text format (`VERTEX_SE3:QUAT`, `EDGE_SE3:QUAT`, `VERTEX_SE2`,
//! `EDGE_SE2`, `FIX`), built into a [`FactorGraph`] with exactly the objective GTSAM's
//! `readG2o` + `BetweenFactor` give: `r = Log(Z⁻¹ · T_wi⁻¹ · T_wj)`, information from the file
//! (SE3 blocks reordered from g2o's (translation, rotation) to our (rotation, translation)),
//! cost `½ Σ rᵀ Ω r`, and the first pose fixed when the file fixes none.

use crate::error::{Error, Result};
use crate::factors::Between;
use crate::graph::FactorGraph;
use crate::lie::{LieGroup, Se2, Se3, So3};
use crate::noise::SqrtInformation;
use crate::robust::RobustKernel;
use crate::variable::{Key, Variable};
use nalgebra::{SMatrix, Vector3};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// A relative-pose measurement between two vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge<G, const N: usize> {
    /// Vertex id of `T_wi`.
    pub from: usize,
    /// Vertex id of `T_wj`.
    pub to: usize,
    /// The measured `T_ij = T_wi⁻¹ · T_wj`.
    pub measured: G,
    /// Information matrix in our tangent order (rotation first for SE3; x, y, θ for SE2).
    pub information: SMatrix<f64, N, N>,
}

/// A pose graph: vertices by id (in file order), edges, and fixed vertex ids.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseGraph<G, const N: usize> {
    /// `(id, T_wi)` in file order: vertex i's pose in the graph's world frame.
    pub vertices: Vec<(usize, G)>,
    /// Edges in file order.
    pub edges: Vec<Edge<G, N>>,
    /// Ids given by `FIX` lines.
    pub fixed: Vec<usize>,
}

/// The variable key of each vertex id, in vertex order.
pub type VertexKeys<G> = Vec<(usize, Key<G>)>;

/// A g2o file: planar or 3D.
#[derive(Debug, Clone, PartialEq)]
pub enum G2o {
    /// `VERTEX_SE2` / `EDGE_SE2`.
    Se2(PoseGraph<Se2, 3>),
    /// `VERTEX_SE3:QUAT` / `EDGE_SE3:QUAT`.
    Se3(PoseGraph<Se3, 6>),
}

impl G2o {
    /// Number of vertices (derived from the edges when the file lists none).
    pub fn num_vertices(&self) -> usize {
        match self {
            Self::Se2(g) => g.initial_vertices().len(),
            Self::Se3(g) => g.initial_vertices().len(),
        }
    }

    /// Number of edges.
    pub fn num_edges(&self) -> usize {
        match self {
            Self::Se2(g) => g.edges.len(),
            Self::Se3(g) => g.edges.len(),
        }
    }

    /// The file's text.
    pub fn to_g2o_string(&self) -> String {
        match self {
            Self::Se2(g) => g.to_g2o_string(),
            Self::Se3(g) => g.to_g2o_string(),
        }
    }

    /// Writes the file.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_g2o_string()).map_err(Error::io(path))
    }
}

/// Reads a g2o file.
pub fn read_g2o(path: impl AsRef<Path>) -> Result<G2o> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(Error::io(path))?;
    parse_g2o(&text, &path.display().to_string())
}

/// The g2o upper-triangle order of the 6x6 SE3 information is (x, y, z, qx, qy, qz); ours is
/// rotation first.
const SE3_G2O_TO_OURS: [usize; 6] = [3, 4, 5, 0, 1, 2];

/// Tokens of one line with the context for errors.
struct Line<'a> {
    file: &'a str,
    number: usize,
    tokens: std::str::SplitWhitespace<'a>,
}

impl<'a> Line<'a> {
    fn error(&self, token: &str, message: impl Into<String>) -> Error {
        Error::Parse {
            path: self.file.to_string(),
            line: self.number,
            token: token.to_string(),
            message: message.into(),
        }
    }

    fn next_token(&mut self, what: &str) -> Result<&'a str> {
        let token = self.tokens.next();
        token.ok_or_else(|| self.error("", format!("missing {what}")))
    }

    fn id(&mut self) -> Result<usize> {
        let t = self.next_token("vertex id")?;
        t.parse()
            .map_err(|_| self.error(t, "expected a non-negative integer vertex id"))
    }

    fn number(&mut self) -> Result<f64> {
        let t = self.next_token("number")?;
        match t.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(self.error(t, "value is not finite")),
            Err(_) => Err(self.error(t, "expected a number")),
        }
    }

    fn numbers<const K: usize>(&mut self) -> Result<[f64; K]> {
        let mut out = [0.0; K];
        for x in &mut out {
            *x = self.number()?;
        }
        Ok(out)
    }

    fn end(&mut self) -> Result<()> {
        match self.tokens.next() {
            Some(t) => Err(self.error(t, "unexpected extra token")),
            None => Ok(()),
        }
    }

    fn se3(&mut self) -> Result<Se3> {
        let [x, y, z, qx, qy, qz, qw] = self.numbers::<7>()?;
        let rotation =
            So3::from_wxyz(qw, qx, qy, qz).ok_or_else(|| self.error("", "zero quaternion"))?;
        Ok(Se3::new(rotation, Vector3::new(x, y, z)))
    }

    /// The upper triangle, row by row, of an `N x N` symmetric matrix with rows and columns
    /// permuted by `order` (file index → our index).
    fn information<const N: usize>(&mut self, order: [usize; N]) -> Result<SMatrix<f64, N, N>> {
        let mut m = SMatrix::<f64, N, N>::zeros();
        for r in 0..N {
            for c in r..N {
                let v = self.number()?;
                let (i, j) = (order[r], order[c]);
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        SqrtInformation::from_information(&m, "edge")
            .map_err(|_| self.error("", "information matrix is not positive definite"))?;
        Ok(m)
    }
}

/// Parses g2o text; `file` names it in errors.
pub fn parse_g2o(text: &str, file: &str) -> Result<G2o> {
    let mut se2 = PoseGraph::<Se2, 3>::empty();
    let mut se3 = PoseGraph::<Se3, 6>::empty();
    let mut fixed = Vec::new();
    let mut kinds = (false, false);
    for (index, raw) in text.lines().enumerate() {
        let content = raw.split('#').next().unwrap_or("");
        let mut line = Line {
            file,
            number: index + 1,
            tokens: content.split_whitespace(),
        };
        let Some(tag) = line.tokens.next() else {
            continue;
        };
        match tag {
            "VERTEX_SE3:QUAT" => {
                kinds.1 = true;
                let id = line.id()?;
                se3.vertices.push((id, line.se3()?));
            }
            "EDGE_SE3:QUAT" => {
                kinds.1 = true;
                let (from, to) = (line.id()?, line.id()?);
                let measured = line.se3()?;
                let information = line.information(SE3_G2O_TO_OURS)?;
                se3.edges.push(Edge {
                    from,
                    to,
                    measured,
                    information,
                });
            }
            "VERTEX_SE2" => {
                kinds.0 = true;
                let id = line.id()?;
                let [x, y, t] = line.numbers::<3>()?;
                se2.vertices.push((id, Se2::new(x, y, t)));
            }
            "EDGE_SE2" => {
                kinds.0 = true;
                let (from, to) = (line.id()?, line.id()?);
                let [x, y, t] = line.numbers::<3>()?;
                let information = line.information([0, 1, 2])?;
                se2.edges.push(Edge {
                    from,
                    to,
                    measured: Se2::new(x, y, t),
                    information,
                });
            }
            "FIX" => {
                while let Some(t) = line.tokens.next() {
                    fixed.push(
                        t.parse()
                            .map_err(|_| line.error(t, "expected a vertex id"))?,
                    );
                }
            }
            other => return Err(line.error(other, "unsupported g2o element")),
        }
        line.end()?;
    }
    let dataset = match kinds {
        (true, true) => {
            return Err(Error::Parse {
                path: file.to_string(),
                line: 0,
                token: String::new(),
                message: "the file mixes SE2 and SE3 elements".into(),
            });
        }
        (true, false) => {
            se2.fixed = fixed;
            G2o::Se2(se2)
        }
        _ => {
            se3.fixed = fixed;
            G2o::Se3(se3)
        }
    };
    match &dataset {
        G2o::Se2(g) => g.check(file)?,
        G2o::Se3(g) => g.check(file)?,
    }
    Ok(dataset)
}

/// A pose type with a g2o text form (implemented for [`Se2`] and [`Se3`]).
pub trait G2oPose: Sized {
    /// The vertex tag.
    const VERTEX: &'static str;
    /// The edge tag.
    const EDGE: &'static str;
    /// File order of our tangent indices (inverse of the read permutation).
    const ORDER: &'static [usize];
    /// Appends the pose's numbers as g2o writes them.
    fn write(&self, out: &mut String);
}

impl G2oPose for Se3 {
    const VERTEX: &'static str = "VERTEX_SE3:QUAT";
    const EDGE: &'static str = "EDGE_SE3:QUAT";
    const ORDER: &'static [usize] = &SE3_G2O_TO_OURS;
    fn write(&self, out: &mut String) {
        let t = self.translation;
        let q = self.rotation.quaternion();
        let _ = write!(
            out,
            "{} {} {} {} {} {} {}",
            t.x, t.y, t.z, q.i, q.j, q.k, q.w
        );
    }
}

impl G2oPose for Se2 {
    const VERTEX: &'static str = "VERTEX_SE2";
    const EDGE: &'static str = "EDGE_SE2";
    const ORDER: &'static [usize] = &[0, 1, 2];
    fn write(&self, out: &mut String) {
        let t = self.translation;
        let _ = write!(out, "{} {} {}", t.x, t.y, self.angle());
    }
}

impl<G: LieGroup<N> + Variable + G2oPose, const N: usize> PoseGraph<G, N> {
    fn empty() -> Self {
        Self {
            vertices: Vec::new(),
            edges: Vec::new(),
            fixed: Vec::new(),
        }
    }

    /// Checks ids: unique vertices, and with vertices present every edge and FIX refers to one.
    fn check(&self, file: &str) -> Result<()> {
        let mut seen = HashMap::new();
        for (i, (id, _)) in self.vertices.iter().enumerate() {
            if seen.insert(*id, i).is_some() {
                return Err(Error::InvalidFactor {
                    factor: i,
                    message: format!("{file}: vertex {id} is defined twice"),
                });
            }
        }
        if !self.vertices.is_empty() {
            for (k, e) in self.edges.iter().enumerate() {
                for id in [e.from, e.to] {
                    if !seen.contains_key(&id) {
                        return Err(Error::InvalidFactor {
                            factor: k,
                            message: format!("{file}: edge {k} refers to unknown vertex {id}"),
                        });
                    }
                }
            }
        }
        for (k, e) in self.edges.iter().enumerate() {
            if e.from == e.to {
                return Err(Error::InvalidFactor {
                    factor: k,
                    message: format!("{file}: edge {k} connects vertex {} to itself", e.from),
                });
            }
        }
        Ok(())
    }

    /// Initial values of a file without vertices, as GTSAM's `load2D` makes them: edges in file
    /// order, a missing `from` vertex starts at the identity, a missing `to` vertex is
    /// `T_from · Z`.
    fn vertices_from_edges(&self) -> Vec<(usize, G)> {
        // `T_wi` of each vertex i met so far.
        let mut t_w: HashMap<usize, G> = HashMap::new();
        for e in &self.edges {
            let t_w_from = t_w.entry(e.from).or_insert_with(G::identity).clone();
            t_w.entry(e.to)
                .or_insert_with(|| t_w_from.compose(&e.measured));
        }
        let mut vertices: Vec<(usize, G)> = t_w.into_iter().collect();
        vertices.sort_by_key(|(id, _)| *id);
        vertices
    }

    /// The vertices, derived from the edges if the file had none.
    pub fn initial_vertices(&self) -> Vec<(usize, G)> {
        if self.vertices.is_empty() {
            self.vertices_from_edges()
        } else {
            self.vertices.clone()
        }
    }

    /// The factor graph of this pose graph and the key of each vertex (same order as
    /// [`initial_vertices`](Self::initial_vertices)). Fixed vertices: the file's `FIX` ids, or
    /// the first vertex if there are none.
    pub fn build(&self) -> Result<(FactorGraph, VertexKeys<G>)> {
        self.build_with_kernels(|_| None)
    }

    /// As [`build`](Self::build), with the robust kernel `kernel(k)` on edge `k`.
    pub fn build_with_kernels(
        &self,
        kernel: impl Fn(usize) -> Option<RobustKernel>,
    ) -> Result<(FactorGraph, VertexKeys<G>)> {
        let mut graph = FactorGraph::new();
        let vertices = self.initial_vertices();
        let mut keys = HashMap::with_capacity(vertices.len());
        let mut ordered = Vec::with_capacity(vertices.len());
        for (id, t_wi) in vertices {
            let key = graph.add_variable(t_wi);
            keys.insert(id, key);
            ordered.push((id, key));
        }
        if self.fixed.is_empty() {
            if let Some((_, k)) = ordered.first() {
                graph.fix(*k);
            }
        } else {
            for id in &self.fixed {
                let key = keys.get(id).ok_or_else(|| Error::InvalidFactor {
                    factor: 0,
                    message: format!("FIX refers to unknown vertex {id}"),
                })?;
                graph.fix(*key);
            }
        }
        for (k, e) in self.edges.iter().enumerate() {
            let sqrt_info =
                SqrtInformation::from_information(&e.information, &format!("edge {k}"))?;
            let factor = Between::new(keys[&e.from], keys[&e.to], &e.measured, sqrt_info);
            graph.push_factor(Box::new(factor), kernel(k))?;
        }
        Ok((graph, ordered))
    }

    /// The same pose graph with the vertex poses taken from `graph`.
    pub fn with_solution(&self, graph: &FactorGraph, keys: &[(usize, Key<G>)]) -> Self {
        Self {
            vertices: keys
                .iter()
                .filter_map(|(id, k)| graph.value(*k).map(|t_wi| (*id, t_wi.clone())))
                .collect(),
            edges: self.edges.clone(),
            fixed: self.fixed.clone(),
        }
    }

    /// The g2o text.
    pub fn to_g2o_string(&self) -> String {
        let mut out = String::new();
        for (id, t_wi) in &self.vertices {
            let _ = write!(out, "{} {id} ", G::VERTEX);
            t_wi.write(&mut out);
            out.push('\n');
        }
        for e in &self.edges {
            let _ = write!(out, "{} {} {} ", G::EDGE, e.from, e.to);
            e.measured.write(&mut out);
            for r in 0..N {
                for c in r..N {
                    let _ = write!(out, " {}", e.information[(G::ORDER[r], G::ORDER[c])]);
                }
            }
            out.push('\n');
        }
        if !self.fixed.is_empty() {
            out.push_str("FIX");
            for id in &self.fixed {
                let _ = write!(out, " {id}");
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SE3_TEXT: &str = "\
VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1
VERTEX_SE3:QUAT 1 1 0 0 0 0 0.0998334 0.995004
EDGE_SE3:QUAT 0 1 1 0 0 0 0 0.0998334 0.995004 10 0 0 0 0 0 10 0 0 0 0 10 0 0 0 400 1 2 400 0.5 100
";

    fn parse_error(text: &str) -> (usize, String) {
        match parse_g2o(text, "t.g2o") {
            Err(Error::Parse { line, token, .. }) => (line, token),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn reorders_se3_information_rotation_first() {
        let G2o::Se3(g) = parse_g2o(SE3_TEXT, "t").unwrap() else {
            panic!("not SE3")
        };
        let info = g.edges[0].information;
        // g2o's rotation block (400, 1, 2; 400, .5; 100) comes first in ours.
        assert_eq!(info[(0, 0)], 400.0);
        assert_eq!(info[(0, 1)], 1.0);
        assert_eq!(info[(1, 2)], 0.5);
        assert_eq!(info[(2, 2)], 100.0);
        assert_eq!(info[(3, 3)], 10.0);
        assert_eq!(info[(0, 3)], 0.0);
    }

    #[test]
    fn round_trips_through_text() {
        let a = parse_g2o(SE3_TEXT, "t").unwrap();
        let b = parse_g2o(&a.to_g2o_string(), "t").unwrap();
        assert_eq!(a.num_vertices(), b.num_vertices());
        let (G2o::Se3(a), G2o::Se3(b)) = (a, b) else {
            panic!()
        };
        assert_eq!(a.edges[0].information, b.edges[0].information);
        assert!(a.vertices[1].1.minus(&b.vertices[1].1).amax() < 1e-12);
    }

    #[test]
    fn malformed_lines_name_line_and_token() {
        assert_eq!(
            parse_error("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 zero 0\n"),
            (2, "zero".into())
        );
        assert_eq!(parse_error("VERTEX_SE2 0 0 0 nan\n"), (1, "nan".into()));
        assert_eq!(parse_error("VERTEX_SE2 0 0 0\n").0, 1);
        assert_eq!(parse_error("VERTEX_SE2 0 0 0 0 7\n"), (1, "7".into()));
        assert_eq!(
            parse_error("VERTEX_XYZ 0 0 0 0\n"),
            (1, "VERTEX_XYZ".into())
        );
        assert_eq!(parse_error("VERTEX_SE2 -1 0 0 0\n"), (1, "-1".into()));
        // information not positive definite
        assert_eq!(parse_error("EDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1\n").0, 1);
        assert_eq!(parse_error("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 0\n").0, 1);
    }

    #[test]
    fn unknown_vertices_and_mixed_files_are_rejected() {
        let unknown = "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 5 1 0 0 1 0 0 1 0 1\n";
        assert!(matches!(
            parse_g2o(unknown, "t"),
            Err(Error::InvalidFactor { .. })
        ));
        let mixed = "VERTEX_SE2 0 0 0 0\nVERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n";
        assert!(parse_g2o(mixed, "t").is_err());
        let twice = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 0 0 0\n";
        assert!(parse_g2o(twice, "t").is_err());
    }

    #[test]
    fn edges_only_files_compose_initial_values() {
        let text =
            "EDGE_SE2 0 1 1 0 1.5707963267948966 1 0 0 1 0 1\nEDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n";
        let G2o::Se2(g) = parse_g2o(text, "t").unwrap() else {
            panic!()
        };
        let v = g.initial_vertices();
        assert_eq!(v.len(), 3);
        assert!((v[2].1.translation - nalgebra::Vector2::new(1.0, 1.0)).amax() < 1e-12);
        let (graph, keys) = g.build().unwrap();
        assert!(graph.is_fixed(keys[0].1));
        assert!(graph.cost().unwrap() < 1e-20);
    }
}
