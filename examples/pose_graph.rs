//! Optimise a g2o pose graph (SE2 or SE3) with Levenberg-Marquardt.
//!
//! `pose_graph [FILE.g2o] [--output OUT.g2o] [--json] [--serial] [--repeat N]
//! [--init as-given|odometry|chordal]`; without a file
//! it generates a 2500-pose 3D grid graph (about sphere2500's size) and reports the error to
//! ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli;
use slam_optim::SolverOptions;
use slam_optim::g2o::{G2o, read_g2o};
use slam_optim::pose_graph::Initialisation;
use slam_optim::reports::solve_pose_graph;
use slam_optim::synthetic::GridPoseGraph;

#[derive(Parser)]
#[command(about = "Optimise a g2o pose graph")]
struct Args {
    /// The g2o file; a generated 3D grid graph if omitted.
    file: Option<PathBuf>,
    /// Write the optimised graph here.
    #[arg(long)]
    output: Option<PathBuf>,
    /// Print one JSON object instead of the human summary.
    #[arg(long)]
    json: bool,
    /// Evaluate factors on one thread.
    #[arg(long)]
    serial: bool,
    /// Maximum number of iterations.
    #[arg(long, default_value_t = 100)]
    max_iterations: usize,
    /// Initial Levenberg-Marquardt damping, relative to the Hessian diagonal.
    #[arg(long, default_value_t = SolverOptions::pose_graph().initial_lambda)]
    initial_lambda: f64,
    /// Stop when a step decreases the cost by less than this fraction.
    #[arg(long, default_value_t = SolverOptions::pose_graph().function_tolerance)]
    function_tolerance: f64,
    /// Solve this many times from the initial values and report the fastest solve (a shared
    /// machine's noise only ever adds time).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Where the optimisation starts: as-given, odometry or chordal.
    #[arg(long, default_value_t = Initialisation::default())]
    init: Initialisation,
}

fn main() -> ExitCode {
    cli::main("pose_graph", |args: Args| {
        let options = SolverOptions {
            parallel: !args.serial,
            max_iterations: args.max_iterations,
            initial_lambda: args.initial_lambda,
            function_tolerance: args.function_tolerance,
            ..SolverOptions::pose_graph()
        };
        let (input, truth, name) = match &args.file {
            Some(path) => (read_g2o(path)?, None, path.display().to_string()),
            None => {
                let (graph, truth) = GridPoseGraph::default().generate();
                (G2o::Se3(graph), Some(truth), "generated 3D grid".into())
            }
        };
        let (mut report, output) =
            solve_pose_graph(name, &input, args.init, &options, args.repeat)?;
        // The generated graph's first pose is fixed at its true value: no alignment needed.
        if let (Some(truth), G2o::Se3(solved)) = (&truth, &output) {
            report.translation_rmse = Some(solved.translation_rmse(truth));
        }
        if let Some(path) = &args.output {
            output.write(path)?;
        }
        cli::print(&report, args.json)
    })
}
