//! Stereo SLAM (tracking and local mapping) on a EuRoC sequence, or without a folder on a freshly simulated
//! `indoor-easy` sequence, with the ATE against the ground truth (body poses, SE3 and Sim3).
//!
//! `cargo run --release --example euroc -- ../shared/data/euroc/V1_01_easy_head/mav0 --output traj.txt`
//! `cargo run --release --example euroc -- --seconds 30 --json`
//! `cargo run --release --example euroc -- ../shared/data/euroc/V1_01_easy_head/mav0 --gt
//! ../shared/data/euroc/V1_01_easy_head/V101_GT_leftcam.txt --json` (a ground truth of the left
//! camera's poses; its frame is told by the accelerometer, or `--gt-frame camera`)
//!
//! The trajectory file (TUM format) holds the rectified left camera's poses `T_wc`, the world
//! being the first camera frame. `median_frame_ms` times rectification, both ORB extractions,
//! stereo matching and tracking (not image decoding or rendering).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli::{self, RunFlags, SimulatedFlags};
use slam::{RunSettings, Sequence};
use slam_dataset::Euroc;

#[derive(Parser, Debug)]
#[command(
    about = "Stereo SLAM (tracking and local mapping) on a EuRoC sequence (or a simulated one)"
)]
struct Args {
    #[command(flatten)]
    run: RunFlags,
    #[command(flatten)]
    simulated: SimulatedFlags,
    /// The `mav0` folder (or its parent); without it, a simulated indoor-easy sequence.
    mav0: Option<PathBuf>,
}

fn main() -> ExitCode {
    cli::main("euroc", |args: Args| {
        let open = |dir: &_| Ok(Sequence::Euroc(Box::new(Euroc::open(dir)?)));
        let (sequence, name) =
            args.simulated
                .sequence_or_preset(args.mav0.as_deref(), open, "indoor-easy")?;
        cli::run_sequence(name, &sequence, &RunSettings::default(), &args.run)
    })
}
