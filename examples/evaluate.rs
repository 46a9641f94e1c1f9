//! Trajectory evaluation like evo: ATE (APE of the translation after alignment) and RPE.
//!
//! ```text
//! cargo run --release --example evaluate -- EST GT [--est-format F] [--gt-format F]
//!     [--align se3|sim3|none] [--max-diff S] [--plot OUT.png] [--json]
//!     [--offset S] [--align-first N] [--delta D] [--delta-unit frames|m] [--all-pairs]
//! ```
//!
//! Formats are `tum`, `euroc` (csv with ns stamps, as EuRoC's ground truth) and `kitti`
//! (3x4 matrices, paired by index), guessed from the first row when not given. The numbers
//! are evo's (`evo_ape tum GT EST -a [-s]`, `evo_rpe ... --delta 1 --delta_unit f`).
//! `--json` prints `{"pairs","ape":{"rmse","mean","median","std","min","max"},"rpe":{…},
//! "scale"}` plus the rotation errors and `"timing_ms"` (reading and evaluating, separately).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli;
use slam_dataset::TrajectoryFormat;
use slam_eval::{Alignment, DeltaUnit, EvalSettings, RpeSettings, evaluate_files};

#[derive(Parser)]
#[command(
    about = "ATE / RPE of an estimated trajectory against ground truth, as evo computes them"
)]
struct Args {
    /// The estimated trajectory.
    est: PathBuf,
    /// The ground truth.
    gt: PathBuf,
    /// Format of EST: tum, euroc or kitti (default: guessed).
    #[arg(long)]
    est_format: Option<TrajectoryFormat>,
    /// Format of GT: tum, euroc or kitti (default: guessed).
    #[arg(long)]
    gt_format: Option<TrajectoryFormat>,
    /// Alignment of the estimate: se3, sim3 or none.
    #[arg(long, default_value = "se3")]
    align: Alignment,
    /// Largest stamp difference of an associated pair, seconds.
    #[arg(long, default_value_t = 0.01)]
    max_diff: f64,
    /// Time offset added to the estimate's stamps, seconds.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    offset: f64,
    /// Align on the first N associated poses only.
    #[arg(long)]
    align_first: Option<usize>,
    /// Write the top view and the error over time here (.svg for SVG, PNG otherwise).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// RPE delta.
    #[arg(long, default_value_t = 1.0)]
    delta: f64,
    /// RPE delta unit: frames or m.
    #[arg(long, default_value = "frames")]
    delta_unit: DeltaUnit,
    /// RPE over all pairs at the delta instead of consecutive ones.
    #[arg(long)]
    all_pairs: bool,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    cli::main("evaluate", |args: Args| {
        let settings = EvalSettings {
            max_diff: args.max_diff,
            offset: args.offset,
            align: args.align,
            align_first: args.align_first,
            rpe: RpeSettings {
                delta: args.delta,
                unit: args.delta_unit,
                all_pairs: args.all_pairs,
                ..RpeSettings::default()
            },
        };
        let estimate = (args.est.as_path(), args.est_format);
        let reference = (args.gt.as_path(), args.gt_format);
        let report = evaluate_files(estimate, reference, &settings)?;
        if let Some(path) = &args.plot {
            slam_eval::plot::write_plot(&report.evaluation, path)?;
        }
        cli::print(&report, args.json)?;
        if let (Some(path), false) = (&args.plot, args.json) {
            println!("plot: {}", path.display());
        }
        Ok(())
    })
}
