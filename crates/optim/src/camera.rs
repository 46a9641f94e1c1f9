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

/// `1/σ²` of a keypoint detected at pyramid `level` with the given scale factor
/// (`σ = scale_factorˡᵉᵛᵉˡ` pixels, as ORB-SLAM2).
pub fn level_information(scale_factor: f64, level: u32) -> f64 {
    scale_factor.powi(-2 * level as i32)
}

/// Residual (measurement − projection) of one observation at camera-frame point `pc`; `None`
/// when the point is not in front of the camera. The third component is 0 for monocular.
pub(crate) fn residual(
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
