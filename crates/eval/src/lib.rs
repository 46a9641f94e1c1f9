#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod align;
mod associate;
mod error;
mod files;
#[cfg(feature = "plot")]
pub mod plot;
mod rpe;
mod stats;

pub use align::Alignment;
pub use associate::{Association, associate};
pub use error::{Error, Result};
pub use files::{FileEvaluation, evaluate_files};
pub use rpe::{DeltaUnit, RpeSettings, pairs as rpe_pairs, relative_error};
pub use stats::Statistics;

use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3, Sim3, So3};

use slam_dataset::Trajectory;

/// How to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EvalSettings {
    /// Largest stamp difference of an associated pair, seconds (evo: 0.01).
    pub max_diff: f64,
    /// Added to the estimate's stamps before associating, seconds.
    pub offset: f64,
    /// The alignment of the estimate onto the reference.
    pub align: Alignment,
    /// Align on the first N associated poses only (`None`: all).
    pub align_first: Option<usize>,
    /// The RPE's pairs.
    pub rpe: RpeSettings,
}

impl Default for EvalSettings {
    /// evo's defaults with SE(3) alignment: 10 ms, no offset, RPE over one frame.
    fn default() -> Self {
        Self {
            max_diff: 0.01,
            offset: 0.0,
            align: Alignment::Se3,
            align_first: None,
            rpe: RpeSettings::default(),
        }
    }
}

/// RPE statistics.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RpeResult {
    /// Number of pose pairs compared.
    pub pairs: usize,
    /// Translation error `|t(E)|`, metres.
    pub translation: Statistics,
    /// Rotation error angle of `E`, degrees.
    pub rotation_deg: Statistics,
}

/// The result of an evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Number of associated poses.
    pub pairs: usize,
    /// The alignment applied to the estimate (`p ↦ s R p + t`); identity for `none`.
    pub alignment: Sim3,
    /// APE of the translation after alignment, metres.
    pub ape: Statistics,
    /// APE of the rotation after alignment, degrees.
    pub ape_rotation_deg: Statistics,
    /// RPE after alignment.
    pub rpe: RpeResult,
    /// Reference stamps of the associated poses (pair indices for unstamped trajectories).
    pub stamps: Vec<f64>,
    /// Associated reference poses.
    pub reference: Vec<Se3>,
    /// Associated estimate poses after alignment.
    pub aligned: Vec<Se3>,
    /// APE translation error of each associated pose, metres.
    pub errors: Vec<f64>,
}

impl Evaluation {
    /// The alignment's scale (1 unless Sim(3)).
    pub fn scale(&self) -> f64 {
        self.alignment.scale
    }
}

