//! Loop closures that may be wrong: graduated non-convexity (Yang et al. 2020, "Graduated
//! Non-Convexity for Robust Spatial Perception") with the Geman-McClure kernel on the loop
//! closures. The kernel's scale starts so wide that the problem is the plain least squares one
//! and shrinks stage by stage to its final width, each stage solved from the last; a wrong loop
//! closure's pull fades as its residual leaves the kernel. Odometry edges stay quadratic. At the
//! end the loop closures outside the final kernel are dropped and the rest solved exactly.

use super::ChordalPose;
use super::odometry::is_odometry;
use crate::error::Result;
use crate::g2o::{Edge, PoseGraph};
use crate::lie::LieGroup;
use crate::robust::RobustKernel;
use crate::solver::{Solver, SolverOptions};
use std::collections::HashMap;

/// The schedule of the graduated solve.
#[derive(Debug, Clone)]
pub struct GraduatedLoops {
    /// The final kernel scale in whitened residual units (`‖r‖` of a loop closure kept at the
    /// end is at most this); `None`: `√(N + 3√(2N))`, the mean plus three standard deviations of
    /// the χ² of an `N`-dimensional residual.
    pub scale: Option<f64>,
    /// Ratio of successive kernel scales (above 1).
    pub step: f64,
    /// The solver of each stage and of the final solve.
    pub solver: SolverOptions,
}

impl Default for GraduatedLoops {
    fn default() -> Self {
        Self {
            scale: None,
            step: 2.0,
            solver: SolverOptions::pose_graph(),
        }
    }
}

/// What the graduated solve did.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustLoopSummary {
    /// Kernel widths solved, the plain least-squares start included.
    pub stages: usize,
    /// Loop closures in the input (edges between non-consecutive ids).
    pub loop_closures: usize,
    /// Indices into the input's edges of the loop closures dropped as wrong.
    pub rejected: Vec<usize>,
    /// The final objective `½ Σ rᵀ Ω r` over the kept edges.
    pub final_cost: f64,
}

/// `‖r‖²_Ω` of each edge at the graph's vertices.
fn squared_errors<G: LieGroup<N>, const N: usize>(graph: &PoseGraph<G, N>) -> Vec<f64> {
    let t_w: HashMap<usize, &G> = graph.vertices.iter().map(|(id, t)| (*id, t)).collect();
    graph
        .edges
        .iter()
        .map(|e: &Edge<G, N>| match (t_w.get(&e.from), t_w.get(&e.to)) {
            (Some(t_wi), Some(t_wj)) => {
                let r = e.measured.inverse().compose(&t_wi.between(t_wj)).log();
                r.dot(&(e.information * r))
            }
            _ => 0.0,
        })
        .collect()
}

impl GraduatedLoops {
    /// Solves `graph` from its vertices with robust loop closures; returns the graph without the
    /// rejected loop closures, at its minimum.
    pub fn solve<G: ChordalPose<N>, const N: usize>(
        &self,
        graph: &PoseGraph<G, N>,
    ) -> Result<(PoseGraph<G, N>, RobustLoopSummary)> {
        let solver = Solver::new(self.solver.clone());
        let is_loop: Vec<bool> = (graph.edges.iter())
            .map(|e| !is_odometry(e.from, e.to))
            .collect();
        let scale = self
            .scale
            .unwrap_or_else(|| (N as f64 + 3.0 * (2.0 * N as f64).sqrt()).sqrt());
        let solve_with = |graph: &PoseGraph<G, N>, kernel: Option<RobustKernel>| {
            let (mut factors, keys) =
                graph.build_with_kernels(|k| if is_loop[k] { kernel } else { None })?;
            let summary = solver.solve(&mut factors)?;
            Ok::<_, crate::Error>((graph.with_solution(&factors, &keys), summary))
        };
        let (mut current, _) = solve_with(graph, None)?;
        let mut stages = 1;
        // Wide enough that every loop closure sits in the kernel's quadratic part (GNC's μ₀).
        let widest = (squared_errors(&current).iter().zip(&is_loop))
            .filter(|(_, l)| **l)
            .map(|(s, _)| (2.0 * s).sqrt())
            .fold(0.0, f64::max);
        let mut width = widest / self.step.max(1.0 + 1e-3);
        loop {
            let last = width <= scale;
            let kernel = RobustKernel::GemanMcClure(width.max(scale));
            current = solve_with(&current, Some(kernel))?.0;
            stages += 1;
            if last {
                break;
            }
            width /= self.step;
        }
        let errors = squared_errors(&current);
        let rejected: Vec<usize> = (0..graph.edges.len())
            .filter(|&k| is_loop[k] && errors[k] > scale * scale)
            .collect();
        let kept = PoseGraph {
            vertices: current.vertices,
            edges: (graph.edges.iter().enumerate())
                .filter(|(k, _)| rejected.binary_search(k).is_err())
                .map(|(_, e)| e.clone())
                .collect(),
            fixed: graph.fixed.clone(),
        };
        let (solution, summary) = solve_with(&kept, None)?;
        Ok((
            solution,
            RobustLoopSummary {
                stages,
                loop_closures: is_loop.iter().filter(|l| **l).count(),
                rejected,
                final_cost: summary.final_cost,
            },
        ))
    }
}
