//! The GPS fallback of a system (the thesis's, without its map reset): while vision tracks,
//! each validated fix is paired with the tracked antenna position; when vision loses the
//! frames and the pairs make `T_wo` (the ENU frame in the SLAM world) observable, slam-gnss's
//! GPS/IMU filter starts from the last vision-tracked body state and gives each frame its
//! pose and covariance until vision tracks again. Its pose is also the tracker's prior for
//! the frame ([`slam_vio::Tracker::set_pose_prior`]), so vision returns into the same map:
//! relocalised in it, or continued at the GPS pose where the place was never mapped.
//!
//! Both GPS and the filter need gravity in the SLAM world (a stereo map's world is its first
//! camera frame): the map's IMU initialisation's when it has one; else (a drive that turns
//! about the vertical only does not pass the initialisation's 0.15° test) the direction that
//! closes `v(t₁) − v(t₀) = Σ R_wb f dt + g (t₁ − t₀)` over the tracked stretch, the
//! velocities from the vision poses and the accelerometer's specific forces rotated by them
//! (the horizontal accelerometer bias, turned with the heading, mostly averages out). In that
//! gravity-aligned frame `T_wo` is slam-gnss's 4-DoF fit (yaw and translation). Likewise the
//! filter starts from the map's biases, else from the gyroscope bias that makes the gyro's
//! rotations between the tracked frames the vision's (a simulated EuRoC-sized 0.08 rad/s left
//! at zero turns the heading 45° over a 10 s outage) and a zero accelerometer bias.

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};
use slam_gnss::eskf::Covariance6;
use slam_gnss::{
    Aligner, AlignmentConfig, AlignmentPair, EnuPosition, FallbackFilter, FilterConfig, GnssFix,
    GpsFallback, InitialSigmas, LocalFrame, ValidationConfig, Validator,
};
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_preint::{ImuBias, ImuNoise, ImuSample, NavState};
use slam_vio::Map;

use super::input::Stamps;
use crate::error::{Error, Result};

/// The tracked poses a velocity is fitted over, s (a quadratic through three of them).
const VELOCITY_WINDOW: f64 = 0.5;

/// The shortest tracked stretch gravity and the gyroscope bias are estimated over, s.
const MIN_GRAVITY_SPAN: f64 = 5.0;

/// The longest gap between a fix and the tracked frame its antenna position is interpolated
/// from, s (a few frames).
pub(super) const MAX_PAIRING_GAP: f64 = 0.2;

/// The GPS fallback's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct GpsSettings {
    /// The GPS antenna in the body (IMU) frame, m.
    pub lever_arm: Vector3<f64>,
    /// The fixes' validation (reference, gates).
    pub validation: ValidationConfig,
    /// The fit of `T_wo` in the gravity-aligned frame over the recent pairs (and the tracked
    /// stretch gravity is estimated over: its `window`).
    pub alignment: AlignmentConfig,
}

impl GpsSettings {
    /// slam-gnss's validation and its 4-DoF `T_wo` over the last 30 s (short enough that the
    /// map's drift stays small over it), for an antenna at `lever_arm`.
    pub fn new(lever_arm: Vector3<f64>) -> Self {
        Self {
            lever_arm,
            validation: ValidationConfig::default(),
            alignment: AlignmentConfig {
                window: 30.0,
                ..AlignmentConfig::default()
            },
        }
    }
}

/// The GPS input of a system and its fallback (module docs).
#[derive(Debug)]
pub(crate) struct GpsInput {
    settings: GpsSettings,
    stamps: Stamps,
    /// Fixes given and not yet used, oldest first.
    pending: VecDeque<GnssFix>,
    validator: Validator,
    /// Validated fixes paired with the tracked antenna position in W, over the alignment
    /// window.
    pairs: VecDeque<AlignmentPair>,
    /// Every fix validated while vision tracked (its stamp, ENU position and covariance): the
    /// global fusion's ([`super::fusion`]).
    validated: Vec<(f64, EnuPosition)>,
    /// The camera in the body frame.
    t_bc: Se3,
    noise: ImuNoise,
    /// Gravity's magnitude, m/s².
    gravity: f64,
    /// IMU samples since the oldest of `tracked` (and, while the fallback runs, those it has
    /// not taken yet).
    imu: VecDeque<ImuSample>,
    /// The body poses `T_wb` of the vision-tracked frames of the current stretch over the
    /// alignment window, oldest first.
    tracked: VecDeque<(f64, Se3)>,
    /// The map's loop corrections `T_wo` was aligned under.
    corrections: u64,
    fallback: Option<GpsFallback>,
}

