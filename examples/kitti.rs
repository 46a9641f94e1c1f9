//! Stereo SLAM (tracking and local mapping) on a KITTI odometry sequence (`image_0`/`image_1` or
//! `image_l`/`image_r`, `calib.txt`, optional `times.txt` and `poses.txt`), with the ATE
//! against `poses.txt` (or `--gt FILE`), SE3 and Sim3 aligned.
//!
//! `cargo run --release --example kitti -- ../shared/data/kitti/stereo_clip_a --json`

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli::{self, RunFlags};
use slam::{RunSettings, Sequence};
use slam_dataset::{Kitti, Trajectory, TrajectoryFormat};

#[derive(Parser, Debug)]
#[command(about = "Stereo SLAM (tracking and local mapping) on a KITTI odometry sequence")]
struct Args {
    /// Ground truth to evaluate against instead of the folder's poses.txt (TUM, EuRoC or
    /// KITTI; KITTI rows take the sequence's stamps).
    #[arg(long)]
    gt: Option<PathBuf>,
    #[command(flatten)]
    run: RunFlags,
    /// The sequence folder.
    dir: PathBuf,
}

fn main() -> ExitCode {
    cli::main("kitti", |args: Args| {
        let mut kitti = Kitti::open(&args.dir)?;
        if let Some(gt) = &args.gt {
            let truth = Trajectory::read(gt, TrajectoryFormat::guess(gt)?)?;
            kitti.ground_truth = Some(kitti.stamped(truth)?);
        }
        let sequence = Sequence::Kitti(Box::new(kitti));
        let name = args.dir.display().to_string();
        cli::run_sequence(name, &sequence, &RunSettings::default(), &args.run)
    })
}
