//! Optimise a g2o pose graph (SE2 or SE3) with Levenberg-Marquardt.
//!
//! `pose_graph [FILE.g2o] [--output OUT.g2o] [--json] [--serial] [--repeat N]
//! [--init as-given|odometry|chordal]`; without a file
//! it generates a 2500-pose 3D grid graph (about sphere2500's size) and reports the error to
//! ground truth.

use clap::Parser;
use slam_optim::g2o::{G2o, G2oPose, PoseGraph, read_g2o};
use slam_optim::lie::Se3;
use slam_optim::pose_graph::{ChordalPose, Initialisation};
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
    /// Where the optimisation starts: as-given, odometry or chordal.
    #[arg(long, default_value_t = Initialisation::default())]
    init: Initialisation,
}

/// Initialises and optimises one pose graph `repeat` times (at least once) and returns the
/// summary, the solution and the fastest initialisation and solve times.
fn optimise<G, const N: usize>(
    graph: &PoseGraph<G, N>,
    init: Initialisation,
    options: &SolverOptions,
    mut repeat: usize,
) -> slam_optim::Result<(SolverSummary, PoseGraph<G, N>, f64, f64)>
where
    G: ChordalPose<N> + Variable + G2oPose,
{
    let (mut fastest, mut fastest_init) = (f64::INFINITY, f64::INFINITY);
    loop {
        let start = Instant::now();
        let graph = graph.initialised(init)?;
        fastest_init = fastest_init.min(start.elapsed().as_secs_f64());
        let (mut factor_graph, keys) = graph.build()?;
        // The solve alone, as GTSAM's `optimize()` is timed (its graph is built before).
        let start = Instant::now();
        let summary = Solver::new(options.clone()).solve(&mut factor_graph)?;
        fastest = fastest.min(start.elapsed().as_secs_f64());
        if repeat <= 1 {
            let solution = graph.with_solution(&factor_graph, &keys);
            return Ok((summary, solution, fastest_init, fastest));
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
    let optimised = match &input {
        G2o::Se2(g) => optimise(g, args.init, &options, args.repeat)
            .map(|(s, out, i, t)| (s, G2o::Se2(out), i, t)),
        G2o::Se3(g) => optimise(g, args.init, &options, args.repeat)
            .map(|(s, out, i, t)| (s, G2o::Se3(out), i, t)),
    };
    let (summary, output, init_seconds, seconds) = optimised.map_err(|e| e.to_string())?;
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
            "init": args.init.name(),
            "init_seconds": init_seconds,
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
        println!("start: {} ({init_seconds:.4} s)", args.init.name());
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
