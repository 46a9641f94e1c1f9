//! Inertial-only MAP estimation over a window of fixed keyframes (ORB-SLAM3's
//! `InertialOptimization`, Campos et al. 2021, section "Inertial-only optimization").

use crate::inertial::factor::{InertialKeys, InertialOnlyFactor};
use crate::inertial::window::InertialWindow;
use nalgebra::{UnitQuaternion, Vector1, Vector3};
use slam_optim::covariance::marginal_covariances;
use slam_optim::factors::Prior;
use slam_optim::lie::So3;
use slam_optim::{FactorGraph, Key, Solver, SqrtInformation, TiltRotation};
use slam_preint::ImuBias;

/// Settings of the initialisation.
#[derive(Debug, Clone, PartialEq)]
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
    /// Most solves, each after re-integrating the IMU at the bias the previous one found.
    pub max_passes: usize,
}

impl InertialInitConfig {
    /// Stereo / RGB-D: scale fixed at 1. The gyroscope prior is ORB-SLAM3's (weight 1e2,
    /// σ = 0.1 rad/s). The accelerometer prior is looser than ORB-SLAM3's (weight 1e5, σ =
    /// 3.2e-3 m/s²): that one holds the bias at zero, so the gravity direction takes up the
    /// horizontal bias, |b_a⊥| / g (0.55° on exact simulated IMU data with EuRoC's biases,
    /// 0.1–1.1° on EuRoC V1_02 windows); σ = 0.1 m/s², the size of the biases EuRoC shows,
    /// lets rotation separate the two.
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
            max_passes: 3,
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

/// What the initialisation found.
#[derive(Debug, Clone, PartialEq)]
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
    /// Posterior standard deviation of the gravity direction (largest axis), rad, scaled by
    /// the fit's variance factor when the residuals exceed the IMU noise model.
    pub gravity_sigma: f64,
    /// Posterior standard deviation of `ln s`, when the scale is estimated.
    pub log_scale_sigma: Option<f64>,
    /// `χ² / (m − n)` of the fit: about 1 when the residuals match the IMU noise model; the
    /// σ above are scaled by its square root when it is larger.
    pub variance_factor: f64,
    /// Every keyframe slower than [`InertialInitConfig::rest_speed`]: the gravity direction
    /// is only as good as the accelerometer-bias prior, for the refinements to improve.
    pub at_rest: bool,
    /// Solves run (re-integrations + 1).
    pub passes: usize,
}

