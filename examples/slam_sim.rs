//! Any simulated scenario through the SLAM `System`, GPS included: by default `outdoor-gps`
//! (a drive with stereo images, IMU and GPS, a black-frame vision outage carried by the GPS
//! fallback), or a folder `simulate` wrote. The report adds the outage figures
//! (`gps_outage_rms_m`, `gps_outage_heading_deg`, `resumed_after_frames`) to the ATE.
//!
//! `cargo run --release --example slam_sim -- --seconds 60 --json`
//! `cargo run --release --example slam_sim -- --scenario outdoor-gps --outage 20:10 --json`
//! `cargo run --release --example simulate -- --scenario outdoor-gps --out /tmp/drive`, then
//! `cargo run --release --example slam_sim -- --dataset /tmp/drive/mav0`

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use slam::cli::{self, RunFlags, SimulatedFlags};
use slam::{RunSettings, Sequence};
use slam_dataset::Euroc;

#[derive(Parser, Debug)]
#[command(about = "A simulated scenario (or a folder simulate wrote) through the SLAM System")]
struct Args {
    #[command(flatten)]
    run: RunFlags,
    #[command(flatten)]
    simulated: SimulatedFlags,
    /// A `mav0` folder written by `simulate` (its GPS in `gnss0`) instead of simulating.
    #[arg(long, value_name = "MAV0_DIR")]
    dataset: Option<PathBuf>,
}

fn main() -> ExitCode {
    cli::main("slam_sim", |args: Args| {
        let open = |dir: &_| Ok(Sequence::Euroc(Box::new(Euroc::open(dir)?)));
        let (sequence, name) =
            args.simulated
                .sequence_or_preset(args.dataset.as_deref(), open, "outdoor-gps")?;
        cli::run_sequence(name, &sequence, &RunSettings::default(), &args.run)
    })
}
