//! A six-axis IMU record and the check of its timestamps.

use nalgebra::Vector3;
use slam_preint::ImuSample;

use crate::error::{Error, Result};

/// The six axes, in the order of EuRoC's csv: gyroscope x y z, then accelerometer x y z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Axis {
    /// Gyroscope x, rad/s.
    GyrX,
    /// Gyroscope y, rad/s.
    GyrY,
    /// Gyroscope z, rad/s.
    GyrZ,
    /// Accelerometer x, m/s².
    AccX,
    /// Accelerometer y, m/s².
    AccY,
    /// Accelerometer z, m/s².
    AccZ,
}

/// Which sensor an axis belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Sensor {
    /// Angular rate, rad/s.
    Gyroscope,
    /// Specific force, m/s².
    Accelerometer,
}

impl Axis {
    /// All axes in record order.
    pub const ALL: [Axis; 6] = [
        Axis::GyrX,
        Axis::GyrY,
        Axis::GyrZ,
        Axis::AccX,
        Axis::AccY,
        Axis::AccZ,
    ];

    /// imu_utils' name: `gyr_x` … `acc_z`.
    pub fn name(self) -> &'static str {
        ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"][self.index()]
    }

    /// Position in [`Axis::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The sensor of this axis.
    pub fn sensor(self) -> Sensor {
        if self.index() < 3 {
            Sensor::Gyroscope
        } else {
            Sensor::Accelerometer
        }
    }
}

/// A record of IMU samples: timestamps in seconds and one column per axis (rad/s, m/s²).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuRecord {
    stamps: Vec<f64>,
    axes: [Vec<f64>; 6],
    /// Timestamps that repeated the previous one; their samples were dropped.
    duplicates: Vec<f64>,
}

impl ImuRecord {
    /// An empty record.
    pub fn new() -> Self {
        Self::default()
    }

    /// A record from strictly increasing stamps and equally long columns (the simulator's).
    pub(crate) fn from_columns(stamps: Vec<f64>, axes: [Vec<f64>; 6]) -> Self {
        debug_assert!(axes.iter().all(|a| a.len() == stamps.len()));
        debug_assert!(stamps.windows(2).all(|w| w[0] < w[1]));
        Self {
            stamps,
            axes,
            duplicates: Vec::new(),
        }
    }

    /// A record of `samples` in time order, each pushed as by [`ImuRecord::push`]: repeated
    /// stamps are dropped and remembered, an earlier or non-finite stamp is an error naming the
    /// sample's index.
    pub fn from_samples(samples: &[ImuSample]) -> Result<Self> {
        let mut record = Self::default();
        record.stamps.reserve(samples.len());
        for column in &mut record.axes {
            column.reserve(samples.len());
        }
        for sample in samples {
            record.push(sample)?;
        }
        Ok(record)
    }

    /// Appends a sample. A stamp equal to the previous one is a duplicate: the sample is
    /// dropped and the stamp remembered (see [`ImuRecord::duplicates`]). An earlier or
    /// non-finite stamp is an error.
    pub fn push(&mut self, sample: &ImuSample) -> Result<()> {
        let stamp = sample.t;
        if let Some(&previous) = self.stamps.last() {
            if stamp == previous {
                self.duplicates.push(stamp);
                return Ok(());
            }
            if stamp.partial_cmp(&previous) != Some(std::cmp::Ordering::Greater) {
                return Err(Error::OutOfOrder {
                    index: self.stamps.len(),
                    stamp,
                    previous,
                });
            }
        } else if !stamp.is_finite() {
            return Err(Error::OutOfOrder {
                index: 0,
                stamp,
                previous: f64::NEG_INFINITY,
            });
        }
        self.stamps.push(stamp);
        let values = sample.gyro.iter().chain(sample.accel.iter());
        for (column, &value) in self.axes.iter_mut().zip(values) {
            column.push(value);
        }
        Ok(())
    }

    /// The sample at `index` (in `0..len()`); `None` beyond the end.
    pub fn sample(&self, index: usize) -> Option<ImuSample> {
        let t = *self.stamps.get(index)?;
        let value = |axis: Axis| self.axes[axis.index()][index];
        Some(ImuSample::new(
            t,
            Vector3::new(value(Axis::GyrX), value(Axis::GyrY), value(Axis::GyrZ)),
            Vector3::new(value(Axis::AccX), value(Axis::AccY), value(Axis::AccZ)),
        ))
    }

    /// Number of samples kept.
    pub fn len(&self) -> usize {
        self.stamps.len()
    }

    /// Whether the record has no sample.
    pub fn is_empty(&self) -> bool {
        self.stamps.is_empty()
    }

    /// Timestamps in seconds.
    pub fn stamps(&self) -> &[f64] {
        &self.stamps
    }

    /// The samples of one axis.
    pub fn axis(&self, axis: Axis) -> &[f64] {
        &self.axes[axis.index()]
    }

    /// Stamps whose samples were dropped as duplicates.
    pub fn duplicates(&self) -> &[f64] {
        &self.duplicates
    }

    /// The sampling rate and the gaps of the record; `None` for fewer than two samples.
    pub fn timing(&self) -> Option<Timing> {
        Timing::of(&self.stamps, self.duplicates.len())
    }
}

