//! The IMU of a system: the initialiser local mapping gets; and of a run: the
//! initialisation's figures against the ground truth, and the check of the given `T_bc`
//! rotation against the gyro.

use nalgebra::Vector3;
use slam_dataset::Trajectory;
use slam_optim::lie::{LieGroup, Se3, So3};
use slam_preint::{ImuBias, PreintegrationParams};
use slam_vio::inertial::{ImuInitialiser, InertialInitConfig, hand_eye_rotation, rotation_pairs};
use slam_vio::{KeyFrameId, Map};

use crate::config::Rig;
use crate::error::{Error, Result};
use crate::report::ImuFigures;
use crate::sequence::{Sequence, nearest_index};
use crate::truth::GroundTruth;

/// Keyframes at least this often (s) until the IMU is initialised (ORB-SLAM3's 0.25 s for
/// stereo-inertial: the initialisation needs 10 keyframes over 2 s, standing still too).
pub(crate) const KEYFRAME_INTERVAL: f64 = 0.25;

/// The IMU initialiser local mapping gets for `rig`'s IMU, the camera at `T_bc` in the body,
/// gravity `gravity` in the world the samples are recorded in.
pub(crate) fn initialiser(rig: &Rig, t_bc: &Se3, gravity: Vector3<f64>) -> Result<ImuInitialiser> {
    let calibration = rig
        .imu
        .as_ref()
        .ok_or_else(|| Error::Rig("the rig has no IMU calibration".into()))?;
    let params = PreintegrationParams::new(calibration.noise).with_gravity(gravity);
    // The body is the IMU: the camera in it, from the camera in the body frame of the file.
    let t_ic = calibration.t_bi.inverse().compose(t_bc);
    Ok(ImuInitialiser::new(
        params,
        t_ic,
        InertialInitConfig::stereo(),
    ))
}

/// The figures of the map's IMU initialisation: when (seconds after `t0`, the first frame's
/// time) and, where the ground truth has them, the gravity direction's error and the biases'
/// errors. Gravity is compared where it was estimated: the truth's gravity is taken into the
/// map's world through the camera pose `trajectory` has at the initialisation (so that the
/// visual drift before it does not count); `t_xc` is the run's camera in the truth's frame.
pub(crate) fn figures(
    map: &Map,
    truth: Option<(&GroundTruth, &Se3)>,
    trajectory: &Trajectory,
    t0: f64,
) -> ImuFigures {
    let Some(init) = map.imu_initialisation() else {
        return ImuFigures::default();
    };
    let estimate = &init.estimate;
    let down = Vector3::new(0.0, 0.0, -1.0);
    // Gravity in W: R_wc (the estimate) · R_cw' (the truth) · down.
    let gravity_error_deg = truth
        .and_then(|(truth, t_xc)| Some((truth.pose_at(init.stamp)?, t_xc)))
        .zip(pose_at(trajectory, init.stamp))
        .map(|((t_wx, t_xc), t_wc)| {
            let r_true_c = t_wx.rotation.compose(&t_xc.rotation);
            let truth = t_wc.rotation.act(&r_true_c.inverse().act(&down));
            truth.angle(&estimate.r_wg.act(&down)).to_degrees()
        });
    let bias = truth.and_then(|(truth, _)| truth.bias_at(init.stamp));
    ImuFigures {
        imu_initialised_s: Some(init.stamp - t0),
        gravity_error_deg,
        gyro_bias_error: bias.map(|b| (estimate.bias.gyro - b.gyro).norm()),
        accel_bias_error: bias.map(|b| (estimate.bias.accel - b.accel).norm()),
        t_bc_rotation_error_deg: None,
        time_offset_ms: None,
    }
}

/// The angle (degrees) between the rig's camera-to-IMU rotation (the camera at `T_bc` in the
/// body) and the hand-eye rotation the map's keyframes (those from `first` on, this run's) and
/// the gyro give, integrated at the initialisation's gyro bias (zero before one);
/// `None` without an IMU or when the keyframes did not turn enough to tell.
pub(crate) fn t_bc_rotation_error_deg(
    map: &Map,
    sequence: &Sequence,
    rig: &Rig,
    t_bc: &Se3,
    first: KeyFrameId,
) -> Option<f64> {
    let calibration = rig.imu.as_ref()?;
    let (samples, gravity) = sequence.imu();
    let params = PreintegrationParams::new(calibration.noise).with_gravity(gravity);
    let bias = map.imu_initialisation().map_or_else(ImuBias::zero, |init| {
        ImuBias::new(init.estimate.bias.gyro, Vector3::zeros())
    });
    let mut keyframes: Vec<(f64, So3)> = map
        .keyframes()
        .filter(|k| k.id() >= first)
        .map(|k| (k.stamp(), k.t_cw().rotation.inverse()))
        .collect();
    keyframes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pairs = rotation_pairs(&keyframes, &samples, params, bias);
    let t_ic = calibration.t_bi.inverse().compose(t_bc);
    let solved = hand_eye_rotation(&pairs)?;
    Some(solved.error_to(&t_ic.rotation).to_degrees())
}

/// The pose of `trajectory` nearest time `t`.
fn pose_at(trajectory: &Trajectory, t: f64) -> Option<Se3> {
    let i = nearest_index(trajectory.stamps.as_ref()?, t)?;
    trajectory.poses.get(i).copied()
}
