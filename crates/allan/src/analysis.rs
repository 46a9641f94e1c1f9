//! The whole calibration of a record: the six Allan deviation curves and their noise parameters.

use crate::confidence::Confidence;
use crate::deviation::{AllanDeviation, TauSpec, allan_deviation_with};
use crate::error::{Error, Result};
use crate::identify::{FitConfig, NoiseParameters, identify};
use crate::record::{Axis, ImuRecord, Sensor, Timing};

/// Settings of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AnalysisConfig {
    /// Sampling rate (Hz); `None` takes the record's median rate.
    pub rate: Option<f64>,
    /// Averaging times.
    pub taus: TauSpec,
    /// Confidence bounds.
    pub confidence: Confidence,
    /// Range of the noise fit.
    pub fit: FitConfig,
    /// Largest fraction of missing samples (in gaps) accepted. The Allan deviation assumes
    /// uniform sampling; the record's samples are used back to back, which is harmless for a few
    /// dropped samples and wrong for long holes.
    pub max_missing_fraction: f64,
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        Self {
            rate: None,
            taus: TauSpec::Octave,
            confidence: Confidence::default(),
            fit: FitConfig::default(),
            max_missing_fraction: 0.01,
        }
    }
}

/// One axis's curve and parameters.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AxisAnalysis {
    /// The axis.
    pub axis: Axis,
    /// Its Allan deviation curve.
    pub adev: AllanDeviation,
    /// The noise parameters fitted to the curve.
    pub noise: NoiseParameters,
}

/// The result for a six-axis record.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuAnalysis {
    /// Sampling rate used (Hz).
    pub rate: f64,
    /// Samples per axis.
    pub samples: usize,
    /// The record's timing (gaps, duplicates).
    pub timing: Timing,
    /// gyr_x … acc_z.
    pub axes: Vec<AxisAnalysis>,
}

impl ImuAnalysis {
    /// The result of one axis.
    pub fn axis(&self, axis: Axis) -> Option<&AxisAnalysis> {
        self.axes.iter().find(|a| a.axis == axis)
    }

    /// The mean parameters over the three axes of `sensor` (imu_utils' avg-axis, Kalibr's value).
    pub fn sensor(&self, sensor: Sensor) -> NoiseParameters {
        let axes: Vec<NoiseParameters> = self
            .axes
            .iter()
            .filter(|a| a.axis.sensor() == sensor)
            .map(|a| a.noise)
            .collect();
        NoiseParameters::mean(&axes)
    }
}

/// Computes the six curves (in parallel with the `parallel` feature, with identical results)
/// and fits their noise parameters.
///
/// Errors: fewer than two samples, a record whose gaps miss more than
/// `config.max_missing_fraction` of its samples, a NaN sample (naming the axis and index), or
/// a curve with no valid τ.
pub fn analyze(record: &ImuRecord, config: &AnalysisConfig) -> Result<ImuAnalysis> {
    let timing = record.timing().ok_or(Error::TooShort {
        needed: 2,
        got: record.len(),
    })?;
    let missing_fraction = timing.missing_fraction();
    if missing_fraction > config.max_missing_fraction {
        let first = timing.gaps.first().copied().unwrap_or(crate::record::Gap {
            at: 0.0,
            seconds: 0.0,
            missing: 0,
        });
        return Err(Error::NonUniform {
            missing_fraction,
            allowed: config.max_missing_fraction,
            first_gap_at: first.at,
            first_gap_seconds: first.seconds,
        });
    }
    let rate = config.rate.unwrap_or(timing.rate);
    let one_axis = |axis: &Axis| -> Result<AxisAnalysis> {
        let adev = allan_deviation_with(record.axis(*axis), rate, &config.taus, config.confidence)
            .map_err(|e| match e {
                Error::NonFinite { index, value, .. } => Error::NonFinite {
                    axis: axis.name().into(),
                    index,
                    value,
                },
                other => other,
            })?;
        let noise = identify(&adev, &config.fit);
        Ok(AxisAnalysis {
            axis: *axis,
            adev,
            noise,
        })
    };
    #[cfg(feature = "parallel")]
    let axes: Result<Vec<AxisAnalysis>> = {
        use rayon::prelude::*;
        Axis::ALL.par_iter().map(one_axis).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let axes: Result<Vec<AxisAnalysis>> = Axis::ALL.iter().map(one_axis).collect();
    Ok(ImuAnalysis {
        rate,
        samples: record.len(),
        timing,
        axes: axes?,
    })
}
