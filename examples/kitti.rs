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
use slam_dataset::Kitti;

#[derive(Parser, Debug)]
#[command(about = "Stereo SLAM (tracking and local mapping) on a KITTI odometry sequence")]
struct Args {
    #[command(flatten)]
    run: RunFlags,
    /// The sequence folder.
    dir: PathBuf,
}

fn main() -> ExitCode {
    cli::main("kitti", |args: Args| {
        let sequence = Sequence::Kitti(Box::new(Kitti::open(&args.dir)?));
        let name = args.dir.display().to_string();
        cli::run_sequence(name, &sequence, &RunSettings::default(), &args.run)
    })
}