/// Why a window gave no initialisation. Refusing is an expected outcome (tracking retries with
/// a later window), so it is a value to match on rather than a crate [`Error`](crate::Error).
#[derive(Debug, thiserror::Error)]
pub enum Refusal {
    /// Fewer keyframes than [`InertialInitConfig::min_keyframes`].
    #[error("{got} keyframes, the initialisation needs {min}")]
    TooFewKeyFrames {
        /// Keyframes in the window.
        got: usize,
        /// The minimum.
        min: usize,
    },
    /// The window spans less than [`InertialInitConfig::min_span`].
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

/// The variables of the problem.
struct Variables {
    velocities: Vec<Key<Vector3<f64>>>,
    gyro_bias: Key<Vector3<f64>>,
    accel_bias: Key<Vector3<f64>>,
    r_wg: Key<TiltRotation>,
    log_scale: Key<Vector1<f64>>,
}

/// Estimates gravity direction, scale, velocities and biases over `window` (its poses fixed).
/// The preintegrations are re-integrated at the estimated bias, so they are linearised there
/// afterwards (what the visual-inertial bundle adjustment that follows wants).
pub fn initialise(
    window: &mut InertialWindow,
    config: &InertialInitConfig,
) -> Result<InertialEstimate, Refusal> {
    let n = window.keyframes().len();
    if n < config.min_keyframes {
        return Err(Refusal::TooFewKeyFrames {
            got: n,
            min: config.min_keyframes,
        });
    }
    if window.span() < config.min_span {
        return Err(Refusal::TooShort {
            span: window.span(),
            min: config.min_span,
        });
    }
    let mut estimate = initial_guess(window);
    for pass in 1..=config.max_passes.max(1) {
        let (graph, vars) = build(window, config, &estimate)?;
        let mut graph = graph;
        Solver::default()
            .solve(&mut graph)
            .map_err(Refusal::Solver)?;
        estimate = read(&graph, &vars, config, pass)?;
        // ORB-SLAM3 re-integrates once the bias moved by 0.01 rad/s / 0.2 m/s²; first order
        // costs accuracy well below that at 0.25 s between keyframes, hence the tighter norms.
        if !window.relinearise(estimate.bias, 1e-4, 1e-3) {
            break;
        }
    }
    let gravity_limit = if estimate.at_rest {
        config.max_gravity_sigma_at_rest
    } else {
        config.max_gravity_sigma
    };
    let sigma = estimate.log_scale_sigma.unwrap_or(0.0);
    if !(estimate.gravity_sigma <= gravity_limit && sigma <= config.max_log_scale_sigma) {
        return Err(Refusal::NotExcited {
            gravity_sigma: estimate.gravity_sigma,
            log_scale_sigma: estimate.log_scale_sigma,
        });
    }
    Ok(estimate)
}

/// ORB-SLAM3's starting point: gravity along `−Σ R_i Δv_ij` (the velocity increments the
/// accelerometer measured, of which gravity is most over a few seconds), velocities from the
/// position differences, biases zero, scale 1.
fn initial_guess(window: &InertialWindow) -> InertialEstimate {
    let kfs = window.keyframes();
    let pims = window.preintegrations();
    let down: Vector3<f64> = kfs
        .iter()
        .zip(pims)
        .map(|(kf, pim)| -kf.rotation().act(&pim.delta_velocity()))
        .sum();
    let r_wg = UnitQuaternion::rotation_between(&window.gravity(), &down)
        .unwrap_or_else(|| UnitQuaternion::from_scaled_axis(Vector3::x() * std::f64::consts::PI));
    let mut velocities: Vec<_> = kfs
        .windows(2)
        .map(|pair| (pair[1].position(1.0) - pair[0].position(1.0)) / (pair[1].t() - pair[0].t()))
        .collect();
    velocities.push(velocities.last().copied().unwrap_or_default());
    InertialEstimate {
        r_wg: So3::from_quaternion(r_wg),
        scale: 1.0,
        velocities,
        bias: ImuBias::zero(),
        gravity_sigma: f64::INFINITY,
        log_scale_sigma: None,
        variance_factor: f64::NAN,
        at_rest: false,
        passes: 0,
    }
}

/// The graph at `start`: one inertial factor per pair of keyframes, the bias priors, the
/// scale fixed unless estimated.
fn build(
    window: &InertialWindow,
    config: &InertialInitConfig,
    start: &InertialEstimate,
) -> Result<(FactorGraph, Variables), Refusal> {
    let mut graph = FactorGraph::new();
    let vars = Variables {
        velocities: start
            .velocities
            .iter()
            .map(|v| graph.add_variable(*v))
            .collect(),
        gyro_bias: graph.add_variable(start.bias.gyro),
        accel_bias: graph.add_variable(start.bias.accel),
        r_wg: graph.add_variable(TiltRotation::new(start.r_wg)),
        log_scale: graph.add_variable(Vector1::new(start.scale.ln())),
    };
    if !config.estimate_scale {
        graph.fix(vars.log_scale);
    }
    let kfs = window.keyframes();
    for (k, pim) in window.preintegrations().iter().enumerate() {
        let keys = InertialKeys {
            vel_i: vars.velocities[k],
            vel_j: vars.velocities[k + 1],
            gyro_bias: vars.gyro_bias,
            accel_bias: vars.accel_bias,
            r_wg: vars.r_wg,
            log_scale: vars.log_scale,
        };
        let factor = InertialOnlyFactor::new(keys, &kfs[k], &kfs[k + 1], pim).ok_or_else(|| {
            Refusal::InvalidWindow(format!(
                "preintegration {k}: covariance not positive definite"
            ))
        })?;
        graph.add_factor(factor).map_err(Refusal::Solver)?;
    }
    for (key, mean, sigma) in [
        (
            vars.gyro_bias,
            config.prior_bias.gyro,
            config.gyro_bias_sigma,
        ),
        (
            vars.accel_bias,
            config.prior_bias.accel,
            config.accel_bias_sigma,
        ),
    ] {
        let noise = SqrtInformation::from_sigmas(&Vector3::repeat(sigma), "bias prior")
            .map_err(Refusal::Solver)?;
        graph
            .add_factor(Prior::new(key, &mean, noise))
            .map_err(Refusal::Solver)?;
    }
    Ok((graph, vars))
}

/// The estimate in the graph's values, with the posterior σ of gravity direction and scale.
fn read(
    graph: &FactorGraph,
    vars: &Variables,
    config: &InertialInitConfig,
    passes: usize,
) -> Result<InertialEstimate, Refusal> {
    let get = |key: Key<Vector3<f64>>| graph.value(key).copied().ok_or(Refusal::NotFinite);
    let velocities = vars
        .velocities
        .iter()
        .map(|&k| get(k))
        .collect::<Result<Vec<_>, _>>()?;
    let bias = ImuBias::new(get(vars.gyro_bias)?, get(vars.accel_bias)?);
    let r_wg = graph.value(vars.r_wg).ok_or(Refusal::NotFinite)?.rotation;
    let scale = graph
        .value(vars.log_scale)
        .ok_or(Refusal::NotFinite)?
        .x
        .exp();
    let finite = velocities.iter().all(|v| v.iter().all(|x| x.is_finite()))
        && bias.to_vector().iter().all(|x| x.is_finite())
        && r_wg.quaternion().coords.iter().all(|x| x.is_finite())
        && scale.is_finite()
        && scale > 0.0;
    if !finite {
        return Err(Refusal::NotFinite);
    }
    // The variance factor χ²/(m − n), at least 1: real IMU residuals (vibration, pose errors)
    // often exceed the datasheet noise, and σ would be overconfident by its square root. A
    // singular information matrix means an unconstrained direction: infinite σ.
    let unknowns = 3 * velocities.len() + 8 + usize::from(config.estimate_scale);
    let residuals = 9 * (velocities.len() - 1) + 6;
    let cost = graph.cost().map_err(Refusal::Solver)?;
    let variance_factor = 2.0 * cost / residuals.saturating_sub(unknowns).max(1) as f64;
    let factor = variance_factor.max(1.0).sqrt();
    let (gravity_sigma, log_scale_sigma) =
        match marginal_covariances(graph, &[vars.r_wg.id(), vars.log_scale.id()]) {
            Ok(cov) => (
                cov[0].symmetric_eigenvalues().max().max(0.0).sqrt() * factor,
                cov[1][(0, 0)].max(0.0).sqrt() * factor,
            ),
            Err(_) => (f64::INFINITY, f64::INFINITY),
        };
    let at_rest = velocities.iter().all(|v| v.norm() < config.rest_speed);
    Ok(InertialEstimate {
        r_wg,
        scale,
        velocities,
        bias,
        gravity_sigma,
        log_scale_sigma: config.estimate_scale.then_some(log_scale_sigma),
        variance_factor,
        at_rest,
        passes,
    })
}
