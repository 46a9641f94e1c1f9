//! What the visual-odometry examples (`euroc`, `tum_rgbd`) count while they run and print at the
//! end, with the JSON keys of issue 11.

use indicatif::{ProgressBar, ProgressStyle};
use slam::eval::Evaluation;
use slam_camera::Camera;
use slam_vio::{Tracker, TrackingState};
use std::path::{Path, PathBuf};

/// The options both examples share: the simulated default sequence and the outputs.
#[derive(clap::Args, Debug)]
pub struct RunOptions {
    /// Write the camera trajectory here (TUM format).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Length of the simulated sequence, seconds.
    #[arg(long, default_value_t = 30.0)]
    pub seconds: f64,
    /// Seed of the simulated sequence.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object instead of the human summary (and no progress bar).
    #[arg(long)]
    pub json: bool,
}

/// The camera model of a simulated camera (slam-sim renders EuRoC-style pinhole +
/// radial-tangential cameras).
pub fn sim_camera(c: &slam_sim::Camera) -> Result<Camera, slam_camera::Error> {
    let k = &c.intrinsics;
    Camera::from_kalibr(
        "pinhole",
        &[k.fx, k.fy, k.cx, k.cy],
        "radial-tangential",
        &k.distortion,
    )
}

/// A progress bar over `n` frames, hidden when the output is JSON.
pub fn progress(n: usize, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(n as u64);
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} frames {msg} ETA {eta}") {
        bar.set_style(style);
    }
    bar
}

/// Tracking states and processing times of the frames so far.
#[derive(Default)]
pub struct RunStats {
    tracked: usize,
    lost: usize,
    times_ms: Vec<f64>,
}

impl RunStats {
    /// Counts one frame that took `ms` milliseconds.
    pub fn record(&mut self, state: TrackingState, ms: f64) {
        self.times_ms.push(ms);
        match state {
            TrackingState::Ok => self.tracked += 1,
            TrackingState::Lost => self.lost += 1,
            TrackingState::NotInitialized => {}
        }
    }

    /// Prints the run: JSON (`frames`, `tracked`, `lost`, `median_frame_ms`, `ate_rmse`, map
    /// size) or a few lines of text; `timed` says what the frame time covers.
    pub fn print(
        mut self,
        name: &str,
        tracker: &Tracker,
        ate: Option<&Evaluation>,
        timed: &str,
        output: Option<&Path>,
        json: bool,
    ) {
        let frames = self.times_ms.len();
        self.times_ms.sort_by(f64::total_cmp);
        let median = self.times_ms.get(frames / 2).copied().unwrap_or(f64::NAN);
        let (keyframes, points) = {
            let map = tracker.map().read();
            (map.keyframe_count(), map.point_count())
        };
        let (tracked, lost) = (self.tracked, self.lost);
        if json {
            let json = serde_json::json!({
                "sequence": name,
                "frames": frames,
                "tracked": tracked,
                "lost": lost,
                "median_frame_ms": median,
                "ate_rmse": ate.map(|e| e.ape.rmse),
                "keyframes": keyframes,
                "map_points": points,
            });
            println!("{json}");
            return;
        }
        println!("{name}: {frames} frames, {tracked} tracked, {lost} lost");
        println!("map: {keyframes} keyframes, {points} points");
        println!("median frame time {median:.2} ms ({timed})");
        match ate {
            Some(e) => println!(
                "ATE RMSE {:.4} m over {} poses (SE3 alignment)",
                e.ape.rmse, e.pairs
            ),
            None => println!("no ground truth: no ATE"),
        }
        if let Some(out) = output {
            println!("trajectory written to {}", out.display());
        }
    }
}
