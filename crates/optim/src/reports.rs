//! Whole solves of the two file formats, BAL bundle adjustment and g2o pose graphs, with the
//! figures a program reports about them: the problem's size, the solver's summary, the solve
//! time. With the `serde` feature the reports serialize to the keys the workspace's
//! `bundle_adjust` and `pose_graph` examples print with `--json`.

use std::fmt;
use std::time::Instant;

use crate::bal::BalProblem;
use crate::error::Result;
use crate::g2o::{G2o, PoseGraph};
use crate::lie::Se3;
use crate::pose_graph::{ChordalPose, Initialisation};
use crate::solver::{Solver, SolverOptions, SolverSummary};

/// One bundle adjustment of a BAL problem.
#[derive(Debug, Clone)]
pub struct BalReport {
    /// What was solved (a file, or a generated scene).
    pub name: String,
    /// Cameras of the problem.
    pub cameras: usize,
    /// Points of the problem.
    pub points: usize,
    /// Observations of the problem.
    pub observations: usize,
    /// The solver's account of the solve.
    pub summary: SolverSummary,
    /// Building the factor graph and solving it, seconds.
    pub solve_seconds: f64,
}

/// Bundle-adjusts `problem` with `options`: the report and the problem at the solution.
pub fn solve_bal(
    name: String,
    problem: &BalProblem,
    options: &SolverOptions,
) -> Result<(BalReport, BalProblem)> {
    let start = Instant::now();
    let (mut graph, keys) = problem.build()?;
    let summary = Solver::new(options.clone()).solve(&mut graph)?;
    let solve_seconds = start.elapsed().as_secs_f64();
    let report = BalReport {
        name,
        cameras: problem.cameras.len(),
        points: problem.points.len(),
        observations: problem.observations.len(),
        summary,
        solve_seconds,
    };
    Ok((report, problem.with_solution(&graph, &keys)))
}

impl fmt::Display for BalReport {
    /// The problem's size on one line, then the solver's iterations and outcome.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {} cameras, {} points, {} observations",
            self.name, self.cameras, self.points, self.observations
        )?;
        write!(f, "{}", self.summary)
    }
}

/// One optimisation of a g2o pose graph.
#[derive(Debug, Clone)]
pub struct PoseGraphReport {
    /// What was solved (a file, or a generated graph).
    pub name: String,
    /// Vertices of the graph.
    pub vertices: usize,
    /// Edges of the graph.
    pub edges: usize,
    /// Where the optimisation started.
    pub init: Initialisation,
    /// The fastest initialisation, seconds.
    pub init_seconds: f64,
    /// The solver's account of the (last) solve.
    pub summary: SolverSummary,
    /// The fastest solve, seconds (the solve alone, as GTSAM's `optimize()` is timed).
    pub solve_seconds: f64,
    /// Translation RMSE to the ground truth, metres, when there is one.
    pub translation_rmse: Option<f64>,
}

/// Initialises `graph` by `init` and optimises it, `repeat` times (at least once): the report
/// with the fastest initialisation and solve (a shared machine's noise only ever adds time)
/// and the graph at the solution. `translation_rmse` stays `None`;
/// [`PoseGraph::translation_rmse`] gives it.
pub fn solve_pose_graph(
    name: String,
    graph: &G2o,
    init: Initialisation,
    options: &SolverOptions,
    repeat: usize,
) -> Result<(PoseGraphReport, G2o)> {
    let (solve, solution) = match graph {
        G2o::Se2(g) => {
            let (solve, out) = fastest_solve(g, init, options, repeat)?;
            (solve, G2o::Se2(out))
        }
        G2o::Se3(g) => {
            let (solve, out) = fastest_solve(g, init, options, repeat)?;
            (solve, G2o::Se3(out))
        }
    };
    let report = PoseGraphReport {
        name,
        vertices: graph.num_vertices(),
        edges: graph.num_edges(),
        init,
        init_seconds: solve.init_seconds,
        summary: solve.summary,
        solve_seconds: solve.solve_seconds,
        translation_rmse: None,
    };
    Ok((report, solution))
}

/// The last of repeated solves, with the fastest initialisation and solve times.
struct Solve {
    summary: SolverSummary,
    init_seconds: f64,
    solve_seconds: f64,
}

