//! The rectified pinhole camera of ORB-SLAM2's optimiser and its measurements: monocular
//! `(u, v)` and stereo `(u, v, u_right)`, residuals `measurement − projection`.

use nalgebra::{Matrix3, Vector2, Vector3};

/// A rectified pinhole camera; `bf = fx · baseline` for stereo observations.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StereoPinhole {
    /// Focal length in x, pixels.
    pub fx: f64,
    /// Focal length in y, pixels.
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
    /// `fx · baseline` (pixels · metres); only stereo observations use it.
    pub bf: f64,
}

/// What was measured of one fixed world point.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Measurement {
    /// Keypoint `(u, v)` in the left image.
    Mono(Vector2<f64>),
    /// Keypoint `(u, v)` and the right image's `u_r` on the same rectified row.
    Stereo(Vector3<f64>),
}

impl Measurement {
    /// Its rows: 2 monocular, 3 stereo.
    pub fn rows(&self) -> usize {
        match self {
            Self::Mono(_) => 2,
            Self::Stereo(_) => 3,
        }
    }
}

/// How much one observation is trusted: `1/σ²` (pixels⁻²) of its rows.
///
/// A stereo match has the keypoint's accuracy in all three rows `(u, v, u_right)`, so one value
/// serves ([`Information::Isotropic`], what a plain `f64` converts to). An RGB-D keypoint's
/// virtual right column `u − bf/z` carries the pixel's error plus the depth sensor's, whose
/// accuracy does not follow the keypoint's pyramid level: it is weighed as the pixel `(u, v)`
/// and the disparity `u − u_right = bf/z`, which the depth alone gives
/// ([`Information::Depth`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Information {
    /// The same `1/σ²` for every row.
    Isotropic(f64),
    /// `1/σ²` of the pixel rows and of the disparity `u − u_right`.
    Depth {
        /// `1/σ²` of `u` and `v`.
        pixel: f64,
        /// `1/σ²` of the disparity (`σ = bf · σ_z / z²` for a depth noise `σ_z`).
        disparity: f64,
    },
}

impl Information {
    /// The rows `(u, v, u_right)` of a residual (or of its Jacobian) as this information weighs
    /// them: unchanged, or `(u, v, u − u_right)` for [`Information::Depth`].
    pub fn decorrelate<T: Copy + std::ops::Sub<Output = T>>(&self, rows: [T; 3]) -> [T; 3] {
        match self {
            Self::Isotropic(_) => rows,
            Self::Depth { .. } => [rows[0], rows[1], rows[0] - rows[2]],
        }
    }

    /// `1/σ²` of each [decorrelated](Self::decorrelate) row.
    pub fn weights(&self) -> [f64; 3] {
        match *self {
            Self::Isotropic(i) => [i; 3],
            Self::Depth { pixel, disparity } => [pixel, pixel, disparity],
        }
    }

    /// `rᵀ Λ r` of the residual `(u, v, u_right)` of `measurement` (a monocular one has only
    /// `u` and `v`, and 0 in the third).
    pub fn chi2(&self, measurement: &Measurement, residual: &Vector3<f64>) -> f64 {
        if let Self::Isotropic(i) = self {
            // One product, as a single weight always was.
            return i * residual.norm_squared();
        }
        let rows = self.decorrelate([residual.x, residual.y, residual.z]);
        (0..measurement.rows())
            .map(|k| self.weights()[k] * rows[k] * rows[k])
            .sum()
    }

    /// Whether every value is finite and positive.
    pub fn is_valid(&self) -> bool {
        self.weights().iter().all(|x| x.is_finite() && *x > 0.0)
    }
}

impl From<f64> for Information {
    fn from(information: f64) -> Self {
        Self::Isotropic(information)
    }
}

/// `1/σ²` of a keypoint detected at pyramid `level` with the given scale factor
/// (`σ = scale_factorˡᵉᵛᵉˡ` pixels, as ORB-SLAM2).
pub fn level_information(scale_factor: f64, level: u32) -> f64 {
    scale_factor.powi(-2 * level as i32)
}

/// Residual (measurement − projection) of one observation at camera-frame point `pc`; `None`
/// when the point is not in front of the camera. The third component is 0 for monocular.
/// Public for the χ² gates of slam-vio's local mapping.
pub fn residual(
    camera: &StereoPinhole,
    pc: &Vector3<f64>,
    m: &Measurement,
) -> Option<Vector3<f64>> {
    if pc.z.is_nan() || pc.z <= f64::EPSILON {
        return None;
    }
    let iz = 1.0 / pc.z;
    let u = camera.fx * pc.x * iz + camera.cx;
    let v = camera.fy * pc.y * iz + camera.cy;
    Some(match m {
        Measurement::Mono(m) => Vector3::new(m.x - u, m.y - v, 0.0),
        Measurement::Stereo(m) => Vector3::new(m.x - u, m.y - v, m.z - (u - camera.bf * iz)),
    })
}

/// `∂(u, v, u_right)/∂pc` of the projection at camera-frame point `pc` (rows for `u`, `v`,
/// `u_right`; a monocular observation uses the first two). Public for the covariance of a pose
/// that its observations give (slam-vio's tracking).
pub fn projection_jacobian(camera: &StereoPinhole, pc: &Vector3<f64>) -> Matrix3<f64> {
    let iz = 1.0 / pc.z;
    let iz2 = iz * iz;
    Matrix3::new(
        camera.fx * iz,
        0.0,
        -camera.fx * pc.x * iz2,
        0.0,
        camera.fy * iz,
        -camera.fy * pc.y * iz2,
        camera.fx * iz,
        0.0,
        (camera.bf - camera.fx * pc.x) * iz2,
    )
}
