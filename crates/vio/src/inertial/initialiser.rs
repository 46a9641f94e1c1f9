//! The IMU initialisation of a running map (ORB-SLAM3's `InitializeIMU` as local mapping calls
//! it): the IMU record that came with the keyframe requests, and an attempt on the map's
//! keyframes after each mapped keyframe until one is accepted. A refused window is no failure:
//! the next keyframe tries again with a longer one, and the map is never reset for it.

use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_preint::{ImuBias, ImuNoise, ImuSample, Preintegrated, PreintegrationParams};

use super::{
    InertialEstimate, InertialInitConfig, InertialKeyFrame, InertialWindow, MAX_TIME_OFFSET,
    Refusal, TimeOffsetEstimate, estimate_time_offset,
};
use crate::map::{KeyFrameId, Map};

/// Newest keyframes an attempt uses at most: more than ORB-SLAM3's initialisations need
/// (10–20), few enough that a run that is never excited (a long static start) keeps each
/// attempt cheap.
const MAX_WINDOW_KEYFRAMES: usize = 40;

/// An accepted initialisation.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ImuInitialisation {
    /// The newest keyframe's time when it was accepted, s.
    pub stamp: f64,
    /// The estimate: gravity direction, biases, velocities of `keyframes`.
    pub estimate: InertialEstimate,
    /// The keyframes of the window, oldest first (one velocity each in `estimate`).
    pub keyframes: Vec<KeyFrameId>,
    /// The camera–IMU time offset the window was integrated at (`t_imu = t_camera +
    /// offset`), when it was estimated; not kept in map files (a run re-estimates it).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub time_offset: Option<TimeOffsetEstimate>,
}

/// Where the IMU initialisation of a map stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ImuState {
    /// No IMU, or not initialised yet.
    #[default]
    NotInitialised,
    /// Gravity direction, velocities and biases estimated.
    Initialised,
}

/// The IMU record and the initialisation attempts on a map's keyframes.
#[derive(Debug)]
pub struct ImuInitialiser {
    params: PreintegrationParams,
    t_bc: Se3,
    config: InertialInitConfig,
    /// The samples in time order, from before the oldest keyframe an attempt may use on.
    samples: Vec<ImuSample>,
    attempts: usize,
    last_refusal: Option<String>,
    /// Whether the time offset is estimated, and the estimate so far.
    estimate_time_offset: bool,
    time_offset: Option<TimeOffsetEstimate>,
}

impl ImuInitialiser {
    /// Initialisation of an IMU with `params` (noise, gravity) at `T_bc` from the camera.
    pub fn new(params: PreintegrationParams, t_bc: Se3, config: InertialInitConfig) -> Self {
        Self {
            params,
            t_bc,
            config,
            samples: Vec::new(),
            attempts: 0,
            last_refusal: None,
            estimate_time_offset: false,
            time_offset: None,
        }
    }

    /// The same, estimating the camera–IMU time offset from the keyframes' rotations before
    /// each attempt ([`estimate_time_offset`]) and integrating at it.
    pub fn with_time_offset_estimation(mut self) -> Self {
        self.estimate_time_offset = true;
        self
    }

    /// The offset the IMU is integrated at, s: the estimate, or zero.
    fn offset(&self) -> f64 {
        self.time_offset.map_or(0.0, |o| o.seconds)
    }

    /// Appends `samples`; those not after the last one kept (repeated or out of order) are
    /// dropped, and their count returned.
    pub fn extend(&mut self, samples: &[ImuSample]) -> usize {
        let mut dropped = 0;
        for s in samples {
            let finite = s.t.is_finite() && s.gyro.iter().chain(&s.accel).all(|x| x.is_finite());
            if finite && self.samples.last().is_none_or(|last| s.t > last.t) {
                self.samples.push(*s);
            } else {
                dropped += 1;
            }
        }
        dropped
    }

    /// The IMU's noise and gravity magnitude.
    pub fn params(&self) -> &PreintegrationParams {
        &self.params
    }

    /// The IMU's noise.
    pub fn noise(&self) -> &ImuNoise {
        &self.params.noise
    }

    /// The camera in the IMU frame, `T_bc`.
    pub fn t_bc(&self) -> &Se3 {
        &self.t_bc
    }

    /// The IMU preintegrated from `t0` to `t1` (s) at `bias`, with gravity `gravity_w` (the
    /// world's, once the initialisation says where it is); `None` when the record does not
    /// cover the interval.
    pub fn preintegrate(
        &self,
        t0: f64,
        t1: f64,
        bias: ImuBias,
        gravity_w: Vector3<f64>,
    ) -> Option<Preintegrated> {
        let params = self.params.with_gravity(gravity_w);
        let mut pim = Preintegrated::new(params, bias);
        let offset = self.offset();
        pim.integrate_between(&self.samples, t0 + offset, t1 + offset)
            .ok()?;
        Some(pim)
    }

    /// Gravity in the world of an initialisation `init`: `R_wg · g_G`.
    pub fn gravity_in_world(&self, init: &ImuInitialisation) -> Vector3<f64> {
        init.estimate.r_wg.act(&self.params.gravity)
    }

    /// Attempts made so far.
    pub fn attempts(&self) -> usize {
        self.attempts
    }

    /// Why the last attempt was refused, if it was.
    pub fn last_refusal(&self) -> Option<&str> {
        self.last_refusal.as_deref()
    }