/// The last of `repeat` initialisations and solves and its solution, with the fastest times.
fn fastest_solve<G: ChordalPose<N>, const N: usize>(
    graph: &PoseGraph<G, N>,
    init: Initialisation,
    options: &SolverOptions,
    repeat: usize,
) -> Result<(Solve, PoseGraph<G, N>)> {
    let once = || -> Result<(Solve, PoseGraph<G, N>)> {
        let start = Instant::now();
        let graph = graph.initialised(init)?;
        let init_seconds = start.elapsed().as_secs_f64();
        let (mut factor_graph, keys) = graph.build()?;
        // The solve alone, as GTSAM's `optimize()` is timed (its graph is built before).
        let start = Instant::now();
        let summary = Solver::new(options.clone()).solve(&mut factor_graph)?;
        let solve_seconds = start.elapsed().as_secs_f64();
        let solve = Solve {
            summary,
            init_seconds,
            solve_seconds,
        };
        Ok((solve, graph.with_solution(&factor_graph, &keys)))
    };
    let (mut last, mut solution) = once()?;
    let (mut init_seconds, mut solve_seconds) = (last.init_seconds, last.solve_seconds);
    for _ in 1..repeat {
        (last, solution) = once()?;
        init_seconds = init_seconds.min(last.init_seconds);
        solve_seconds = solve_seconds.min(last.solve_seconds);
    }
    let fastest = Solve {
        init_seconds,
        solve_seconds,
        ..last
    };
    Ok((fastest, solution))
}

impl PoseGraph<Se3, 6> {
    /// The RMSE of the vertices' translations against `truth` (indexed by vertex id), in the
    /// graph's own frame: no alignment, for a graph whose fixed pose is at its true value.
    /// Vertices without a true pose are left out.
    pub fn translation_rmse(&self, truth: &[Se3]) -> f64 {
        let squared: Vec<f64> = self
            .vertices
            .iter()
            .filter_map(|(id, t_wi)| {
                Some((t_wi.translation - truth.get(*id)?.translation).norm_squared())
            })
            .collect();
        (squared.iter().sum::<f64>() / squared.len() as f64).sqrt()
    }
}

impl fmt::Display for PoseGraphReport {
    /// The graph's size on one line, the start, the solver's iterations and outcome, and the
    /// error to the ground truth when there is one.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (name, vertices, edges) = (&self.name, self.vertices, self.edges);
        writeln!(f, "{name}: {vertices} vertices, {edges} edges")?;
        let (init, init_seconds) = (self.init.name(), self.init_seconds);
        writeln!(f, "start: {init} ({init_seconds:.4} s)")?;
        write!(f, "{}", self.summary)?;
        if let Some(rmse) = self.translation_rmse {
            write!(f, "\ntranslation RMSE to ground truth: {rmse:.4} m")?;
        }
        Ok(())
    }
}

#[cfg(feature = "serde")]
mod serialize {
    use serde::ser::{Serialize, SerializeStruct, Serializer};

    use super::{BalReport, PoseGraphReport};

    impl Serialize for BalReport {
        /// The size, the costs, the iteration and accepted-step counts, the termination and
        /// the solve time (the name and the iterations' details are left to `Display`).
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let mut s = serializer.serialize_struct("BalReport", 9)?;
            s.serialize_field("cameras", &self.cameras)?;
            s.serialize_field("points", &self.points)?;
            s.serialize_field("observations", &self.observations)?;
            s.serialize_field("initial_cost", &self.summary.initial_cost)?;
            s.serialize_field("final_cost", &self.summary.final_cost)?;
            s.serialize_field("iterations", &self.summary.iterations.len())?;
            s.serialize_field("accepted_steps", &self.summary.accepted_steps())?;
            s.serialize_field("termination", &format!("{:?}", self.summary.termination))?;
            s.serialize_field("solve_seconds", &self.solve_seconds)?;
            s.end()
        }
    }

    impl Serialize for PoseGraphReport {
        /// The size, the costs, the iteration count, the solve time, the start and its time
        /// and, when known, the translation RMSE (absent otherwise).
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let mut s = serializer.serialize_struct("PoseGraphReport", 9)?;
            s.serialize_field("vertices", &self.vertices)?;
            s.serialize_field("edges", &self.edges)?;
            s.serialize_field("initial_cost", &self.summary.initial_cost)?;
            s.serialize_field("final_cost", &self.summary.final_cost)?;
            s.serialize_field("iterations", &self.summary.iterations.len())?;
            s.serialize_field("solve_seconds", &self.solve_seconds)?;
            s.serialize_field("init", self.init.name())?;
            s.serialize_field("init_seconds", &self.init_seconds)?;
            match self.translation_rmse {
                Some(rmse) => s.serialize_field("translation_rmse", &rmse)?,
                None => s.skip_field("translation_rmse")?,
            }
            s.end()
        }
    }
}