/// Associates, aligns and computes APE and RPE of `estimate` against `reference`.
///
/// Trajectories without stamps (KITTI) are paired by index and must be equally long, like evo's.
pub fn evaluate(
    reference: &Trajectory,
    estimate: &Trajectory,
    settings: &EvalSettings,
) -> Result<Evaluation> {
    let association = match (&reference.stamps, &estimate.stamps) {
        (Some(r), Some(e)) => {
            check_stamps(r, "reference")?;
            check_stamps(e, "estimate")?;
            associate(r, e, settings.max_diff, settings.offset)
        }
        _ if reference.len() == estimate.len() => Association {
            reference: (0..reference.len()).collect(),
            estimate: (0..estimate.len()).collect(),
        },
        _ => {
            return Err(Error::Invalid(format!(
                "trajectories without stamps are paired by index and must be equally long \
                 (reference {}, estimate {})",
                reference.len(),
                estimate.len()
            )));
        }
    };
    if association.reference.is_empty() {
        return Err(Error::Invalid(format!(
            "no associated poses with max. time difference {} s and offset {} s",
            settings.max_diff, settings.offset
        )));
    }
    let q: Vec<Se3> = association
        .reference
        .iter()
        .map(|&i| reference.poses[i])
        .collect();
    let p = |k: usize| &estimate.poses[association.estimate[k]];
    let stamps = match &reference.stamps {
        Some(s) => association.reference.iter().map(|&i| s[i]).collect(),
        None => (0..q.len()).map(|i| i as f64).collect(),
    };

    let alignment = match settings.align {
        Alignment::None => Sim3::new(So3::identity(), Vector3::zeros(), 1.0),
        align => {
            let n = settings.align_first.unwrap_or(q.len()).min(q.len());
            let x: Vec<Vector3<f64>> = (0..n).map(|k| p(k).translation).collect();
            let y: Vec<Vector3<f64>> = q[..n].iter().map(|t| t.translation).collect();
            slam_optim::align::umeyama(&x, &y, align == Alignment::Sim3)
                .map_err(|e| Error::Invalid(format!("alignment: {e}")))?
        }
    };
    // evo scales the translations, then applies the rigid part from the left.
    let aligned: Vec<Se3> = (0..q.len())
        .map(p)
        .map(|t| {
            Se3::new(
                alignment.rotation.compose(&t.rotation),
                alignment.act(&t.translation),
            )
        })
        .collect();

    let errors: Vec<f64> = q
        .iter()
        .zip(&aligned)
        .map(|(a, b)| (a.translation - b.translation).norm())
        .collect();
    let rotation_errors: Vec<f64> = q
        .iter()
        .zip(&aligned)
        .map(|(a, b)| {
            let r = a.rotation.quaternion().inverse() * b.rotation.quaternion();
            So3::from_quaternion(r).angle().to_degrees()
        })
        .collect();
    let ape = statistics(&errors, "APE")?;
    let ape_rotation_deg = statistics(&rotation_errors, "APE rotation")?;

    if settings.rpe.unit == DeltaUnit::Frames
        && !(settings.rpe.delta >= 1.0 && settings.rpe.delta.fract() == 0.0)
    {
        return Err(Error::Invalid(format!(
            "RPE delta in frames must be a positive whole number, got {}",
            settings.rpe.delta
        )));
    }
    if !(settings.rpe.delta > 0.0 && settings.rpe.delta.is_finite()) {
        return Err(Error::Invalid(format!(
            "RPE delta must be positive, got {}",
            settings.rpe.delta
        )));
    }
    let source = if settings.rpe.pairs_from_reference {
        &q
    } else {
        &aligned
    };
    let ids = rpe_pairs(source, &settings.rpe);
    let (rpe_t, rpe_r): (Vec<f64>, Vec<f64>) = ids
        .iter()
        .map(|&ij| {
            let (t, r) = relative_error(&q, &aligned, ij);
            (t, r.to_degrees())
        })
        .unzip();
    let rpe = RpeResult {
        pairs: ids.len(),
        translation: statistics(&rpe_t, "RPE")?,
        rotation_deg: statistics(&rpe_r, "RPE rotation")?,
    };
    Ok(Evaluation {
        pairs: q.len(),
        alignment,
        ape,
        ape_rotation_deg,
        rpe,
        stamps,
        reference: q,
        aligned,
        errors,
    })
}

fn check_stamps(stamps: &[f64], which: &str) -> Result<()> {
    if let Some(i) = stamps.iter().position(|s| !s.is_finite()) {
        return Err(Error::Invalid(format!("{which} stamp {i} is not finite")));
    }
    if let Some(i) = stamps.windows(2).position(|w| w[1] < w[0]) {
        return Err(Error::Invalid(format!(
            "{which} stamps decrease at pose {}: {} after {}",
            i + 1,
            stamps[i + 1],
            stamps[i]
        )));
    }
    Ok(())
}

fn statistics(errors: &[f64], what: &str) -> Result<Statistics> {
    Statistics::of(errors).ok_or_else(|| {
        Error::Invalid(if errors.is_empty() {
            format!("{what}: no pose pairs (trajectory too short for the delta?)")
        } else {
            format!("{what}: non-finite errors (non-finite poses?)")
        })
    })
}
