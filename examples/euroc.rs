//! Stereo visual odometry on a EuRoC sequence, or without a folder on a freshly simulated
//! `indoor-easy` sequence, with the ATE against the ground truth (body poses, SE3 and Sim3).
//!
//! `cargo run --release --example euroc -- ../shared/data/euroc/V1_01_easy_head/mav0 --output traj.txt`
//! `cargo run --release --example euroc -- --seconds 30 --json`
//!
//! The trajectory file (TUM format) holds the rectified left camera's poses `T_wc`, the world
//! being the first camera frame. `median_frame_ms` times rectification, both ORB extractions,
//! stereo matching and tracking (not image decoding or rendering).

use std::path::PathBuf;

use clap::Parser;
use indicatif::ProgressBar;
use slam::{RunSettings, Sequence};
use slam_dataset::{Euroc, TrajectoryFormat};
use slam_sim::{Scenario, Simulation};

#[derive(Parser, Debug)]
#[command(about = "Stereo visual odometry on a EuRoC sequence (or a simulated one)")]
struct Args {
    /// The `mav0` folder (or its parent); without it, a simulated indoor-easy sequence.
    mav0: Option<PathBuf>,
    /// Write the camera trajectory here (TUM format).
    #[arg(long)]
    output: Option<PathBuf>,
    /// Length of the simulated sequence, seconds.
    #[arg(long, default_value_t = 30.0)]
    seconds: f64,
    /// Seed of the simulated sequence.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object instead of the human summary (and no progress bar).
    #[arg(long)]
    json: bool,
}

fn main() {
    if let Err(e) = run(&Args::parse()) {
        eprintln!("euroc: {e}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let (sequence, name) = match &args.mav0 {
        Some(dir) => (
            Sequence::Euroc(Box::new(Euroc::open(dir)?)),
            dir.display().to_string(),
        ),
        None => {
            let scenario = Scenario::preset("indoor-easy", args.seconds, args.seed)?;
            let name = format!(
                "simulated indoor-easy, {} s, seed {}",
                args.seconds, args.seed
            );
            (
                Sequence::Simulated(Box::new(Simulation::new(&scenario)?)),
                name,
            )
        }
    };
    let bar = match args.json {
        true => ProgressBar::hidden(),
        false => ProgressBar::new(sequence.len() as u64),
    };
    let run = slam::run(name, &sequence, &RunSettings::default(), |_, _| bar.inc(1))?;
    bar.finish_and_clear();
    if let Some(out) = &args.output {
        run.trajectory.write(out, TrajectoryFormat::Tum)?;
    }
    match args.json {
        true => println!("{}", serde_json::to_string(&run.report)?),
        false => println!("{}", run.report),
    }
    Ok(())
}
