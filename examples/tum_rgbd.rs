//! RGB-D visual odometry (slam-vio) on a TUM RGB-D sequence, or without a folder on a freshly
//! simulated `rgbd-easy` sequence (slam-sim), with the ATE against the ground truth.
//!
//! `cargo run --release --example tum_rgbd -- rgbd_dataset_freiburg1_xyz --output traj.txt`
//! `cargo run --release --example tum_rgbd -- --seconds 30 --json`
//!
//! TUM folders carry no calibration: `--intrinsics fx,fy,cx,cy` and `--distortion k1,k2,p1,p2,k3`
//! (default: the ROS Kinect model 525, 525, 319.5, 239.5 without distortion, which the simulator
//! uses too); `--bf` is ORB-SLAM2's virtual `fx · baseline` (40 for the Kinect). Depth PNGs are
//! in 1/5000 m. The trajectory file (TUM format) holds the camera poses `T_wc`.

use std::path::PathBuf;
use std::time::Instant;

#[path = "common/vo_run.rs"]
mod vo_run;
use vo_run::{RunOptions, RunStats, progress, sim_camera};

use clap::Parser;
use image::GrayImage;
use slam::dataset::TumRgbd;
use slam::{Trajectory, TrajectoryFormat, eval};
use slam_camera::Camera;
use slam_optim::lie::{LieGroup, Se3};
use slam_sim::{Imaging, Scenario, Simulation};
use slam_vio::{RgbdFrontEnd, TrackerConfig, TrackingState};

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
    #[command(flatten)]
    run: RunOptions,
}

type Failure = Box<dyn std::error::Error>;

fn main() {
    let args = Args::parse();
    if let Err(e) = run(&args) {
        eprintln!("tum_rgbd: {e}");
        std::process::exit(1);
    }
}

/// One gray image, its depth (metres) and stamp (seconds).
type RgbdInput = (f64, GrayImage, Vec<f32>);

enum Source {
    Real(TumRgbd, Vec<(usize, usize)>),
    Sim(Box<Simulation>),
}

impl Source {
    fn len(&self) -> usize {
        match self {
            Source::Real(_, pairs) => pairs.len(),
            Source::Sim(s) => s.camera_stamps.len(),
        }
    }

    fn input(&self, i: usize) -> Result<RgbdInput, Failure> {
        match self {
            Source::Real(seq, pairs) => {
                let (c, d) = pairs[i];
                let rgb = &seq.rgb[c];
                let gray = image::DynamicImage::ImageRgb8(rgb.load_rgb()?).into_luma8();
                let (_, _, depth) = seq.depth[d].load_depth()?;
                Ok((rgb.stamp, gray, depth))
            }
            Source::Sim(s) => {
                let f = s.frame(i).ok_or("simulated frame out of range")?;
                let Imaging::Rgbd(cam) = &s.scenario.imaging else {
                    return Err("not an RGB-D scenario".into());
                };
                let image =
                    GrayImage::from_raw(cam.width as u32, cam.height as u32, f.images[0].clone())
                        .ok_or("bad simulated image")?;
                Ok((f.stamp as f64 * 1e-9, image, f.depths[0].clone()))
            }
        }
    }

    /// Camera ground truth, stamps in seconds.
    fn ground_truth(&self) -> Option<Trajectory> {
        match self {
            Source::Real(seq, _) => seq.ground_truth.clone(),
            Source::Sim(sim) => {
                let stamps: Vec<f64> = sim
                    .camera_stamps
                    .iter()
                    .map(|&ns| ns as f64 * 1e-9)
                    .collect();
                let poses = sim
                    .camera_stamps
                    .iter()
                    .map(|&ns| sim.camera_pose(0, ns).map(|p| Se3::from_isometry(&p)))
                    .collect::<Option<Vec<_>>>()?;
                Trajectory::stamped(stamps, poses)
            }
        }
    }
}

fn run(args: &Args) -> Result<(), Failure> {
    let (source, camera, size, name) = match &args.dir {
        Some(dir) => {
            let seq = TumRgbd::open(dir)?;
            let pairs: Vec<(usize, usize)> = {
                let index = |list: &[slam::dataset::tum::StampedImage],
                             p: &slam::dataset::tum::StampedImage| {
                    list.iter().position(|x| std::ptr::eq(x, p))
                };
                seq.associate(0.02, 0.0)
                    .iter()
                    .filter_map(|p| Some((index(&seq.rgb, p.rgb)?, index(&seq.depth, p.depth)?)))
                    .collect()
            };
            let first = pairs.first().ok_or("no associated colour/depth pairs")?;
            let (w, h, _) = seq.depth[first.1].load_depth()?;
            let camera = Camera::from_kalibr(
                "pinhole",
                &args.intrinsics,
                "radial-tangential",
                &args.distortion,
            )?;
            (
                Source::Real(seq, pairs),
                camera,
                (w, h),
                dir.display().to_string(),
            )
        }
        None => {
            let scenario = Scenario::preset("rgbd-easy", args.run.seconds, args.run.seed)?;
            let Imaging::Rgbd(cam) = &scenario.imaging else {
                return Err("rgbd-easy is not RGB-D".into());
            };
            let camera = sim_camera(cam)?;
            let size = (cam.width as u32, cam.height as u32);
            let name = format!(
                "simulated rgbd-easy, {} s, seed {}",
                args.run.seconds, args.run.seed
            );
            (
                Source::Sim(Box::new(Simulation::new(&scenario)?)),
                camera,
                size,
                name,
            )
        }
    };
    let front = RgbdFrontEnd::new(camera, size, args.bf, &slam_orb::OrbConfig::default())?;
    let (mut tracker, mut inserter) = slam_vio::sequential(TrackerConfig::default());
    let n = source.len();
    let bar = progress(n, args.run.json);
    let (mut stamps, mut poses) = (Vec::new(), Vec::new());
    let mut stats = RunStats::default();
    for i in 0..n {
        let (t, gray, depth) = source.input(i)?;
        let start = Instant::now();
        // A frame the front end rejects (e.g. a depth image without any depth) counts as lost.
        let result = front
            .frame(i as u64, t, &gray, &depth)
            .map(|f| tracker.track(f));
        inserter.run();
        let state = result.as_ref().map_or(TrackingState::Lost, |r| r.state);
        stats.record(state, start.elapsed().as_secs_f64() * 1e3);
        if let Some(t_cw) = result.as_ref().ok().and_then(|r| r.t_cw) {
            stamps.push(t);
            poses.push(t_cw.inverse());
        }
        bar.set_message(format!("{state:?}"));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let estimate = Trajectory::stamped(stamps, poses).ok_or("bad stamps")?;
    if let Some(out) = &args.run.output {
        estimate.write(out, TrajectoryFormat::Tum)?;
    }
    let ate = source
        .ground_truth()
        .and_then(|gt| eval::evaluate(&gt, &estimate, &eval::EvalSettings::default()).ok());
    stats.print(
        &name,
        &tracker,
        ate.as_ref(),
        "ORB + undistortion + depth + tracking",
        args.run.output.as_deref(),
        args.run.json,
    );
    Ok(())
}
