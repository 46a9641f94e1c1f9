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

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use serde_json::json;
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_eval::{Alignment, DeltaUnit, EvalSettings, RpeSettings, evaluate};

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
    /// RPE delta.
    #[arg(long, default_value_t = 1.0)]
    delta: f64,
    /// RPE delta unit: frames or m.
    #[arg(long, default_value = "frames", value_parser = parse_unit)]
    delta_unit: DeltaUnit,
    /// RPE over all pairs at the delta instead of consecutive ones.
    #[arg(long)]
    all_pairs: bool,
    /// Write the top view and the error over time here (.svg for SVG, PNG otherwise).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

fn parse_unit(s: &str) -> Result<DeltaUnit, String> {
    match s {
        "frames" | "f" => Ok(DeltaUnit::Frames),
        "m" | "metres" | "meters" => Ok(DeltaUnit::Metres),
        other => Err(format!("unknown delta unit {other:?} (frames, m)")),
    }
}

fn read(path: &Path, format: Option<TrajectoryFormat>) -> Result<Trajectory, slam_dataset::Error> {
    let format = match format {
        Some(f) => f,
        None => TrajectoryFormat::guess(path)?,
    };
    Trajectory::read(path, format)
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let start = Instant::now();
    let est = read(&args.est, args.est_format)?;
    let gt = read(&args.gt, args.gt_format)?;
    let read_ms = start.elapsed().as_secs_f64() * 1e3;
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
    let start = Instant::now();
    let ev = evaluate(&gt, &est, &settings)?;
    let eval_ms = start.elapsed().as_secs_f64() * 1e3;
    if let Some(path) = &args.plot {
        slam_eval::plot::write_plot(&ev, path)?;
    }
    if args.json {
        let doc = json!({
            "pairs": ev.pairs,
            "ape": ev.ape,
            "rpe": ev.rpe.translation,
            "scale": ev.scale(),
            "ape_rotation_deg": ev.ape_rotation_deg,
            "rpe_rotation_deg": ev.rpe.rotation_deg,
            "rpe_pairs": ev.rpe.pairs,
            "estimate_poses": est.len(),
            "reference_poses": gt.len(),
            "timing_ms": { "read": read_ms, "evaluate": eval_ms },
        });
        println!("{doc}");
    } else {
        let s = &ev.ape;
        println!(
            "{} of {} estimated poses associated with {} reference poses (max diff {} s, offset {} s)",
            ev.pairs,
            est.len(),
            gt.len(),
            args.max_diff,
            args.offset
        );
        println!("alignment {:?}: scale {:.6}", args.align, ev.scale());
        println!(
            "APE [m]      rmse {:.6}  mean {:.6}  median {:.6}  std {:.6}  min {:.6}  max {:.6}",
            s.rmse, s.mean, s.median, s.std, s.min, s.max
        );
        let r = &ev.rpe.translation;
        println!(
            "RPE [m]      rmse {:.6}  mean {:.6}  median {:.6}  std {:.6}  min {:.6}  max {:.6}  ({} pairs)",
            r.rmse, r.mean, r.median, r.std, r.min, r.max, ev.rpe.pairs
        );
        let d = &ev.rpe.rotation_deg;
        println!(
            "RPE [deg]    rmse {:.6}  mean {:.6}  median {:.6}  max {:.6}",
            d.rmse, d.mean, d.median, d.max
        );
        println!("read {read_ms:.2} ms, evaluation {eval_ms:.2} ms");
        if let Some(path) = &args.plot {
            println!("plot: {}", path.display());
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