/// What the global fusion takes of the GPS input ([`GpsInput::into_fusion_input`]).
#[derive(Debug)]
pub(crate) struct FusionInput {
    /// The ENU frame O.
    pub frame: LocalFrame,
    /// The gravity-aligned frame in W, when known.
    pub r_wg: Option<So3>,
    /// The antenna in the body, m.
    pub lever_arm: Vector3<f64>,
    /// The fixes validated while vision tracked: stamp, ENU position and covariance.
    pub fixes: Vec<(f64, EnuPosition)>,
    /// The 4-DoF fit's settings.
    pub alignment: AlignmentConfig,
}

/// A frame's pose from the fallback.
#[derive(Debug, Clone, Copy)]
pub(crate) struct GpsPose {
    /// The camera pose `T_cw`.
    pub t_cw: Se3,
    /// The body pose's `[δθ, δp]` covariance.
    pub covariance: Covariance6,
}

impl GpsInput {
    /// No fixes yet, for a rig with the camera at `t_bc` in the body and an IMU of `noise`
    /// under gravity of magnitude `gravity`.
    pub(crate) fn new(settings: GpsSettings, t_bc: Se3, noise: ImuNoise, gravity: f64) -> Self {
        Self {
            validator: Validator::new(settings.validation.clone()),
            pairs: VecDeque::new(),
            validated: Vec::new(),
            settings,
            stamps: Stamps::new("GPS fix"),
            pending: VecDeque::new(),
            t_bc,
            noise,
            gravity,
            imu: VecDeque::new(),
            tracked: VecDeque::new(),
            corrections: 0,
            fallback: None,
        }
    }

    /// Takes `fix` (its stamp on the frames' clock) if it comes after the last one: held
    /// until the first frame after it.
    pub(crate) fn push(&mut self, fix: GnssFix) -> Result<()> {
        self.stamps.check(fix.t)?;
        let p = &fix.position;
        if ![p.latitude, p.longitude, p.altitude]
            .iter()
            .all(|x| x.is_finite())
        {
            return Err(Error::Input(format!(
                "GPS fix at {} s: position {p:?} not finite",
                fix.t
            )));
        }
        self.stamps.accept(fix.t);
        self.pending.push_back(fix);
        Ok(())
    }

    /// Takes the IMU samples a frame comes after (in time order).
    pub(crate) fn push_imu(&mut self, sample: ImuSample) {
        self.imu.push_back(sample);
    }

    /// The fallback's camera pose `T_cw` for a frame at `t` (fixes and IMU samples up to it
    /// used), when it carries the frames: the tracker's prior.
    pub(crate) fn predict(&mut self, t: f64) -> Result<Option<Se3>> {
        if self.fallback.is_none() {
            return Ok(None);
        }
        self.run_fallback(t)?;
        Ok(self.fallback.as_ref().map(|f| f.t_wc(&self.t_bc).inverse()))
    }

