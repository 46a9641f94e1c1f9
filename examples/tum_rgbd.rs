//! RGB-D visual odometry on a TUM RGB-D sequence, or without a folder on a freshly simulated
//! `rgbd-easy` sequence, with the ATE against the ground truth (camera poses, SE3 and Sim3).
//!
//! `cargo run --release --example tum_rgbd -- rgbd_dataset_freiburg1_xyz --output traj.txt`
//! `cargo run --release --example tum_rgbd -- --seconds 30 --json`
//!
//! TUM folders carry no calibration: `--intrinsics fx,fy,cx,cy` and `--distortion k1,k2,p1,p2,k3`
//! (default: the ROS Kinect model 525, 525, 319.5, 239.5 without distortion, which the simulator
//! uses too); `--bf` is ORB-SLAM2's virtual `fx · baseline` (40 for the Kinect). Depth PNGs are
//! in 1/5000 m. The trajectory file (TUM format) holds the camera poses `T_wc`.

use std::path::PathBuf;

use clap::Parser;
use indicatif::ProgressBar;
use slam::{RunSettings, Sequence};
use slam_camera::Camera;
use slam_dataset::{TrajectoryFormat, TumRgbd};
use slam_sim::{Scenario, Simulation};

#[derive(Parser, Debug)]
#[command(about = "RGB-D visual odometry on a TUM RGB-D sequence (or a simulated one)")]
struct Args {
    /// The sequence folder (rgb.txt, depth.txt, ...); without it, a simulated rgbd-easy one.
    dir: Option<PathBuf>,
    /// Pinhole of a real sequence: fx,fy,cx,cy.
    #[arg(long, value_delimiter = ',', default_values_t = [525.0, 525.0, 319.5, 239.5])]
    intrinsics: Vec<f64>,
    /// Radial-tangential distortion of a real sequence: k1,k2,p1,p2[,k3].
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.0, 0.0, 0.0])]
    distortion: Vec<f64>,
    /// Virtual fx · baseline, pixel·metres.
    #[arg(long, default_value_t = 40.0)]
    bf: f64,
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
        eprintln!("tum_rgbd: {e}");
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let (sequence, name) = match &args.dir {
        Some(dir) => (
            Sequence::tum(TumRgbd::open(dir)?),
            dir.display().to_string(),
        ),
        None => {
            let scenario = Scenario::preset("rgbd-easy", args.seconds, args.seed)?;
            let name = format!(
                "simulated rgbd-easy, {} s, seed {}",
                args.seconds, args.seed
            );
            (
                Sequence::Simulated(Box::new(Simulation::new(&scenario)?)),
                name,
            )
        }
    };
    let camera = Camera::from_kalibr(
        "pinhole",
        &args.intrinsics,
        "radial-tangential",
        &args.distortion,
    )?;
    let settings = RunSettings {
        rgbd: Some((camera, args.bf)),
        ..RunSettings::default()
    };
    let bar = match args.json {
        true => ProgressBar::hidden(),
        false => ProgressBar::new(sequence.len() as u64),
    };
    let run = slam::run(name, &sequence, &settings, |_, _| bar.inc(1))?;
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