    /// One attempt on the newest keyframes of `map` (their poses fixed): the initialisation
    /// when accepted. Without enough keyframes or time yet, nothing is tried.
    pub fn attempt(&mut self, map: &Map) -> Option<ImuInitialisation> {
        let keyframes = newest_keyframes(map);
        let (first, last) = (keyframes.first()?.0, keyframes.last()?.0);
        if keyframes.len() < self.config.min_keyframes || last - first < self.config.min_span {
            return None;
        }
        self.forget_before(first - MAX_TIME_OFFSET);
        self.attempts += 1;
        self.estimate_offset(&keyframes);
        match self.solve(&keyframes) {
            Ok(estimate) => {
                self.last_refusal = None;
                Some(ImuInitialisation {
                    stamp: last,
                    estimate,
                    keyframes: keyframes.iter().map(|k| k.1).collect(),
                    time_offset: self.time_offset,
                })
            }
            Err(refusal) => {
                self.last_refusal = Some(refusal.to_string());
                None
            }
        }
    }

    /// The inertial-only estimate over `keyframes` (time, id, `T_wc`), from zero bias.
    fn solve(&self, keyframes: &[(f64, KeyFrameId, Se3)]) -> Result<InertialEstimate, Refusal> {
        let window: Vec<InertialKeyFrame> = keyframes
            .iter()
            .map(|(t, _, t_wc)| {
                InertialKeyFrame::from_camera_pose(t + self.offset(), t_wc, &self.t_bc)
            })
            .collect();
        let mut window =
            InertialWindow::preintegrate(window, &self.samples, self.params, ImuBias::zero())?;
        super::initialise(&mut window, &self.config)
    }

    /// After the initialisation: the time offset estimated anew over the newest keyframes of
    /// `map` (when it is estimated and the estimate is accepted; the map should keep it).
    pub fn refine_time_offset(&mut self, map: &Map) -> Option<TimeOffsetEstimate> {
        let before = self.time_offset;
        self.estimate_offset(&newest_keyframes(map));
        (self.time_offset != before)
            .then_some(self.time_offset)
            .flatten()
    }

    /// The oldest keyframe time the time offset's estimate uses, s (its samples must be kept
    /// from there on); `None` when the offset is not estimated.
    pub fn time_offset_window_start(&self, map: &Map) -> Option<f64> {
        self.estimate_time_offset
            .then(|| newest_keyframes(map).first().map(|k| k.0 - MAX_TIME_OFFSET))
            .flatten()
    }

    /// The time offset from the rotations of `keyframes` (time, id, `T_wc`), when it is
    /// estimated and the estimate is accepted; else the previous one stays.
    fn estimate_offset(&mut self, keyframes: &[(f64, KeyFrameId, Se3)]) {
        if !self.estimate_time_offset {
            return;
        }
        let rotations: Vec<(f64, So3)> = keyframes.iter().map(|k| (k.0, k.2.rotation)).collect();
        let r_bc = self.t_bc.rotation;
        let found = estimate_time_offset(
            &rotations,
            &self.samples,
            self.params,
            &r_bc,
            MAX_TIME_OFFSET,
        );
        self.time_offset = found.or(self.time_offset);
    }

    /// Drops the samples before time `t` but the last one (which the interval from `t` on
    /// interpolates from): what no attempt or bundle adjustment reaches any more.
    pub fn forget_before(&mut self, t: f64) {
        let before = self.samples.partition_point(|s| s.t < t);
        self.samples.drain(..before.saturating_sub(1));
    }
}

/// The newest [`MAX_WINDOW_KEYFRAMES`] keyframes of `map` (time, id, `T_wc`), oldest first.
fn newest_keyframes(map: &Map) -> Vec<(f64, KeyFrameId, Se3)> {
    let mut keyframes: Vec<(f64, KeyFrameId, Se3)> = map
        .keyframes()
        .map(|k| (k.frame().stamp, k.id(), k.t_cw().inverse()))
        .collect();
    keyframes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let skip = keyframes.len().saturating_sub(MAX_WINDOW_KEYFRAMES);
    keyframes.drain(..skip);
    keyframes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn initialiser() -> ImuInitialiser {
        let noise = ImuNoise {
            gyro_noise_density: 1.7e-4,
            accel_noise_density: 2.0e-3,
            gyro_random_walk: 1.9e-5,
            accel_random_walk: 3.0e-3,
        };
        ImuInitialiser::new(
            PreintegrationParams::new(noise),
            Se3::identity(),
            InertialInitConfig::stereo(),
        )
    }

    #[test]
    fn samples_out_of_order_repeated_or_not_finite_are_dropped() {
        let mut init = initialiser();
        let at = |t: f64| ImuSample::new(t, Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81));
        let mut nan = at(0.4);
        nan.accel.x = f64::NAN;
        let dropped = init.extend(&[at(0.1), at(0.2), at(0.2), at(0.15), nan, at(0.3)]);
        assert_eq!(dropped, 3);
        let stamps: Vec<f64> = init.samples.iter().map(|s| s.t).collect();
        assert_eq!(stamps, [0.1, 0.2, 0.3]);
        init.forget_before(0.25);
        let stamps: Vec<f64> = init.samples.iter().map(|s| s.t).collect();
        assert_eq!(
            stamps,
            [0.2, 0.3],
            "the sample before t stays for interpolation"
        );
    }

    #[test]
    fn no_attempt_before_the_map_spans_enough_keyframes_and_time() {
        let mut init = initialiser();
        assert!(init.attempt(&Map::new()).is_none());
        assert_eq!(init.attempts(), 0);
    }
}