    /// After the frame at `t`: vision tracked it at `t_cw` (`Some`), the fixes up to it pair
    /// with its antenna position and the fallback ends; or vision did not, and the fallback
    /// (started now if `T_wo` is known) gives its pose. An error for IMU samples or fixes the
    /// filter refuses.
    pub(crate) fn after_frame(
        &mut self,
        t: f64,
        vision_t_cw: Option<Se3>,
        map: &Map,
    ) -> Result<Option<GpsPose>> {
        if map.corrections() != self.corrections {
            // A loop correction moved the map under the pairs and the tracked stretch.
            self.corrections = map.corrections();
            self.pairs.clear();
            self.tracked.clear();
        }
        match vision_t_cw {
            Some(t_cw) => {
                if let Some(fallback) = self.fallback.take() {
                    self.validator = fallback.validator().clone();
                }
                let t_wb = t_cw.inverse().compose(&self.t_bc.inverse());
                if self
                    .tracked
                    .back()
                    .is_some_and(|(s, _)| t - s > MAX_PAIRING_GAP)
                {
                    // A new stretch: gravity is integrated over one without gaps.
                    self.tracked.clear();
                }
                self.tracked.push_back((t, t_wb));
                let window = self.settings.alignment.window;
                while self.tracked.front().is_some_and(|(s, _)| *s < t - window) {
                    self.tracked.pop_front();
                }
                let oldest = self.tracked.front().map_or(t, |(s, _)| *s);
                while self.imu.front().is_some_and(|s| s.t < oldest) {
                    self.imu.pop_front();
                }
                while self.pairs.front().is_some_and(|p| p.t < t - window) {
                    self.pairs.pop_front();
                }
                self.pair_fixes(t);
                Ok(None)
            }
            None => {
                if self.fallback.is_none() {
                    self.start(map)?;
                }
                if self.fallback.is_none() {
                    // Nothing to use them with until vision tracks again: forgotten.
                    self.pending.retain(|f| f.t > t);
                    self.imu.retain(|s| s.t > t);
                    return Ok(None);
                }
                self.run_fallback(t)?;
                Ok(self.fallback.as_ref().map(|f| GpsPose {
                    t_cw: f.t_wc(&self.t_bc).inverse(),
                    covariance: f.estimate().covariance,
                }))
            }
        }
    }

    /// What the global fusion over `map` (the active one) needs at the end: the ENU frame O
    /// (none before the validator set its reference), the antenna in the body, the fixes
    /// validated while vision tracked, gravity in W when known (module docs), the alignment's
    /// settings.
    pub(crate) fn into_fusion_input(self, map: &Map) -> Option<FusionInput> {
        let frame = *match &self.fallback {
            Some(fallback) => fallback.validator().frame(),
            None => self.validator.frame(),
        }?;
        Some(FusionInput {
            frame,
            r_wg: self.r_wg(map),
            lever_arm: self.settings.lever_arm,
            fixes: self.validated,
            alignment: self.settings.alignment,
        })
    }

    /// Validates the fixes up to `t` and pairs each with the antenna position interpolated
    /// between the two tracked frames around it.
    fn pair_fixes(&mut self, t: f64) {
        while let Some(fix) = self.pending.front().copied().filter(|f| f.t <= t) {
            self.pending.pop_front();
            let Ok(valid) = self.validator.check(&fix, None) else {
                continue;
            };
            self.validated.push((fix.t, valid.position));
            let Some(t_wb) = self.interpolated(fix.t) else {
                continue;
            };
            // The 4-DoF fit weighs the horizontal error.
            let sigma2 = valid.position.covariance[(0, 0)];
            self.pairs.push_back(AlignmentPair {
                t: fix.t,
                slam: t_wb.translation + t_wb.rotation.act(&self.settings.lever_arm),
                enu: valid.position.enu,
                weight: sigma2.recip(),
            });
        }
    }

