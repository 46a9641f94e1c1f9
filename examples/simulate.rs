//! Writes a synthetic EuRoC (stereo) or TUM (RGB-D) dataset with exact ground truth.
//!
//! `cargo run --release --example simulate -- --scenario indoor-easy --seconds 60 --out /tmp/sim`
//! `--outage 15:2:black` (repeatable) breaks the images over an interval; `--list` names the
//! scenarios; `--json` prints one JSON object (with timings) instead of text.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli;
use slam_sim::writer::{Presets, write_scenario};
use slam_sim::{Outage, Scenario};

#[derive(Parser, Debug)]
#[command(
    about = "Write a synthetic EuRoC/TUM dataset (stereo or RGB-D, IMU, GPS) with ground truth"
)]
struct Args {
    /// Scenario name (see --list).
    #[arg(long, default_value = "indoor-easy")]
    scenario: String,
    /// Length of the sequence, seconds.
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Seed of textures, layout, trajectory and noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Break the images over START..START+SECONDS (black by default, or blurred); repeatable.
    #[arg(long, value_name = "START:SECONDS[:black|blur]")]
    outage: Vec<Outage>,
    /// The camera–IMU time offset, s: the image stamped t shows the scene at IMU time
    /// t + S (Kalibr's `timeshift_cam_imu`), the offset `--estimate-time-offset` finds.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    time_offset: f64,
    /// Output directory (EuRoC: DIR/mav0/...; TUM: DIR/rgb, DIR/depth, ...).
    #[arg(long, required_unless_present = "list")]
    out: Option<PathBuf>,
    /// List the scenarios and exit.
    #[arg(long)]
    list: bool,
    /// Print one JSON object instead of the human summary (and no progress bar).
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    cli::main("simulate", |args: Args| {
        if args.list {
            return cli::print(&Presets, args.json);
        }
        let Some(out) = &args.out else { return Ok(()) };
        let bar = cli::progress(0, args.json);
        let scenario = args.outage.iter().fold(
            Scenario::preset(&args.scenario, args.seconds, args.seed)?
                .with_time_offset(args.time_offset),
            |scenario, &outage| scenario.with_outage(outage),
        );
        let report = write_scenario(&scenario, out, &mut |done, all| {
            bar.set_length(all as u64);
            bar.set_position(done as u64);
        })?;
        bar.finish_and_clear();
        cli::print(&report, args.json)
    })
}
