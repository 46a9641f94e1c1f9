//! Optimise a g2o pose graph (SE2 or SE3) with Levenberg-Marquardt.
//!
//! `pose_graph [FILE.g2o] [--output OUT.g2o] [--json] [--serial] [--repeat N]`; without a file
//! it generates a 2500-pose 3D grid graph (about sphere2500's size) and reports the error to
//! ground truth.

use clap::Parser;
use slam_optim::g2o::{G2o, G2oPose, PoseGraph, read_g2o};
use slam_optim::lie::{LieGroup, Se3};
use slam_optim::synthetic::GridPoseGraph;
use slam_optim::{Solver, SolverOptions, SolverSummary, Variable};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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
}

/// Optimises one pose graph `repeat` times (at least once) and returns the summary, the
/// solution and the fastest solve time.
fn optimise<G, const N: usize>(
    graph: &PoseGraph<G, N>,
    options: &SolverOptions,
    mut repeat: usize,
) -> slam_optim::Result<(SolverSummary, PoseGraph<G, N>, f64)>
where
    G: LieGroup<N> + Variable + G2oPose,
{
    let mut fastest = f64::INFINITY;
    loop {
        let (mut factor_graph, keys) = graph.build()?;
        // The solve alone, as GTSAM's `optimize()` is timed (its graph is built before).
        let start = Instant::now();
        let summary = Solver::new(options.clone()).solve(&mut factor_graph)?;
        fastest = fastest.min(start.elapsed().as_secs_f64());
        if repeat <= 1 {
            return Ok((summary, graph.with_solution(&factor_graph, &keys), fastest));
        }
        repeat -= 1;
    }
}

fn run(args: &Args) -> Result<(), String> {
    let options = SolverOptions {
        parallel: !args.serial,
        max_iterations: args.max_iterations,
        initial_lambda: args.initial_lambda,
        function_tolerance: args.function_tolerance,
        ..SolverOptions::pose_graph()
    };
    let (input, truth, name) = match &args.file {
        Some(path) => (
            read_g2o(path).map_err(|e| e.to_string())?,
            None,
            path.display().to_string(),
        ),
        None => {
            let (graph, truth) = GridPoseGraph::default().generate();
            (
                G2o::Se3(graph),
                Some(truth),
                "generated 3D grid".to_string(),
            )
        }
    };
    let (summary, output, seconds) = match &input {
        G2o::Se2(g) => {
            let (s, out, t) = optimise(g, &options, args.repeat).map_err(|e| e.to_string())?;
            (s, G2o::Se2(out), t)
        }
        G2o::Se3(g) => {
            let (s, out, t) = optimise(g, &options, args.repeat).map_err(|e| e.to_string())?;
            (s, G2o::Se3(out), t)
        }
    };
    // Translation RMSE against ground truth, for the generated graph (first pose is fixed at
    // its true value, so no alignment is needed).
    let rmse = match (&truth, &output) {
        (Some(truth), G2o::Se3(out)) => {
            let sum: f64 = out
                .vertices
                .iter()
                .map(|(id, p): &(usize, Se3)| {
                    (p.translation - truth[*id].translation).norm_squared()
                })
                .sum();
            Some((sum / truth.len() as f64).sqrt())
        }
        _ => None,
    };
    if let Some(path) = &args.output {
        output.write(path).map_err(|e| e.to_string())?;
    }
    if args.json {
        let mut json = serde_json::json!({
            "vertices": input.num_vertices(),
            "edges": input.num_edges(),
            "initial_cost": summary.initial_cost,
            "final_cost": summary.final_cost,
            "iterations": summary.iterations.len(),
            "solve_seconds": seconds,
        });
        if let Some(r) = rmse {
            json["translation_rmse"] = r.into();
        }
        println!("{json}");
    } else {
        println!(
            "{name}: {} vertices, {} edges",
            input.num_vertices(),
            input.num_edges()
        );
        println!("{summary}");
        if let Some(r) = rmse {
            println!("translation RMSE to ground truth: {r:.4} m");
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pose_graph: {e}");
            ExitCode::FAILURE
        }
    }
}