    /// The body pose at `t` between two tracked frames at most [`MAX_PAIRING_GAP`] apart.
    fn interpolated(&self, t: f64) -> Option<Se3> {
        let after = self.tracked.iter().position(|(s, _)| *s >= t)?;
        let (t1, t_wb1) = self.tracked[after];
        let (t0, t_wb0) = match after.checked_sub(1) {
            Some(before) => self.tracked[before],
            None => (t1, t_wb1),
        };
        if t1 - t0 > MAX_PAIRING_GAP || t1 - t > MAX_PAIRING_GAP {
            return None;
        }
        Some(between(
            &t_wb0,
            &t_wb1,
            if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 },
        ))
    }

    /// `R_wg`, the gravity-aligned frame G (z up) in W: the map's IMU initialisation's, else
    /// estimated over the tracked stretch (module docs) when it spans
    /// [`MIN_GRAVITY_SPAN`].
    fn r_wg(&self, map: &Map) -> Option<So3> {
        if let Some(init) = map.imu_initialisation() {
            return Some(init.estimate.r_wg);
        }
        let (&(t0, _), &(t1, _)) = (self.tracked.front()?, self.tracked.back()?);
        if t1 - t0 < MIN_GRAVITY_SPAN {
            return None;
        }
        let tracked: Vec<(f64, Se3)> = self.tracked.iter().copied().collect();
        let head = tracked.partition_point(|(s, _)| *s <= t0 + VELOCITY_WINDOW);
        let tail = tracked.partition_point(|(s, _)| *s < t1 - VELOCITY_WINDOW);
        let v0 = velocity(&tracked[..head], t0)?;
        let v1 = velocity(&tracked[tail..], t1)?;
        // Σ R_wb f dt over [t0, t1], each reading held to the next sample.
        let mut specific = Vector3::zeros();
        let mut frame = 0;
        let samples: Vec<&ImuSample> = self.imu.iter().filter(|s| s.t < t1).collect();
        for (k, sample) in samples.iter().enumerate() {
            let from = sample.t.max(t0);
            let to = samples.get(k + 1).map_or(t1, |next| next.t.min(t1));
            if to <= from {
                continue;
            }
            while frame + 2 < tracked.len() && tracked[frame + 1].0 <= from {
                frame += 1;
            }
            let ((ta, a), (tb, b)) = (tracked[frame], tracked[frame + 1]);
            let r_wb = between(&a, &b, ((from - ta) / (tb - ta)).clamp(0.0, 1.0)).rotation;
            specific += r_wb.act(&sample.accel) * (to - from);
        }
        let g_w = (v1 - v0 - specific) / (t1 - t0);
        let down = UnitQuaternion::rotation_between(&-Vector3::z(), &g_w)?;
        Some(So3::from_quaternion(down))
    }

    /// The gyroscope bias over the tracked stretch, rad/s: between each two tracked frames the
    /// gyro's rotation (at zero bias) misses the vision's by about `Exp(−b_g Δt)`, summed over
    /// the stretch; `None` for a stretch shorter than [`MIN_GRAVITY_SPAN`].
    fn gyro_bias(&self) -> Option<Vector3<f64>> {
        let (&(t0, _), &(t1, _)) = (self.tracked.front()?, self.tracked.back()?);
        if t1 - t0 < MIN_GRAVITY_SPAN {
            return None;
        }
        let samples: Vec<&ImuSample> = self.imu.iter().collect();
        let (mut missed, mut span, mut k) = (Vector3::zeros(), 0.0, 0);
        for (&(ta, a), &(tb, b)) in self.tracked.iter().zip(self.tracked.iter().skip(1)) {
            while k + 1 < samples.len() && samples[k + 1].t <= ta {
                k += 1;
            }
            let mut gyro = So3::identity();
            let mut j = k;
            while j < samples.len() && samples[j].t < tb {
                let from = samples[j].t.max(ta);
                let to = samples.get(j + 1).map_or(tb, |next| next.t.min(tb));
                if to > from {
                    gyro = gyro.compose(&So3::exp(&(samples[j].gyro * (to - from))));
                }
                j += 1;
            }
            let vision = a.rotation.inverse().compose(&b.rotation);
            missed += gyro.inverse().compose(&vision).log();
            span += tb - ta;
        }
        (span > 0.0).then(|| -missed / span)
    }

    /// Starts the filter at the last tracked frame when gravity is known and `T_wo` observable:
    /// the pose from vision, the velocity from a quadratic through the last tracked
    /// positions, the biases of the map's newest keyframe with an inertial state (zero before
    /// the IMU initialisation).
    fn start(&mut self, map: &Map) -> Result<()> {
        let Some(&(t0, t_wb)) = self.tracked.back() else {
            return Ok(());
        };
        let tracked: Vec<(f64, Se3)> = self.tracked.iter().copied().collect();
        let recent = tracked.partition_point(|(s, _)| *s < t0 - VELOCITY_WINDOW);
        let (Some(r_wg), Some(velocity)) = (self.r_wg(map), velocity(&tracked[recent..], t0))
        else {
            return Ok(());
        };
        let mut aligner = Aligner::new(self.settings.alignment.clone());
        for pair in &self.pairs {
            aligner.push(AlignmentPair {
                slam: r_wg.inverse_act(&pair.slam),
                ..*pair
            })?;
        }
        let Some(alignment) = aligner.estimate().ok().filter(|a| a.observable) else {
            return Ok(());
        };
        let t_wo = Se3::new(r_wg, Vector3::zeros()).compose(&alignment.t_wo);
        let gravity = r_wg.act(&Vector3::new(0.0, 0.0, -self.gravity));
        let (bias, sigmas) = match map.imu_initialisation() {
            Some(init) => {
                let bias = map
                    .keyframes()
                    .filter_map(|k| Some((k.stamp(), k.imu()?.bias)))
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map_or(init.estimate.bias, |(_, b)| b);
                (bias, InitialSigmas::default())
            }
            None => (
                ImuBias::new(
                    self.gyro_bias().unwrap_or_else(Vector3::zeros),
                    Vector3::zeros(),
                ),
                // The accelerometer bias not estimated: the size EuRoC's shows.
                InitialSigmas {
                    accel_bias: 0.1,
                    velocity: 0.1,
                    ..InitialSigmas::default()
                },
            ),
        };
        let config = FilterConfig {
            noise: self.noise,
            gravity,
            lever_arm: self.settings.lever_arm,
            alignment_sigma: alignment.translation_sigma.max(0.1),
            ..FilterConfig::new(t_wo)
        };
        let state = NavState::new(t_wb.rotation, t_wb.translation, velocity);
        let filter = FallbackFilter::new(config, t0, state, bias, sigmas.covariance())?;
        let mut fallback = GpsFallback::new(self.validator.clone(), filter)?;
        // The reading of the sample before the start holds from it on.
        let mut held = None;
        while let Some(sample) = self.imu.front().copied().filter(|s| s.t < t0) {
            self.imu.pop_front();
            held = Some(sample);
        }
        if let Some(sample) = held {
            fallback.imu(&ImuSample { t: t0, ..sample })?;
        }
        // Fixes up to the last tracked frame were paired; those after it the filter takes.
        while self.pending.front().is_some_and(|f| f.t <= t0) {
            self.pending.pop_front();
        }
        self.fallback = Some(fallback);
        Ok(())
    }

    /// Feeds the filter the IMU samples and fixes up to `t` in time order.
    fn run_fallback(&mut self, t: f64) -> Result<()> {
        let Some(fallback) = self.fallback.as_mut() else {
            return Ok(());
        };
        loop {
            let sample = self.imu.front().copied().filter(|s| s.t <= t);
            let fix = self.pending.front().copied().filter(|f| f.t <= t);
            match (sample, fix) {
                (_, Some(fix)) if sample.is_none_or(|s| fix.t <= s.t) => {
                    self.pending.pop_front();
                    fallback.gps(&fix)?;
                }
                (Some(sample), _) => {
                    self.imu.pop_front();
                    fallback.imu(&sample)?;
                }
                _ => return Ok(()),
            }
        }
    }
}

