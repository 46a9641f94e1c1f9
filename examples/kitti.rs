//! Stereo visual odometry on a KITTI odometry sequence (`image_0`/`image_1` or
//! `image_l`/`image_r`, `calib.txt`, optional `times.txt` and `poses.txt`), with the ATE
//! against `poses.txt` (or `--gt FILE`), SE3 and Sim3 aligned.
//!
//! `cargo run --release --example kitti -- ../shared/data/kitti/stereo_clip_a --json`

use std::path::PathBuf;

use clap::Parser;
use indicatif::ProgressBar;
use slam::{RunSettings, Sequence};
use slam_dataset::{Kitti, Trajectory, TrajectoryFormat};

#[derive(Parser, Debug)]
#[command(about = "Stereo visual odometry on a KITTI odometry sequence")]
struct Args {
    /// The sequence folder.
    dir: PathBuf,
    /// Write the left camera's trajectory here (TUM format).
    #[arg(long)]
    output: Option<PathBuf>,
    /// Ground truth to evaluate against instead of the folder's poses.txt (TUM, EuRoC or
    /// KITTI; KITTI rows take the sequence's stamps).
    #[arg(long)]
    gt: Option<PathBuf>,
    /// Print one JSON object instead of the human summary (and no progress bar).
    #[arg(long)]
    json: bool,
}

fn main() {
    if let Err(e) = run(&Args::parse()) {
        eprintln!("kitti: {e}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let mut kitti = Kitti::open(&args.dir)?;
    if let Some(gt) = &args.gt {
        kitti.ground_truth =
            Some(kitti.stamped(Trajectory::read(gt, TrajectoryFormat::guess(gt)?)?)?);
    }
    let sequence = Sequence::Kitti(Box::new(kitti));
    let bar = match args.json {
        true => ProgressBar::hidden(),
        false => ProgressBar::new(sequence.len() as u64),
    };
    let name = args.dir.display().to_string();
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
