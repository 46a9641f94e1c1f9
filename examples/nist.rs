//! The NIST StRD nonlinear regression suite on slam-optim's Levenberg-Marquardt solver.
//!
//! ```text
//! cargo run --release --example nist -- DIR [--json]
//! ```
//!
//! DIR holds the 27 `.dat` files (`../shared/data/nist`). Every problem is fitted from both of
//! its start points; per run the table shows the log relative error (LRE, the number of digits
//! agreeing with the certified value) of the worst parameter and of the residual sum of
//! squares, the iterations and why the solver stopped, then lists the runs below LRE 4.
//! `--json` prints `{"runs":[{"problem","start","lre","iterations"}]}` instead.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli;
use slam_optim::nist;

#[derive(Parser)]
#[command(about = "NIST StRD nonlinear regression suite: LRE of every problem from both starts")]
struct Args {
    /// Directory of the NIST `.dat` files.
    dir: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Override the suite's iteration limit (accepted and rejected steps).
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Override the suite's relative cost-decrease tolerance.
    #[arg(long)]
    function_tolerance: Option<f64>,
}

fn main() -> ExitCode {
    cli::main("nist", |args: Args| {
        let problems = nist::read_dir(&args.dir)?;
        if problems.is_empty() {
            return Err(format!("{}: no .dat files", args.dir.display()).into());
        }
        let mut options = nist::solver_options();
        options.max_iterations = args.max_iterations.unwrap_or(options.max_iterations);
        options.function_tolerance = args
            .function_tolerance
            .unwrap_or(options.function_tolerance);
        cli::print(&nist::run_suite(&problems, &options), args.json)
    })
}
