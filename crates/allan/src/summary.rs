//! A compact account of an analysis, for people (`Display`: a table of N, B, K per axis) and
//! scripts (serde, feature `serde`): the record's timing, each curve with its bounds and the
//! values read off it, the avg-axis values of each sensor, and optionally the true values of a
//! simulated record beside them.

use std::fmt;

use crate::analysis::ImuAnalysis;
use crate::identify::NoiseParameters;
use crate::record::Sensor;
use crate::simulate::SimulatedImu;

/// N, B and K of one axis or sensor (units of [`NoiseParameters`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Reading {
    /// White noise density N.
    pub white_noise: f64,
    /// Bias instability B.
    pub bias_instability: f64,
    /// τ (s) of the curve minimum where B was read; `None` for true values.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub bias_instability_tau: Option<f64>,
    /// Random walk K.
    pub random_walk: f64,
}

impl From<&NoiseParameters> for Reading {
    fn from(p: &NoiseParameters) -> Self {
        Self {
            white_noise: p.white_noise,
            bias_instability: p.bias_instability,
            bias_instability_tau: Some(p.minimum_tau),
            random_walk: p.random_walk,
        }
    }
}

/// One axis: its name, its values and its curve.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AxisSummary {
    /// imu_utils' axis name (`gyr_x` … `acc_z`).
    pub name: String,
    /// The values read off the curve.
    #[cfg_attr(feature = "serde", serde(flatten))]
    pub reading: Reading,
    /// Averaging times, s.
    pub taus: Vec<f64>,
    /// Allan deviation at each τ.
    pub adev: Vec<f64>,
    /// Lower confidence bound at each τ.
    pub lower: Vec<f64>,
    /// Upper confidence bound at each τ.
    pub upper: Vec<f64>,
}

/// A value per sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PerSensor<T> {
    /// The gyroscope's.
    pub gyroscope: T,
    /// The accelerometer's.
    pub accelerometer: T,
}

/// The summary of an [`ImuAnalysis`] (see the module docs).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Summary {
    /// Samples per axis.
    pub samples: usize,
    /// Sampling rate used, Hz.
    pub rate: f64,
    /// Duration of the record, s.
    pub duration: f64,
    /// Number of gaps.
    pub gaps: usize,
    /// Samples missing in the gaps.
    pub missing_samples: usize,
    /// Duplicated stamps dropped.
    pub duplicates: usize,
    /// gyr_x … acc_z.
    pub axes: Vec<AxisSummary>,
    /// The gyroscope's avg-axis values.
    pub gyroscope: Reading,
    /// The accelerometer's avg-axis values.
    pub accelerometer: Reading,
    /// The true values of a simulated record.
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Option::is_none")
    )]
    pub truth: Option<PerSensor<Reading>>,
}

impl Summary {
    /// The summary of `analysis`, without truth.
    pub fn new(analysis: &ImuAnalysis) -> Self {
        let timing = &analysis.timing;
        let axes = analysis
            .axes
            .iter()
            .map(|a| AxisSummary {
                name: a.axis.name().to_string(),
                reading: Reading::from(&a.noise),
                taus: a.adev.taus(),
                adev: a.adev.adevs(),
                lower: a.adev.points.iter().map(|p| p.lower).collect(),
                upper: a.adev.points.iter().map(|p| p.upper).collect(),
            })
            .collect();
        Self {
            samples: analysis.samples,
            rate: analysis.rate,
            duration: timing.duration,
            gaps: timing.gaps.len(),
            missing_samples: timing.missing_samples(),
            duplicates: timing.duplicates,
            axes,
            gyroscope: Reading::from(&analysis.sensor(Sensor::Gyroscope)),
            accelerometer: Reading::from(&analysis.sensor(Sensor::Accelerometer)),
            truth: None,
        }
    }

    /// With the true values of the model a simulated record was drawn from.
    pub fn with_truth(mut self, model: &SimulatedImu) -> Self {
        let truth = |sensor| Reading {
            white_noise: model.white_noise(sensor),
            bias_instability: model.bias_instability(sensor),
            bias_instability_tau: None,
            random_walk: model.random_walk(sensor),
        };
        self.truth = Some(PerSensor {
            gyroscope: truth(Sensor::Gyroscope),
            accelerometer: truth(Sensor::Accelerometer),
        });
        self
    }
}

impl fmt::Display for Summary {
    /// The timing, a table of N, B, τ_B and K per axis and avg-axis, the recovered values
    /// beside the true ones when known, and the units.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} samples at {:.3} Hz over {:.1} s; {} gaps ({} samples missing), {} duplicated stamps dropped",
            self.samples,
            self.rate,
            self.duration,
            self.gaps,
            self.missing_samples,
            self.duplicates
        )?;
        let taus = self.axes.first().map_or(0, |a| a.taus.len());
        writeln!(f, "{taus} averaging times per axis")?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<10} {:>14} {:>14} {:>9} {:>14}",
            "axis", "N (/√Hz)", "B", "τ_B (s)", "K (/s/√Hz)"
        )?;
        let rows = self.axes.iter().map(|a| (a.name.as_str(), &a.reading));
        let averages = [
            ("gyr avg", &self.gyroscope),
            ("acc avg", &self.accelerometer),
        ];
        for (name, r) in rows.chain(averages) {
            writeln!(
                f,
                "{:<10} {:>14.4e} {:>14.4e} {:>9.2} {:>14.4e}",
                name,
                r.white_noise,
                r.bias_instability,
                r.bias_instability_tau.unwrap_or(f64::NAN),
                r.random_walk
            )?;
        }
        if let Some(truth) = &self.truth {
            writeln!(f)?;
            writeln!(f, "recovered / true:")?;
            for (name, p, t) in [
                ("gyroscope", &self.gyroscope, &truth.gyroscope),
                ("accelerometer", &self.accelerometer, &truth.accelerometer),
            ] {
                let compare = |got: f64, truth: f64| {
                    format!(
                        "{got:.4e} / {truth:.4e} ({:+.1} %)",
                        100.0 * (got / truth - 1.0)
                    )
                };
                writeln!(
                    f,
                    "  {name:<14} N {}   B {}   K {}",
                    compare(p.white_noise, t.white_noise),
                    compare(p.bias_instability, t.bias_instability),
                    compare(p.random_walk, t.random_walk),
                )?;
            }
        }
        writeln!(f)?;
        write!(
            f,
            "units: gyroscope rad/s/√Hz, rad/s, rad/s²/√Hz; accelerometer m/s²/√Hz, m/s², m/s³/√Hz"
        )
    }
}
