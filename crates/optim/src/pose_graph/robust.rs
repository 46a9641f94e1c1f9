//! Loop closures that may be wrong: graduated non-convexity (Yang et al. 2020, "Graduated
//! Non-Convexity for Robust Spatial Perception") with the Geman-McClure kernel on the loop
//! closures. From the odometry start, the kernel's scale starts so wide that every loop closure
//! is in its quadratic part and shrinks stage by stage to its final width, each stage solved
//! from the last; a wrong loop closure's pull fades as its residual leaves the kernel. Odometry
//! edges stay quadratic. At the end the loop closures outside the final kernel are dropped and
//! the rest solved exactly. (Starting from the least-squares solution over all edges, as GNC
//! does, fails on sphere2500 with 10 % wrong loop closures: they have bent it too far.)

use super::odometry::is_odometry;
use super::{ChordalPose, Initialisation};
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
    /// end is at most this); `None`: the root of the χ² quantile at `1 − 10⁻⁴` of an
    /// `N`-dimensional residual, so that a right loop closure is hardly ever dropped.
    pub scale: Option<f64>,
    /// Ratio of successive kernel scales (above 1); the default `√1.4` is GNC's factor 1.4 on
    /// the squared scale.
    pub step: f64,
    /// The solver of each stage and of the final solve.
    pub solver: SolverOptions,
}

impl Default for GraduatedLoops {
    fn default() -> Self {
        Self {
            scale: None,
            step: 1.4f64.sqrt(),
            solver: SolverOptions::pose_graph(),
        }
    }
}

/// What the graduated solve did.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustLoopSummary {
    /// Kernel widths solved (the final solve without the rejected loop closures not counted).
    pub stages: usize,
    /// Loop closures in the input (edges between non-consecutive ids).
    pub loop_closures: usize,
    /// Indices into the input's edges of the loop closures dropped as wrong.
    pub rejected: Vec<usize>,
    /// The final objective `½ Σ rᵀ Ω r` over the kept edges.
    pub final_cost: f64,
}

/// The χ² quantile at `1 − 10⁻⁴` with `n` degrees of freedom, by Wilson and Hilferty's cube-root
/// normal approximation (within 3 % of the exact value from 3 degrees on).
fn chi_square_quantile(n: usize) -> f64 {
    // the standard normal quantile at 1 − 10⁻⁴
    const Z: f64 = 3.719;
    let a = 2.0 / (9.0 * n as f64);
    n as f64 * (1.0 - a + Z * a.sqrt()).powi(3)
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
    /// Solves `graph` with robust loop closures from its odometry start; returns the graph
    /// without the rejected loop closures, at its minimum.
    pub fn solve<G: ChordalPose<N>, const N: usize>(
        &self,
        graph: &PoseGraph<G, N>,
    ) -> Result<(PoseGraph<G, N>, RobustLoopSummary)> {
        let solver = Solver::new(self.solver.clone());
        let is_loop: Vec<bool> = (graph.edges.iter())
            .map(|e| !is_odometry(e.from, e.to))
            .collect();
        let scale = self.scale.unwrap_or_else(|| chi_square_quantile(N).sqrt());
        let solve_with = |graph: &PoseGraph<G, N>, kernel: Option<RobustKernel>| {
            let (mut factors, keys) =
                graph.build_with_kernels(|k| if is_loop[k] { kernel } else { None })?;
            let summary = solver.solve(&mut factors)?;
            Ok::<_, crate::Error>((graph.with_solution(&factors, &keys), summary))
        };
        // The odometry start: no loop closure, right or wrong, has shaped it yet.
        let mut current = graph.initialised(Initialisation::Odometry)?;
        let mut stages = 0;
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

#[cfg(test)]
mod tests {
    use super::chi_square_quantile;

    #[test]
    fn chi_square_quantiles_match_tables() {
        // χ²(1 − 10⁻⁴): 21.108 for 3 degrees of freedom, 27.856 for 6
        assert!((chi_square_quantile(3) / 21.108 - 1.0).abs() < 0.04);
        assert!((chi_square_quantile(6) / 27.856 - 1.0).abs() < 0.03);
    }
}
