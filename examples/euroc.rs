//! Stereo visual odometry (slam-vio) on a EuRoC sequence, or without a folder on a freshly
//! simulated `indoor-easy` sequence (slam-sim), with the ATE against the ground truth.
//!
//! `cargo run --release --example euroc -- ../shared/data/euroc/V1_01_easy_head/mav0 --output traj.txt`
//! `cargo run --release --example euroc -- --seconds 30 --json`
//!
//! The trajectory file (TUM format) holds the rectified left camera's poses `T_wc`, the world
//! being the first camera frame. The ATE (SE(3) alignment) compares body poses with the ground
//! truth. `median_frame_ms` times rectification, both ORB extractions, stereo matching and
//! tracking (not image decoding or rendering).

use std::path::PathBuf;
use std::time::Instant;

#[path = "common/vo_run.rs"]
mod vo_run;
use vo_run::{RunOptions, RunStats, progress, sim_camera};

use clap::Parser;
use image::GrayImage;
use slam::dataset::{CameraCalibration, Euroc};
use slam::{Trajectory, TrajectoryFormat, eval};
use slam_camera::{Camera, StereoRectification};
use slam_optim::lie::{LieGroup, Se3};
use slam_sim::{Imaging, Scenario, Simulation};
use slam_vio::{StereoFrontEnd, TrackerConfig};

#[derive(Parser, Debug)]
#[command(about = "Stereo visual odometry on a EuRoC sequence (or a simulated one)")]
struct Args {
    /// The `mav0` folder (or its parent); without it, a simulated indoor-easy sequence.
    mav0: Option<PathBuf>,
    #[command(flatten)]
    run: RunOptions,
}

type Failure = Box<dyn std::error::Error>;

fn main() {
    let args = Args::parse();
    if let Err(e) = run(&args) {
        eprintln!("euroc: {e}");
        std::process::exit(1);
    }
}

/// Where the stereo pairs come from.
enum Source {
    Real(Box<Euroc>),
    Sim(Box<Simulation>),
}

impl Source {
    fn len(&self) -> usize {
        match self {
            Source::Real(s) => s.stereo.len(),
            Source::Sim(s) => s.camera_stamps.len(),
        }
    }

    /// Stamp (ns) and the raw pair of frame `i`.
    fn pair(&self, i: usize) -> Result<(i64, GrayImage, GrayImage), Failure> {
        match self {
            Source::Real(s) => {
                let f = &s.stereo[i];
                let (l, r) = f.load()?;
                Ok((f.stamp_ns, l, r))
            }
            Source::Sim(s) => {
                let f = s.frame(i).ok_or("simulated frame out of range")?;
                let Imaging::Stereo(rig) = &s.scenario.imaging else {
                    return Err("not a stereo scenario".into());
                };
                let (w, h) = (rig.left.width as u32, rig.left.height as u32);
                let image = |k: usize| {
                    GrayImage::from_raw(w, h, f.images[k].clone()).ok_or("bad simulated image")
                };
                Ok((f.stamp, image(0)?, image(1)?))
            }
        }
    }
}

/// A camera model, its `T_bc` and its image size.
type CameraMount = (Camera, Se3, (u32, u32));

/// Camera model, `T_bc` and image size of each camera.
fn calibration(source: &Source) -> Result<[CameraMount; 2], Failure> {
    match source {
        Source::Real(seq) => {
            let cal = |c: &Option<slam::dataset::euroc::Camera>| -> Result<_, Failure> {
                let c: &CameraCalibration = c
                    .as_ref()
                    .and_then(|c| c.calibration.as_ref())
                    .ok_or("missing camera sensor.yaml")?;
                let model = Camera::from_kalibr(
                    &c.camera_model,
                    &c.intrinsics,
                    &c.distortion_model,
                    &c.distortion_coefficients,
                )?;
                Ok((model, c.t_bc(), (c.resolution[0], c.resolution[1])))
            };
            Ok([cal(&seq.cam0)?, cal(&seq.cam1)?])
        }
        Source::Sim(sim) => {
            let Imaging::Stereo(rig) = &sim.scenario.imaging else {
                return Err("not a stereo scenario".into());
            };
            let cal = |c: &slam_sim::Camera| -> Result<_, Failure> {
                Ok((
                    sim_camera(c)?,
                    Se3::from_isometry(&c.t_bc),
                    (c.width as u32, c.height as u32),
                ))
            };
            Ok([cal(&rig.left)?, cal(&rig.right)?])
        }
    }
}

/// Body ground truth with stamps in seconds.
fn ground_truth(source: &Source) -> Option<Trajectory> {
    match source {
        Source::Real(seq) => seq.ground_truth.as_ref()?.trajectory(),
        Source::Sim(sim) => {
            let stamps: Vec<f64> = sim.imu_stamps.iter().map(|&ns| ns as f64 * 1e-9).collect();
            let poses = sim
                .imu_stamps
                .iter()
                .map(|&ns| Se3::from_isometry(&sim.state(ns).pose()))
                .collect();
            Trajectory::stamped(stamps, poses)
        }
    }
}

fn run(args: &Args) -> Result<(), Failure> {
    let (source, name) = match &args.mav0 {
        Some(dir) => (
            Source::Real(Box::new(Euroc::open(dir)?)),
            dir.display().to_string(),
        ),
        None => {
            let scenario = Scenario::preset("indoor-easy", args.run.seconds, args.run.seed)?;
            let name = format!(
                "simulated indoor-easy, {} s, seed {}",
                args.run.seconds, args.run.seed
            );
            (Source::Sim(Box::new(Simulation::new(&scenario)?)), name)
        }
    };
    let [(c0, t_b0, size), (c1, t_b1, _)] = calibration(&source)?;
    let rect = StereoRectification::from_body_poses(&c0, &t_b0, &c1, &t_b1, size, 0.0)?;
    let front = StereoFrontEnd::new(&rect, &c0, &c1, &slam_orb::OrbConfig::default())?;
    let t_cb = rect.rectified_left_pose(&t_b0).inverse();
    let (mut tracker, mut inserter) = slam_vio::sequential(TrackerConfig::default());

    let n = source.len();
    let bar = progress(n, args.run.json);
    let (mut stamps, mut cameras, mut bodies) = (Vec::new(), Vec::new(), Vec::new());
    let mut stats = RunStats::default();
    for i in 0..n {
        let (stamp_ns, left, right) = source.pair(i)?;
        let t = stamp_ns as f64 * 1e-9;
        let start = Instant::now();
        let frame = front.frame(i as u64, t, &left, &right)?;
        let result = tracker.track(frame);
        inserter.run();
        stats.record(result.state, start.elapsed().as_secs_f64() * 1e3);
        if let Some(t_cw) = result.t_cw {
            let t_wc = t_cw.inverse();
            stamps.push(t);
            cameras.push(t_wc);
            bodies.push(t_wc.compose(&t_cb));
        }
        bar.set_message(format!("{:?}, {} inliers", result.state, result.inliers));
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(out) = &args.run.output {
        let trajectory = Trajectory::stamped(stamps.clone(), cameras).ok_or("bad stamps")?;
        trajectory.write(out, TrajectoryFormat::Tum)?;
    }
    let ate = ground_truth(&source).and_then(|gt| {
        let est = Trajectory::stamped(stamps, bodies)?;
        eval::evaluate(&gt, &est, &eval::EvalSettings::default()).ok()
    });
    stats.print(
        &name,
        &tracker,
        ate.as_ref(),
        "rectify + 2x ORB + stereo + tracking",
        args.run.output.as_deref(),
        args.run.json,
    );
    Ok(())
}
