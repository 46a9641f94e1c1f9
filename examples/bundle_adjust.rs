//! Bundle-adjust a BAL problem with Levenberg-Marquardt and the Schur complement.
//!
//! `bundle_adjust [FILE.txt] [--json] [--output OUT.txt] [--write-problem OUT.txt]`; without a
//! file it generates a 50-camera / 20 000-point scene (camera path around a point cloud, 1 px
//! noise, perturbed initial values) in BAL form. Costs are Ceres's: `½ Σ ‖r‖²` in pixels.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli;
use slam_optim::bal::BalProblem;
use slam_optim::reports::solve_bal;
use slam_optim::synthetic::BundleScene;
use slam_optim::{LinearSolver, SolverOptions};

/// Ceres's initial damping `1/radius`.
const BA_INITIAL_LAMBDA: f64 = 1e-4;

#[derive(Parser)]
#[command(about = "Bundle-adjust a BAL problem")]
struct Args {
    /// The BAL file; a generated 50-camera / 20 000-point problem if omitted.
    file: Option<PathBuf>,
    /// Write the optimised problem here (BAL format).
    #[arg(long)]
    output: Option<PathBuf>,
    /// Write the problem as given to the solver (BAL format), e.g. the generated one.
    #[arg(long)]
    write_problem: Option<PathBuf>,
    /// Print one JSON object instead of the human summary.
    #[arg(long)]
    json: bool,
    /// Run on one thread.
    #[arg(long)]
    serial: bool,
    /// Solve the reduced camera system by preconditioned conjugate gradients.
    #[arg(long)]
    iterative: bool,
    /// Maximum number of iterations.
    #[arg(long, default_value_t = 100)]
    max_iterations: usize,
    /// Initial Levenberg-Marquardt damping, relative to the Hessian diagonal; the default is
    /// Ceres's (initial trust region radius 1e4), so both take the same first step.
    #[arg(long, default_value_t = BA_INITIAL_LAMBDA)]
    initial_lambda: f64,
    /// Stop when a step decreases the cost by less than this fraction.
    #[arg(long, default_value_t = SolverOptions::default().function_tolerance)]
    function_tolerance: f64,
}

fn main() -> ExitCode {
    cli::main("bundle_adjust", |args: Args| {
        let (problem, name) = match &args.file {
            Some(path) => (BalProblem::read(path)?, path.display().to_string()),
            None => (
                BundleScene::default().generate().to_bal(),
                "generated 50-camera scene".to_string(),
            ),
        };
        if let Some(path) = &args.write_problem {
            problem.write(path)?;
        }
        let options = SolverOptions {
            parallel: !args.serial,
            max_iterations: args.max_iterations,
            initial_lambda: args.initial_lambda,
            function_tolerance: args.function_tolerance,
            linear_solver: match args.iterative {
                true => LinearSolver::Iterative,
                false => LinearSolver::Auto,
            },
            ..SolverOptions::default()
        };
        let (report, solution) = solve_bal(name, &problem, &options)?;
        if let Some(path) = &args.output {
            solution.write(path)?;
        }
        cli::print(&report, args.json)
    })
}