/// The pose a fraction `s` of the way from `a` to `b` (on the manifold).
pub(super) fn between(a: &Se3, b: &Se3, s: f64) -> Se3 {
    a.compose(&Se3::exp(&(a.inverse().compose(b).log() * s)))
}

/// The velocity at `t`, m/s: the derivative of the quadratic through the first, middle and
/// last of `poses` (stamped body poses, oldest first); `None` for fewer than three distinct
/// stamps.
fn velocity(poses: &[(f64, Se3)], t: f64) -> Option<Vector3<f64>> {
    let n = poses.len();
    if n < 3 {
        return None;
    }
    let [(t0, p0), (t1, p1), (t2, p2)] =
        [poses[0], poses[n / 2], poses[n - 1]].map(|(s, pose)| (s, pose.translation));
    if !(t0 < t1 && t1 < t2) {
        return None;
    }
    // Lagrange's basis polynomials, differentiated.
    let d0 = ((t - t1) + (t - t2)) / ((t0 - t1) * (t0 - t2));
    let d1 = ((t - t0) + (t - t2)) / ((t1 - t0) * (t1 - t2));
    let d2 = ((t - t0) + (t - t1)) / ((t2 - t0) * (t2 - t1));
    Some(p0 * d0 + p1 * d1 + p2 * d2)
}
