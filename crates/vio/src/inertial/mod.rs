//! IMU initialisation (ORB-SLAM3, Campos et al. 2021): inertial-only MAP estimation of the
//! gravity direction, the scale (monocular), the keyframe velocities and the IMU biases over a
//! window of keyframes whose poses the visual estimate fixes.
//!
//! - `window`: [`InertialKeyFrame`] (a body pose whose position is split into the part known
//!   up to scale and the metric lever arm) and [`InertialWindow`] (keyframes and the IMU
//!   preintegrated between them with slam-preint).
//! - `factor`: [`InertialOnlyFactor`], the preintegration residual on velocities, biases,
//!   gravity direction (slam-optim's 2-DoF [`TiltRotation`](slam_optim::TiltRotation)) and
//!   log-scale, with analytic Jacobians.
//! - `initialisation`: [`initialise`], ORB-SLAM3's initial guess, the solve with Gaussian bias
//!   priors and re-integration at the estimated bias; `config`: [`InertialInitConfig`];
//!   `outcome`: [`InertialEstimate`] or a [`Refusal`] (too few keyframes, too short, not
//!   excited: posterior σ of gravity direction or scale above a limit, not finite).
//!
//! - `hand_eye`: [`hand_eye_rotation`], the camera-to-IMU rotation solved from the keyframes'
//!   relative rotations by vision and by the gyro ([`rotation_pairs`]), to check the given
//!   `T_bc` against ([`T_BC_WARNING`]).
//! - `time_offset`: [`estimate_time_offset`], the camera–IMU time offset and gyro bias from
//!   the keyframes' rotations, before the initialisation (`--estimate-time-offset`).
//! - `initialiser`: [`ImuInitialiser`], the IMU record of a running map and the attempts local
//!   mapping makes on its keyframes until one is accepted ([`ImuInitialisation`], kept by the
//!   map; [`ImuState`] in the tracking result).
//!
//! Tracking uses the map's initialisation (`tracking/inertial.rs`); local mapping predicts each keyframe's
//! velocity and bias and can refine them in its bundle adjustment (`local_mapping/inertial.rs`).

mod config;
mod factor;
mod hand_eye;
mod initialisation;
mod initialiser;
mod outcome;
mod time_offset;
mod window;

pub use config::InertialInitConfig;
pub use factor::{InertialKeys, InertialOnlyFactor};
pub use hand_eye::{HandEye, RotationPair, T_BC_WARNING, hand_eye_rotation, rotation_pairs};
pub use initialisation::initialise;
pub use initialiser::{ImuInitialisation, ImuInitialiser, ImuState};
pub use outcome::{InertialEstimate, Refusal};
pub use time_offset::{MAX_TIME_OFFSET, TimeOffsetEstimate, estimate_time_offset};
pub use window::{InertialKeyFrame, InertialWindow};
