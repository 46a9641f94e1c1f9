//! The keyframes of an inertial initialisation: fixed poses (the visual estimate, up to scale
//! for monocular) and the IMU preintegrated between consecutive ones.

use crate::inertial::Refusal;
use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_preint::{ImuBias, ImuSample, Preintegrated, PreintegrationParams};

/// A keyframe's body pose with its position split into the part the visual estimate knows up
/// to scale and the metric part: `p_wb(s) = s · scaled + metric`.
///
/// A monocular map knows the camera positions `p_wc` up to scale while the lever arm from the
/// camera to the IMU is metric (`T_bc` is calibrated), so `p_wb = s·p_wc + R_wc·p_cb`;
/// ORB-SLAM3 scales the whole body position instead, which is exact only for stereo/RGB-D.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertialKeyFrame {
    t: f64,
    rotation: So3,
    scaled: Vector3<f64>,
    metric: Vector3<f64>,
}

impl InertialKeyFrame {
    /// A keyframe at time `t` (s) with the body pose `T_wb`, its position scaled as a whole.
    pub fn from_body_pose(t: f64, t_wb: &Se3) -> Self {
        Self {
            t,
            rotation: t_wb.rotation,
            scaled: t_wb.translation,
            metric: Vector3::zeros(),
        }
    }

    /// A keyframe at time `t` (s) with the camera pose `T_wc` (translation up to scale) and the
    /// calibrated camera-to-body transform `T_bc`.
    pub fn from_camera_pose(t: f64, t_wc: &Se3, t_bc: &Se3) -> Self {
        let t_cb = t_bc.inverse();
        Self {
            t,
            rotation: t_wc.rotation.compose(&t_cb.rotation),
            scaled: t_wc.translation,
            metric: t_wc.rotation.act(&t_cb.translation),
        }
    }

    /// Time, s.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// `R_wb`.
    pub fn rotation(&self) -> So3 {
        self.rotation
    }

    /// The part of the body position known up to scale.
    pub fn scaled_position(&self) -> Vector3<f64> {
        self.scaled
    }

    /// The metric part of the body position.
    pub fn metric_position(&self) -> Vector3<f64> {
        self.metric
    }

    /// The body position at scale `s`: `s · scaled + metric`.
    pub fn position(&self, s: f64) -> Vector3<f64> {
        self.scaled * s + self.metric
    }

    /// The body pose `T_wb` at scale `s`.
    pub fn t_wb(&self, s: f64) -> Se3 {
        Se3::new(self.rotation, self.position(s))
    }

    fn is_finite(&self) -> bool {
        self.t.is_finite()
            && self
                .rotation
                .quaternion()
                .coords
                .iter()
                .all(|x| x.is_finite())
            && self
                .scaled
                .iter()
                .chain(self.metric.iter())
                .all(|x| x.is_finite())
    }
}

/// Keyframes in time order and, between each consecutive pair, the preintegrated IMU.
#[derive(Debug, Clone)]
pub struct InertialWindow {
    keyframes: Vec<InertialKeyFrame>,
    preintegrations: Vec<Preintegrated>,
}

impl InertialWindow {
    /// A window from keyframes and the `keyframes.len() − 1` preintegrations between them.
    /// Refuses ([`Refusal::InvalidWindow`]) unordered times, non-finite poses, a wrong count,
    /// or a preintegration whose duration is not its keyframes' time difference (to 1 µs).
    pub fn new(
        keyframes: Vec<InertialKeyFrame>,
        preintegrations: Vec<Preintegrated>,
    ) -> Result<Self, Refusal> {
        let invalid = |why: String| Err(Refusal::InvalidWindow(why));
        if preintegrations.len() + 1 != keyframes.len() {
            return invalid(format!(
                "{} keyframes need {} preintegrations, got {}",
                keyframes.len(),
                keyframes.len().saturating_sub(1),
                preintegrations.len()
            ));
        }
        if let Some(k) = keyframes.iter().position(|k| !k.is_finite()) {
            return invalid(format!("keyframe {k} is not finite"));
        }
        for (k, (pair, pim)) in keyframes.windows(2).zip(&preintegrations).enumerate() {
            let dt = pair[1].t - pair[0].t;
            if dt <= 0.0 || (pim.dt() - dt).abs() > 1e-6 {
                return invalid(format!(
                    "keyframes {k}, {}: {dt} s apart, preintegrated over {} s",
                    k + 1,
                    pim.dt()
                ));
            }
        }
        let gravity = preintegrations.first().map(|p| p.params().gravity);
        if preintegrations
            .iter()
            .any(|p| Some(p.params().gravity) != gravity)
        {
            return invalid("the preintegrations have different gravity vectors".into());
        }
        Ok(Self {
            keyframes,
            preintegrations,
        })
    }

    /// A window whose preintegrations are made from `samples` (time order) between the
    /// keyframe times, at `bias` (ORB-SLAM3's interpolated interval ends; zero bias before the
    /// first initialisation).
    pub fn preintegrate(
        keyframes: Vec<InertialKeyFrame>,
        samples: &[ImuSample],
        params: PreintegrationParams,
        bias: ImuBias,
    ) -> Result<Self, Refusal> {
        let preintegrations = keyframes
            .windows(2)
            .map(|pair| {
                let mut pim = Preintegrated::new(params, bias);
                pim.integrate_between(samples, pair[0].t, pair[1].t)
                    .map(|()| pim)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(Refusal::Preintegration)?;
        Self::new(keyframes, preintegrations)
    }

    /// The keyframes.
    pub fn keyframes(&self) -> &[InertialKeyFrame] {
        &self.keyframes
    }

    /// The preintegrations; `[k]` goes from keyframe `k` to `k + 1`.
    pub fn preintegrations(&self) -> &[Preintegrated] {
        &self.preintegrations
    }

    /// Gravity in the gravity-aligned frame G, the preintegrations' `params().gravity`.
    pub fn gravity(&self) -> Vector3<f64> {
        self.preintegrations
            .first()
            .map_or(PreintegrationParams::GRAVITY, |p| p.params().gravity)
    }

    /// Time from the first keyframe to the last, s.
    pub fn span(&self) -> f64 {
        match (self.keyframes.first(), self.keyframes.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        }
    }

    /// Re-integrates the preintegrations whose linearisation bias is farther from `bias` than
    /// the given norms (rad/s, m/s²); returns whether any was.
    pub(crate) fn relinearise(&mut self, bias: ImuBias, max_gyro: f64, max_accel: f64) -> bool {
        let mut any = false;
        for pim in &mut self.preintegrations {
            any |= pim.update_bias(bias, max_gyro, max_accel);
        }
        any
    }
}
