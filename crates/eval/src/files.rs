//! An evaluation of one trajectory file against another, as evo's `evo_ape` and `evo_rpe`
//! command lines give it: the two files read (format given or guessed), evaluated, with the
//! figures and timings a program reports. With the `serde` feature it serializes to the keys
//! of the workspace's `evaluate` example's `--json`.

use std::fmt;
use std::path::Path;
use std::time::Instant;

use slam_dataset::{Trajectory, TrajectoryFormat};

use crate::error::Result;
use crate::{EvalSettings, Evaluation, evaluate};

/// The evaluation of an estimated trajectory file against a reference file.
#[derive(Debug, Clone)]
pub struct FileEvaluation {
    /// The evaluation.
    pub evaluation: Evaluation,
    /// How it was evaluated.
    pub settings: EvalSettings,
    /// Poses in the estimate's file.
    pub estimate_poses: usize,
    /// Poses in the reference's file.
    pub reference_poses: usize,
    /// Reading both files, milliseconds.
    pub read_ms: f64,
    /// Evaluating, milliseconds.
    pub evaluate_ms: f64,
}

/// Reads the `estimate` and `reference` files (each in its format, guessed from its first row
/// when `None`) and evaluates the first against the second with `settings`.
pub fn evaluate_files(
    (estimate, estimate_format): (&Path, Option<TrajectoryFormat>),
    (reference, reference_format): (&Path, Option<TrajectoryFormat>),
    settings: &EvalSettings,
) -> Result<FileEvaluation> {
    let read = |path: &Path, format: Option<TrajectoryFormat>| {
        let format = match format {
            Some(format) => format,
            None => TrajectoryFormat::guess(path)?,
        };
        Trajectory::read(path, format)
    };
    let start = Instant::now();
    let est = read(estimate, estimate_format)?;
    let gt = read(reference, reference_format)?;
    let read_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    let evaluation = evaluate(&gt, &est, settings)?;
    let evaluate_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(FileEvaluation {
        evaluation,
        settings: *settings,
        estimate_poses: est.len(),
        reference_poses: gt.len(),
        read_ms,
        evaluate_ms,
    })
}

impl fmt::Display for FileEvaluation {
    /// The pairing, the alignment, APE and RPE statistics and the timings, one line each.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ev = &self.evaluation;
        writeln!(
            f,
            "{} of {} estimated poses associated with {} reference poses (max diff {} s, offset {} s)",
            ev.pairs,
            self.estimate_poses,
            self.reference_poses,
            self.settings.max_diff,
            self.settings.offset
        )?;
        writeln!(
            f,
            "alignment {:?}: scale {:.6}",
            self.settings.align,
            ev.scale()
        )?;
        let s = &ev.ape;
        writeln!(
            f,
            "APE [m]      rmse {:.6}  mean {:.6}  median {:.6}  std {:.6}  min {:.6}  max {:.6}",
            s.rmse, s.mean, s.median, s.std, s.min, s.max
        )?;
        let r = &ev.rpe.translation;
        writeln!(
            f,
            "RPE [m]      rmse {:.6}  mean {:.6}  median {:.6}  std {:.6}  min {:.6}  max {:.6}  ({} pairs)",
            r.rmse, r.mean, r.median, r.std, r.min, r.max, ev.rpe.pairs
        )?;
        let d = &ev.rpe.rotation_deg;
        writeln!(
            f,
            "RPE [deg]    rmse {:.6}  mean {:.6}  median {:.6}  max {:.6}",
            d.rmse, d.mean, d.median, d.max
        )?;
        write!(
            f,
            "read {:.2} ms, evaluation {:.2} ms",
            self.read_ms, self.evaluate_ms
        )
    }
}

#[cfg(feature = "serde")]
mod serialize {
    use serde::{Serialize, Serializer};

    use super::FileEvaluation;
    use crate::Statistics;

    /// What a file evaluation serializes to.
    #[derive(Serialize)]
    struct Figures<'a> {
        pairs: usize,
        ape: &'a Statistics,
        rpe: &'a Statistics,
        scale: f64,
        ape_rotation_deg: &'a Statistics,
        rpe_rotation_deg: &'a Statistics,
        rpe_pairs: usize,
        estimate_poses: usize,
        reference_poses: usize,
        timing_ms: Timing,
    }

    /// Reading and evaluating, milliseconds.
    #[derive(Serialize)]
    struct Timing {
        read: f64,
        evaluate: f64,
    }

    impl Serialize for FileEvaluation {
        /// Pairs, APE and RPE statistics (translation and rotation), the scale, the poses of
        /// both files and `timing_ms` (`read`, `evaluate`).
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let ev = &self.evaluation;
            let figures = Figures {
                pairs: ev.pairs,
                ape: &ev.ape,
                rpe: &ev.rpe.translation,
                scale: ev.scale(),
                ape_rotation_deg: &ev.ape_rotation_deg,
                rpe_rotation_deg: &ev.rpe.rotation_deg,
                rpe_pairs: ev.rpe.pairs,
                estimate_poses: self.estimate_poses,
                reference_poses: self.reference_poses,
                timing_ms: Timing {
                    read: self.read_ms,
                    evaluate: self.evaluate_ms,
                },
            };
            figures.serialize(serializer)
        }
    }
}