/// A stretch with no samples: the time step before the sample at `at` was longer than 1.5
/// nominal periods.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Gap {
    /// Stamp (s) of the last sample before the gap.
    pub at: f64,
    /// Time step (s) across the gap.
    pub seconds: f64,
    /// Samples missing at the nominal rate.
    pub missing: usize,
}

/// Sampling rate and gaps of a record.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Timing {
    /// Nominal rate (Hz): the inverse of the median time step (of 10 001 steps spread over the
    /// record when it is longer), robust to gaps and jitter.
    pub rate: f64,
    /// Duration (s) from the first to the last stamp.
    pub duration: f64,
    /// The gaps, in time order.
    pub gaps: Vec<Gap>,
    /// How many duplicated stamps were dropped.
    pub duplicates: usize,
}

/// Steps looked at for the nominal period.
const MEDIAN_SAMPLE: usize = 10_001;

impl Timing {
    fn of(stamps: &[f64], duplicates: usize) -> Option<Timing> {
        if stamps.len() < 2 {
            return None;
        }
        // The median of at most MEDIAN_SAMPLE steps spread over the record: as robust to gaps
        // and jitter as the full median, without sorting millions of steps.
        let stride = (stamps.len() - 1).div_ceil(MEDIAN_SAMPLE).max(1);
        let mut steps: Vec<f64> = stamps
            .windows(2)
            .step_by(stride)
            .map(|w| w[1] - w[0])
            .collect();
        let middle = steps.len() / 2;
        let period = *steps.select_nth_unstable_by(middle, f64::total_cmp).1;
        let gaps = stamps
            .windows(2)
            .filter(|w| w[1] - w[0] > 1.5 * period)
            .map(|w| {
                let seconds = w[1] - w[0];
                Gap {
                    at: w[0],
                    seconds,
                    missing: ((seconds / period).round() as usize).saturating_sub(1),
                }
            })
            .collect();
        Some(Timing {
            rate: 1.0 / period,
            duration: stamps[stamps.len() - 1] - stamps[0],
            gaps,
            duplicates,
        })
    }

    /// Samples missing in the gaps.
    pub fn missing_samples(&self) -> usize {
        self.gaps.iter().map(|g| g.missing).sum()
    }

    /// Fraction of the record's nominal samples that are missing.
    pub fn missing_fraction(&self) -> f64 {
        let nominal = self.duration * self.rate + 1.0;
        self.missing_samples() as f64 / nominal
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, value: f64) -> ImuSample {
        ImuSample::new(t, Vector3::repeat(value), Vector3::repeat(value))
    }

    #[test]
    fn gaps_and_duplicates_are_found() {
        let mut record = ImuRecord::new();
        let mut t = 0.0;
        for k in 0..100 {
            record.push(&sample(t, k as f64)).unwrap();
            if k == 10 {
                record.push(&sample(t, -1.0)).unwrap(); // duplicate
            }
            t += if k == 50 { 0.05 } else { 0.005 }; // 9 samples missing after k = 50
        }
        assert_eq!(record.len(), 100);
        assert_eq!(record.duplicates().len(), 1);
        assert!(!record.axis(Axis::AccZ).contains(&-1.0));
        let timing = record.timing().unwrap();
        assert!((timing.rate - 200.0).abs() < 1e-6);
        assert_eq!(timing.gaps.len(), 1);
        assert_eq!(timing.gaps[0].missing, 9);
        assert!((timing.gaps[0].at - 0.25).abs() < 1e-9);
        assert_eq!(timing.duplicates, 1);
        assert!((timing.missing_fraction() - 9.0 / 109.0).abs() < 1e-6);
    }

    #[test]
    fn out_of_order_and_nan_stamps_are_errors() {
        let mut record = ImuRecord::new();
        record.push(&sample(1.0, 0.0)).unwrap();
        assert!(matches!(
            record.push(&sample(0.5, 0.0)),
            Err(Error::OutOfOrder { index: 1, .. })
        ));
        assert!(matches!(
            record.push(&sample(f64::NAN, 0.0)),
            Err(Error::OutOfOrder { .. })
        ));
        assert!(ImuRecord::new().push(&sample(f64::NAN, 0.0)).is_err());
        assert!(record.timing().is_none());
        let backwards = [sample(0.0, 0.0), sample(0.005, 0.0), sample(0.001, 0.0)];
        assert!(matches!(
            ImuRecord::from_samples(&backwards),
            Err(Error::OutOfOrder { index: 2, .. })
        ));
    }

    #[test]
    fn samples_go_in_and_come_out_unchanged() {
        let samples: Vec<ImuSample> = (0..5)
            .map(|k| {
                let t = k as f64 * 0.005;
                ImuSample::new(
                    t,
                    Vector3::new(t, 2.0, 3.0),
                    Vector3::new(4.0, 5.0, 6.0 + t),
                )
            })
            .collect();
        let mut with_repeat = samples.clone();
        with_repeat.insert(3, sample(samples[2].t, 9.0));
        let record = ImuRecord::from_samples(&with_repeat).unwrap();
        assert_eq!(record.duplicates(), &[samples[2].t]);
        let back: Vec<ImuSample> = (0..record.len()).filter_map(|k| record.sample(k)).collect();
        assert_eq!(back, samples);
        assert_eq!(record.axis(Axis::AccZ)[4], 6.02);
        assert!(record.sample(5).is_none());
    }
}
