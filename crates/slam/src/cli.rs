//! What the command-line programs of the workspace (its examples) share: the flags of a run
//! over a sequence, the simulated default sequence, a progress bar, printing a report as text
//! or as the one JSON object of `--json`, and the exit on error. Behind the `cli` feature.

use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use slam_dataset::TrajectoryFormat;
use slam_sim::{Outage, Scenario, Simulation};

use crate::mode::Mode;
use crate::run::{RunSettings, run};
use crate::sequence::Sequence;
use crate::truth::{GroundTruth, QuaternionConvention, TruthFrame};

/// What a program's body returns: any error of any crate, shown to the user as it is.
pub type Outcome = Result<(), Box<dyn std::error::Error>>;

/// Parses the command line into `A` (clap's usage and exit on a bad one) and runs a program's
/// `body` on it; its error goes to stderr as `NAME: error` and the program exits with code 1.
pub fn main<A: clap::Parser>(name: &str, body: impl FnOnce(A) -> Outcome) -> ExitCode {
    match body(A::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Prints `report` on stdout: with `json`, as one JSON object on one line with its keys
/// sorted (as `serde_json::Value` orders them), else as its `Display`.
pub fn print(report: &(impl Serialize + Display), json: bool) -> Outcome {
    if json {
        println!("{}", serde_json::to_value(report)?);
    } else {
        println!("{report}");
    }
    Ok(())
}

/// A progress bar over `len` frames on stderr; hidden with `--json` (stdout then carries the
/// JSON object only and stderr stays quiet).
pub fn progress(len: usize, json: bool) -> ProgressBar {
    if json {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {elapsed} elapsed, ETA {eta}")
    {
        bar.set_style(style);
    }
    bar
}

/// The flags of the simulated sequence a runner uses when it is given no folder.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulatedFlags {
    /// Length of the simulated sequence, seconds.
    #[arg(long, default_value_t = 30.0)]
    pub seconds: f64,
    /// Seed of the simulated sequence.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scenario of the simulated sequence (`simulate --list` names them; default: the
    /// runner's own, indoor-easy or rgbd-easy).
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Break the simulated images over START..START+SECONDS (black by default, or blurred);
    /// repeatable.
    #[arg(long, value_name = "START:SECONDS[:black|blur]")]
    pub outage: Vec<Outage>,
}

impl SimulatedFlags {
    /// The folder's sequence (`open` reads it), or without one the simulated `--scenario`
    /// (by default the `preset` scenario) with its `--outage`s; with the name a report shows.
    pub fn sequence_or_preset(
        &self,
        dir: Option<&Path>,
        open: impl FnOnce(&Path) -> crate::Result<Sequence>,
        preset: &str,
    ) -> crate::Result<(Sequence, String)> {
        if let Some(dir) = dir {
            if self.scenario.is_some() || !self.outage.is_empty() {
                return Err(crate::Error::Usage(format!(
                    "--scenario and --outage make a simulated sequence: not with the folder {}",
                    dir.display()
                )));
            }
            return Ok((open(dir)?, dir.display().to_string()));
        }
        let preset = self.scenario.as_deref().unwrap_or(preset);
        let scenario = self.outage.iter().fold(
            Scenario::preset(preset, self.seconds, self.seed)?,
            |scenario, &outage| scenario.with_outage(outage),
        );
        let mut name = format!("simulated {preset}, {} s, seed {}", self.seconds, self.seed);
        for o in &self.outage {
            name += &format!(", {} outage {}-{} s", o.kind, o.start, o.end);
        }
        Ok((
            Sequence::Simulated(Box::new(Simulation::new(&scenario)?)),
            name,
        ))
    }
}

/// The output flags of a run over a sequence.
#[derive(Debug, Clone, clap::Args)]
pub struct RunFlags {
    /// Write the camera trajectory here (TUM format).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Print one JSON object instead of the human summary (and no progress bar).
    #[arg(long)]
    pub json: bool,
    /// Run local mapping inline after each frame: the same input gives the same output.
    #[arg(long)]
    pub deterministic: bool,
    /// The sensors to use (default: the most capable the data allows, the IMU when there is
    /// one).
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Run without loop closing (local mapping only).
    #[arg(long)]
    pub no_loop_closing: bool,
    /// The bag-of-words vocabulary of loop closing (DBoW2 text such as ORB-SLAM2's
    /// `ORBvoc.txt`, or slam-orb's binary); default: the built-in one.
    #[arg(long)]
    pub vocabulary: Option<PathBuf>,
    /// After the run, write the final atlas (every map) to this file.
    #[arg(long)]
    pub save_map: Option<PathBuf>,
    /// Start from the maps of this file (saved by `--save-map` with the same vocabulary): the
    /// first frame is placed in the last active one by relocalisation.
    #[arg(long)]
    pub load_map: Option<PathBuf>,
    /// Track against the loaded map without changing it (no keyframes, no mapping).
    #[arg(long, requires = "load_map")]
    pub localization_only: bool,
    /// Ground truth to evaluate against instead of the folder's (TUM, EuRoC csv or KITTI, the
    /// format guessed; KITTI rows take the sequence's frame stamps).
    #[arg(long, value_name = "FILE")]
    pub gt: Option<PathBuf>,
    /// The frame the `--gt` poses are of (default: guessed, from the accelerometer where the
    /// sequence has an IMU, else the camera, or EuRoC's body).
    #[arg(long, value_enum, requires = "gt")]
    pub gt_frame: Option<TruthFrame>,
    /// How the `--gt` file's quaternions are meant: `hamilton` (the pose's rotation, EuRoC and
    /// TUM) or `jpl` (its transpose, as EuRoC V1_01's `V101_GT_leftcam.txt` is written).
    /// Default: Hamilton's, or JPL's with a warning when only those fit the accelerometer.
    #[arg(long, value_enum, requires = "gt")]
    pub gt_quaternion: Option<QuaternionConvention>,
    /// Calibration and ORB settings instead of the dataset's: an ORB-SLAM3 settings YAML, a
    /// Kalibr camchain, or a EuRoC or Kalibr calibration folder.
    #[arg(long, value_name = "FILE")]
    pub settings: Option<PathBuf>,
    /// Estimate the camera–IMU time offset online (inertial modes; `time_offset_ms` in the
    /// report, the trajectory stamped on the IMU's clock).
    #[arg(long)]
    pub estimate_time_offset: bool,
    /// Write the keyframes georeferenced by the global GPS fusion here: `.geojson` or `.kml`
    /// (WGS84), else the body poses as TUM in the ENU frame of the GPS reference (a run with
    /// GPS; without, a warning).
    #[arg(long, value_name = "FILE")]
    pub geo_output: Option<PathBuf>,
}

/// Runs [`run`] over `sequence` with a progress bar, writes the trajectory to `--output` and
/// prints the report.
pub fn run_sequence(
    name: String,
    sequence: &Sequence,
    settings: &RunSettings,
    flags: &RunFlags,
) -> Outcome {
    let bar = progress(sequence.len(), flags.json);
    let settings = &match &flags.settings {
        Some(file) => crate::Settings::load(file, sequence)?.apply(settings),
        None => settings.clone(),
    };
    let settings = RunSettings {
        deterministic: flags.deterministic || settings.deterministic,
        mode: flags.mode.or(settings.mode),
        loop_closing: (!flags.no_loop_closing)
            .then(|| settings.loop_closing.clone().unwrap_or_default()),
        vocabulary: match (&flags.vocabulary, &settings.vocabulary) {
            (Some(file), _) => Some(crate::load_vocabulary(Some(file))?),
            (None, given) => given.clone(),
        },
        load_map: flags.load_map.clone().or_else(|| settings.load_map.clone()),
        save_map: flags.save_map.clone().or_else(|| settings.save_map.clone()),
        localization_only: flags.localization_only || settings.localization_only,
        estimate_time_offset: flags.estimate_time_offset || settings.estimate_time_offset,
        ground_truth: match &flags.gt {
            Some(file) => {
                let rig = settings.rig_of(sequence)?;
                let truth =
                    GroundTruth::read(file, sequence, &rig, flags.gt_frame, flags.gt_quaternion)?;
                if truth.inferred_convention == Some(QuaternionConvention::Jpl) {
                    eprintln!(
                        "warning: {}: its quaternions fit the accelerometer only read as JPL's \
                         (the transposed rotations): read so; name it with --gt-quaternion",
                        file.display()
                    );
                }
                Some(truth)
            }
            None => settings.ground_truth.clone(),
        },
        ..settings.clone()
    };
    let run = run(name, sequence, &settings, |_, _| bar.inc(1))?;
    bar.finish_and_clear();
    if let Some(out) = &flags.output {
        run.trajectory.write(out, TrajectoryFormat::Tum)?;
    }
    if let Some(out) = &flags.geo_output {
        match &run.georeferenced {
            Some(georeferenced) => georeferenced.write(out)?,
            None => eprintln!(
                "warning: --geo-output {}: not written, the run has no georeferenced keyframes \
                 (no GPS, or too few fixes while vision tracked)",
                out.display()
            ),
        }
    }
    print(&run.report, flags.json)
}
