//! The settings of the IMU initialisation: bias priors, window size, excitation limits.

use slam_preint::ImuBias;

/// Settings of the initialisation.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct InertialInitConfig {
    /// Estimate the scale (monocular); stereo and RGB-D keep it at 1.
    pub estimate_scale: bool,
    /// Mean of the Gaussian bias priors (zero at the first initialisation).
    pub prior_bias: ImuBias,
    /// Standard deviation of the prior on the gyroscope bias, rad/s.
    pub gyro_bias_sigma: f64,
    /// Standard deviation of the prior on the accelerometer bias, m/s².
    pub accel_bias_sigma: f64,
    /// Fewest keyframes in the window (ORB-SLAM3: 10).
    pub min_keyframes: usize,
    /// Shortest time from the first keyframe to the last, s (DESIGN: 2 s).
    pub min_span: f64,
    /// Largest posterior standard deviation of the gravity direction, rad, above which a
    /// moving window is refused as not excited.
    pub max_gravity_sigma: f64,
    /// The same limit for a window at rest, where rotation never separates the tilt from the
    /// accelerometer bias and the prior decides: its gravity is off by about the horizontal
    /// bias over g, and waiting adds nothing until the motion starts.
    pub max_gravity_sigma_at_rest: f64,
    /// Speed below which every keyframe counts as at rest, m/s.
    pub rest_speed: f64,
    /// Largest posterior standard deviation of `ln s` (monocular).
    pub max_log_scale_sigma: f64,
    /// Most solves, each after re-integrating the IMU at the bias the previous one found and
    /// rescaling its covariances to the previous fit.
    pub max_passes: usize,
}

impl InertialInitConfig {
    /// Stereo / RGB-D: scale fixed at 1. The gyroscope prior is ORB-SLAM3's (weight 1e2,
    /// σ = 0.1 rad/s). The accelerometer prior is looser than ORB-SLAM3's (weight 1e5, σ =
    /// 3.2e-3 m/s²): that one holds the bias at zero, so the gravity direction takes up the
    /// horizontal bias, |b_a⊥| / g (0.55° on exact simulated IMU data with EuRoC's biases,
    /// 0.1–1.1° on EuRoC V1_02 windows); σ = 0.1 m/s², the size of the biases EuRoC shows,
    /// lets rotation separate the two. The gravity limit is 0.15°, a third of the 0.5° issue
    /// 22 asks for; the at-rest limit 1° (the static start's requirement) passes a prior-limited
    /// tilt for EuRoC-sized biases (0.8° at 0.14 m/s²). `ln s` is held to 2 %.
    pub fn stereo() -> Self {
        Self {
            estimate_scale: false,
            prior_bias: ImuBias::zero(),
            gyro_bias_sigma: 0.1,
            accel_bias_sigma: 0.1,
            min_keyframes: 10,
            min_span: 2.0,
            max_gravity_sigma: 0.15_f64.to_radians(),
            max_gravity_sigma_at_rest: 1.0_f64.to_radians(),
            rest_speed: 0.05,
            max_log_scale_sigma: 0.02,
            max_passes: 5,
        }
    }

    /// Monocular: the scale is estimated as well, and the accelerometer prior is ORB-SLAM3's
    /// (weight 1e10, σ = 1e-5 m/s²). Over a few seconds of gentle motion an accelerometer
    /// bias of the prior's 0.1 m/s² would leave the scale uncertain by several percent (the
    /// bias and the scaled accelerations trade against each other), so the bias waits for the
    /// visual-inertial refinements and the gravity direction carries |b_a⊥| / g meanwhile.
    pub fn monocular() -> Self {
        Self {
            estimate_scale: true,
            accel_bias_sigma: 1e-5,
            ..Self::stereo()
        }
    }
}

impl Default for InertialInitConfig {
    fn default() -> Self {
        Self::stereo()
    }
}
