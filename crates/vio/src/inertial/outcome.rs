//! What an IMU initialisation gives: the estimate, or why the window was refused.

use nalgebra::Vector3;
use slam_optim::lie::So3;
use slam_preint::ImuBias;

/// What the initialisation found.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct InertialEstimate {
    /// `R_wg`, the gravity-aligned frame G (z up) in the world W: gravity in W is
    /// `r_wg · g_G`. Its rotation about G's z axis is the initial guess's (unobservable).
    pub r_wg: So3,
    /// Scale of the visual positions (1 when not estimated).
    pub scale: f64,
    /// Metric velocity of each keyframe in W, m/s.
    pub velocities: Vec<Vector3<f64>>,
    /// The window's gyroscope and accelerometer biases.
    pub bias: ImuBias,
    /// Posterior standard deviation of the gravity direction (largest axis), rad.
    pub gravity_sigma: f64,
    /// Posterior standard deviation of `ln s`, when the scale is estimated.
    pub log_scale_sigma: Option<f64>,
    /// The factor the IMU covariances were scaled by in the last solve: the fit's
    /// `χ² / (m − n)` from the solve before, at least 1 (1 when the residuals match the IMU
    /// noise model).
    pub variance_factor: f64,
    /// Every keyframe slower than the
    /// [`rest_speed`](super::InertialInitConfig::rest_speed): the gravity direction is only
    /// as good as the accelerometer-bias prior, for the refinements to improve.
    pub at_rest: bool,
    /// Solves run.
    pub passes: usize,
}

/// Why a window gave no initialisation. Refusing is an expected outcome (tracking retries with
/// a later window), so it is a value to match on rather than a crate [`Error`](crate::Error).
#[derive(Debug, thiserror::Error)]
pub enum Refusal {
    /// Fewer keyframes than [`min_keyframes`](super::InertialInitConfig::min_keyframes).
    #[error("{got} keyframes, the initialisation needs {min}")]
    TooFewKeyFrames {
        /// Keyframes in the window.
        got: usize,
        /// The minimum.
        min: usize,
    },
    /// The window spans less than [`min_span`](super::InertialInitConfig::min_span).
    #[error("the keyframes span {span:.3} s, the initialisation needs {min} s")]
    TooShort {
        /// Time from the first keyframe to the last, s.
        span: f64,
        /// The minimum, s.
        min: f64,
    },
    /// The motion does not separate what is estimated: the posterior standard deviation of the
    /// gravity direction (tilt and accelerometer bias trade against each other unless the body
    /// rotates) or of the scale (no acceleration) is above its limit.
    #[error(
        "not enough excitation: gravity direction σ = {:.3}°, ln-scale σ = {log_scale_sigma:?}",
        gravity_sigma.to_degrees()
    )]
    NotExcited {
        /// Posterior σ of the gravity direction, rad (infinite if unconstrained).
        gravity_sigma: f64,
        /// Posterior σ of `ln s`, when estimated.
        log_scale_sigma: Option<f64>,
    },
    /// The solution has NaN or infinite values.
    #[error("the estimate is not finite")]
    NotFinite,
    /// The keyframes and preintegrations do not form a window.
    #[error("invalid window: {0}")]
    InvalidWindow(String),
    /// The IMU samples could not be preintegrated.
    #[error("preintegration: {0}")]
    Preintegration(#[source] slam_preint::Error),
    /// The solver failed.
    #[error("solver: {0}")]
    Solver(#[source] slam_optim::Error),
}
