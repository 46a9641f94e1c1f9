//! The IMU of a run: the initialiser local mapping gets, the samples tracking is fed before
//! each frame, and the initialisation's figures against the ground truth.

use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3};
use slam_preint::{ImuSample, PreintegrationParams};
use slam_vio::inertial::{ImuInitialiser, InertialInitConfig};
use slam_vio::{Map, Tracker};

use crate::config::Rig;
use crate::error::{Error, Result};
use crate::report::ImuFigures;
use crate::sequence::Sequence;

/// Keyframes at least this often (s) until the IMU is initialised (ORB-SLAM3's 0.25 s for
/// stereo-inertial: the initialisation needs 10 keyframes over 2 s, standing still too).
pub(crate) const KEYFRAME_INTERVAL: f64 = 0.25;

/// The IMU samples of a sequence, handed to tracking in time order.
pub(crate) struct ImuFeed {
    samples: Vec<ImuSample>,
    next: usize,
}

impl ImuFeed {
    /// The samples of `sequence` and the initialiser for its rig, the camera at `T_bc`.
    pub(crate) fn new(
        sequence: &Sequence,
        rig: &Rig,
        t_bc: &Se3,
    ) -> Result<(Self, ImuInitialiser)> {
        let calibration = rig
            .imu
            .as_ref()
            .ok_or_else(|| Error::Rig("the rig has no IMU calibration".into()))?;
        let (samples, gravity) = sequence.imu();
        let params = PreintegrationParams::new(calibration.noise).with_gravity(gravity);
        let config = InertialInitConfig::stereo();
        // The body is the IMU: the camera in it, from the camera in the body frame of the file.
        let t_ic = calibration.t_bi.inverse().compose(t_bc);
        Ok((
            Self { samples, next: 0 },
            ImuInitialiser::new(params, t_ic, config),
        ))
    }

    /// Gives `tracker` the samples up to time `t` (s) not given yet.
    pub(crate) fn feed_until(&mut self, t: f64, tracker: &mut Tracker) {
        while let Some(sample) = self.samples.get(self.next).filter(|s| s.t <= t) {
            tracker.push_imu(*sample);
            self.next += 1;
        }
    }
}

/// The figures of the map's IMU initialisation: when (seconds after `t0`, the first frame's
/// time, which is also the world frame's camera) and, where the ground truth has them, the
/// gravity direction's error and the biases' errors.
pub(crate) fn figures(map: &Map, sequence: &Sequence, t0: f64, t_bc: &Se3) -> ImuFigures {
    let Some(init) = map.imu_initialisation() else {
        return ImuFigures::default();
    };
    let estimate = &init.estimate;
    let down = Vector3::new(0.0, 0.0, -1.0);
    // The world is the first camera frame: the truth's gravity there is R_cw' · down, with
    // R_w'c = R_w'b · R_bc at t0.
    let gravity_error_deg = sequence.imu_truth(t0).map(|(r_wb, _)| {
        let r_wc = r_wb.compose(&t_bc.rotation);
        let truth = r_wc.inverse().act(&down);
        let estimated = estimate.r_wg.act(&down);
        truth.angle(&estimated).to_degrees()
    });
    let bias = sequence.imu_truth(init.stamp).and_then(|(_, bias)| bias);
    ImuFigures {
        imu_initialised_s: Some(init.stamp - t0),
        gravity_error_deg,
        gyro_bias_error: bias.map(|b| (estimate.bias.gyro - b.gyro).norm()),
        accel_bias_error: bias.map(|b| (estimate.bias.accel - b.accel).norm()),
    }
}
