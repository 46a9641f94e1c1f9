//! Camera models: the ideal [`Pinhole`], pinhole with radial-tangential distortion
//! ([`RadTan`], EuRoC's and OpenCV's model) and the equidistant fisheye ([`KannalaBrandt`],
//! OpenCV's `cv::fisheye`), with analytic Jacobians of projection and unprojection, and the
//! [`Camera`] enum that holds either distorted model.
//!
//! Projection maps a point in the camera frame (x right, y down, z forward) to a pixel;
//! unprojection maps a pixel back to a ray. Distortion is inverted by Newton's method on the
//! 2x2 distortion Jacobian, which converges at the corners of strongly distorted images where
//! OpenCV's 5 fixed-point iterations stop short.

use nalgebra::{Matrix2, Matrix2x3, Matrix3x2, Vector2, Vector3};

use crate::error::{Result, check_positive};

/// Largest number of Newton steps when inverting a distortion.
const MAX_NEWTON_STEPS: usize = 30;
/// Convergence threshold of those steps (normalised image units, i.e. ~1e-9 px).
const NEWTON_TOLERANCE: f64 = 1e-12;

/// A projection model of one camera.
pub trait CameraModel {
    /// The pixel of a point in the camera frame; `None` behind the camera (or outside the
    /// model's domain).
    fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>>;

    /// The pixel and `∂pixel/∂p`.
    fn project_jacobian(&self, p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)>;

    /// The ray through a pixel (for pinhole models `(x, y, 1)`, for fisheye a unit vector);
    /// `None` when the distortion cannot be inverted there.
    fn unproject(&self, uv: &Vector2<f64>) -> Option<Vector3<f64>>;

    /// The ray and `∂ray/∂pixel`.
    fn unproject_jacobian(&self, uv: &Vector2<f64>) -> Option<(Vector3<f64>, Matrix3x2<f64>)>;

    /// The pixel of `uv`'s ray in the ideal pinhole `target` (keypoint undistortion).
    fn undistort(&self, uv: &Vector2<f64>, target: &Pinhole) -> Option<Vector2<f64>> {
        target.project(&self.unproject(uv)?)
    }
}

/// An ideal pinhole camera (no distortion, zero skew).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pinhole {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point column.
    pub cx: f64,
    /// Principal point row.
    pub cy: f64,
}

impl Pinhole {
    /// Checks that the focal lengths are positive and everything is finite.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self> {
        check_positive("fx", fx)?;
        check_positive("fy", fy)?;
        if !(cx.is_finite() && cy.is_finite()) {
            return Err(crate::Error::InvalidParameter {
                name: "principal point",
                value: format!("({cx}, {cy})"),
                reason: "must be finite",
            });
        }
        Ok(Self { fx, fy, cx, cy })
    }

    /// Pixel of normalised image coordinates `(x, y)` (the point `(x, y, 1)`).
    pub fn to_pixel(&self, xy: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.fx * xy.x + self.cx, self.fy * xy.y + self.cy)
    }

    /// Normalised image coordinates of a pixel.
    pub fn to_normalized(&self, uv: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy)
    }
}

/// `(x/z, y/z)` and its Jacobian, for `z > 0`.
fn perspective(p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
    if !(p.z > f64::EPSILON && p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        return None;
    }
    let iz = 1.0 / p.z;
    let (x, y) = (p.x * iz, p.y * iz);
    let j = Matrix2x3::new(iz, 0.0, -x * iz, 0.0, iz, -y * iz);
    Some((Vector2::new(x, y), j))
}

impl CameraModel for Pinhole {
    fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        perspective(p).map(|(xy, _)| self.to_pixel(&xy))
    }

    fn project_jacobian(&self, p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (xy, j) = perspective(p)?;
        let k = Matrix2::new(self.fx, 0.0, 0.0, self.fy);
        Some((self.to_pixel(&xy), k * j))
    }

    fn unproject(&self, uv: &Vector2<f64>) -> Option<Vector3<f64>> {
        let xy = self.to_normalized(uv);
        xy.iter()
            .all(|v| v.is_finite())
            .then(|| Vector3::new(xy.x, xy.y, 1.0))
    }

    fn unproject_jacobian(&self, uv: &Vector2<f64>) -> Option<(Vector3<f64>, Matrix3x2<f64>)> {
        let ray = self.unproject(uv)?;
        let j = Matrix3x2::new(1.0 / self.fx, 0.0, 0.0, 1.0 / self.fy, 0.0, 0.0);
        Some((ray, j))
    }
}

/// Pinhole with radial-tangential ("plumb bob") distortion `k1, k2, p1, p2, k3` as OpenCV and
/// EuRoC's `radial-tangential` define it (EuRoC gives `k3 = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RadTan {
    /// The intrinsics.
    pub pinhole: Pinhole,
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
}

impl RadTan {
    /// From intrinsics and `[k1, k2, p1, p2]` or `[k1, k2, p1, p2, k3]`.
    pub fn new(pinhole: Pinhole, coefficients: &[f64]) -> Result<Self> {
        if !(coefficients.len() == 4 || coefficients.len() == 5)
            || coefficients.iter().any(|c| !c.is_finite())
        {
            return Err(crate::Error::InvalidParameter {
                name: "radial-tangential coefficients",
                value: format!("{coefficients:?}"),
                reason: "need 4 or 5 finite numbers k1 k2 p1 p2 [k3]",
            });
        }
        Ok(Self {
            pinhole,
            k1: coefficients[0],
            k2: coefficients[1],
            p1: coefficients[2],
            p2: coefficients[3],
            k3: coefficients.get(4).copied().unwrap_or(0.0),
        })
    }

    /// Distorted normalised coordinates of undistorted ones, and the 2x2 Jacobian.
    pub fn distort(&self, xy: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let (x, y) = (xy.x, xy.y);
        let (k1, k2, k3, p1, p2) = (self.k1, self.k2, self.k3, self.p1, self.p2);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // d(radial)/d(r²)
        let dradial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x,
            2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y,
            2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y,
            radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// Undistorted normalised coordinates of distorted ones (Newton's method from the
    /// distorted point), with the Jacobian of the distortion there; `None` without convergence.
    pub fn undistort_normalized(&self, xd: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        if !xd.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut x = *xd;
        for _ in 0..MAX_NEWTON_STEPS {
            let (d, j) = self.distort(&x);
            let step = j.try_inverse()? * (d - xd);
            x -= step;
            if step.norm() < NEWTON_TOLERANCE {
                let (d, j) = self.distort(&x);
                return ((d - xd).norm() < 1e-9).then_some((x, j));
            }
        }
        None
    }
}

impl CameraModel for RadTan {
    fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        let (xy, _) = perspective(p)?;
        Some(self.pinhole.to_pixel(&self.distort(&xy).0))
    }

    fn project_jacobian(&self, p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (xy, jp) = perspective(p)?;
        let (d, jd) = self.distort(&xy);
        let k = Matrix2::new(self.pinhole.fx, 0.0, 0.0, self.pinhole.fy);
        Some((self.pinhole.to_pixel(&d), k * jd * jp))
    }

    fn unproject(&self, uv: &Vector2<f64>) -> Option<Vector3<f64>> {
        self.unproject_jacobian(uv).map(|(r, _)| r)
    }

    fn unproject_jacobian(&self, uv: &Vector2<f64>) -> Option<(Vector3<f64>, Matrix3x2<f64>)> {
        let (x, jd) = self.undistort_normalized(&self.pinhole.to_normalized(uv))?;
        let k_inv = Matrix2::new(1.0 / self.pinhole.fx, 0.0, 0.0, 1.0 / self.pinhole.fy);
        let top = jd.try_inverse()? * k_inv;
        let j = Matrix3x2::new(top[(0, 0)], top[(0, 1)], top[(1, 0)], top[(1, 1)], 0.0, 0.0);
        Some((Vector3::new(x.x, x.y, 1.0), j))
    }
}

/// The equidistant fisheye of Kannala and Brandt as `cv::fisheye`: `θ_d = θ (1 + k1 θ² + k2 θ⁴
/// + k3 θ⁶ + k4 θ⁸)` with θ the angle from the optical axis, pixel `K · θ_d · (x, y) / r`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct KannalaBrandt {
    /// The intrinsics.
    pub pinhole: Pinhole,
    /// `k1..k4`.
    pub k: [f64; 4],
}

/// Below this angle (or radius) the model is evaluated by its limit, the pinhole at the axis.
const SMALL_ANGLE: f64 = 1e-9;

impl KannalaBrandt {
    /// From intrinsics and `[k1, k2, k3, k4]`.
    pub fn new(pinhole: Pinhole, k: [f64; 4]) -> Result<Self> {
        if k.iter().any(|c| !c.is_finite()) {
            return Err(crate::Error::InvalidParameter {
                name: "Kannala-Brandt coefficients",
                value: format!("{k:?}"),
                reason: "must be finite",
            });
        }
        Ok(Self { pinhole, k })
    }

    /// `θ_d(θ)` and its derivative.
    fn theta_d(&self, t: f64) -> (f64, f64) {
        let [k1, k2, k3, k4] = self.k;
        let t2 = t * t;
        let poly = 1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)));
        let dpoly = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)));
        (t * poly, dpoly)
    }

    /// θ with `θ_d(θ) = td`, by Newton's method from `td` on `[0, π)`.
    fn solve_theta(&self, td: f64) -> Option<f64> {
        let mut t = td.min(std::f64::consts::PI - 1e-6);
        for _ in 0..MAX_NEWTON_STEPS {
            let (f, df) = self.theta_d(t);
            if df <= 0.0 {
                return None;
            }
            let step = (f - td) / df;
            t = (t - step).clamp(0.0, std::f64::consts::PI);
            if step.abs() < NEWTON_TOLERANCE {
                return (self.theta_d(t).0 - td).abs().lt(&1e-9).then_some(t);
            }
        }
        None
    }

    /// Distorted normalised coordinates `θ_d (x, y) / r` of a point and their Jacobian.
    fn distorted(&self, p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        if !p.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (x, y, z) = (p.x, p.y, p.z);
        let r2 = x * x + y * y;
        let r = r2.sqrt();
        if r < SMALL_ANGLE * z.abs().max(1e-300) {
            // On the axis: the pinhole limit (θ_d ≈ θ ≈ r/z).
            return perspective(p);
        }
        let t = r.atan2(z);
        let (td, dtd) = self.theta_d(t);
        let rho2 = r2 + z * z;
        // ∂θ/∂(x, y, z)
        let dt = [z * x / (r * rho2), z * y / (r * rho2), -r / rho2];
        let (ux, uy) = (x / r, y / r);
        let r3 = r2 * r;
        // ∂(x/r)/∂(x, y) and ∂(y/r)/∂(x, y)
        let dux = [y * y / r3, -x * y / r3, 0.0];
        let duy = [-x * y / r3, x * x / r3, 0.0];
        let mut j = Matrix2x3::zeros();
        for c in 0..3 {
            j[(0, c)] = dtd * dt[c] * ux + td * dux[c];
            j[(1, c)] = dtd * dt[c] * uy + td * duy[c];
        }
        Some((Vector2::new(td * ux, td * uy), j))
    }
}

impl CameraModel for KannalaBrandt {
    fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.distorted(p).map(|(m, _)| self.pinhole.to_pixel(&m))
    }

    fn project_jacobian(&self, p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (m, j) = self.distorted(p)?;
        let k = Matrix2::new(self.pinhole.fx, 0.0, 0.0, self.pinhole.fy);
        Some((self.pinhole.to_pixel(&m), k * j))
    }

    fn unproject(&self, uv: &Vector2<f64>) -> Option<Vector3<f64>> {
        self.unproject_jacobian(uv).map(|(r, _)| r)
    }

    fn unproject_jacobian(&self, uv: &Vector2<f64>) -> Option<(Vector3<f64>, Matrix3x2<f64>)> {
        let m = self.pinhole.to_normalized(uv);
        if !m.iter().all(|v| v.is_finite()) {
            return None;
        }
        let td = m.norm();
        let k_inv = Matrix2::new(1.0 / self.pinhole.fx, 0.0, 0.0, 1.0 / self.pinhole.fy);
        if td < SMALL_ANGLE {
            let j = Matrix3x2::new(1.0, 0.0, 0.0, 1.0, 0.0, 0.0) * k_inv;
            return Some((Vector3::new(m.x, m.y, 1.0).normalize(), j));
        }
        let t = self.solve_theta(td)?;
        let (_, dtd) = self.theta_d(t);
        let dt = 1.0 / dtd; // dθ/dθ_d
        let (s, c) = t.sin_cos();
        // ray = (σ m, cos θ) with σ = sin θ / θ_d
        let sigma = s / td;
        let dsigma = (c * dt * td - s) / (td * td);
        let g = m / td; // ∂θ_d/∂m
        let mut j = nalgebra::Matrix3x2::zeros();
        for col in 0..2 {
            j[(0, col)] = m.x * dsigma * g[col] + if col == 0 { sigma } else { 0.0 };
            j[(1, col)] = m.y * dsigma * g[col] + if col == 1 { sigma } else { 0.0 };
            j[(2, col)] = -s * dt * g[col];
        }
        Some((Vector3::new(sigma * m.x, sigma * m.y, c), j * k_inv))
    }
}

/// A distorted camera of either model, as read from a calibration file.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Camera {
    /// Pinhole with radial-tangential distortion.
    RadTan(RadTan),
    /// Equidistant fisheye.
    KannalaBrandt(KannalaBrandt),
}

/// `$body` on the model inside a [`Camera`], bound to `$model` (the same call for every
/// variant).
macro_rules! on_model {
    ($camera:expr, $model:ident => $body:expr) => {
        match $camera {
            Camera::RadTan($model) => $body,
            Camera::KannalaBrandt($model) => $body,
        }
    };
}

impl Camera {
    /// The intrinsics of the model.
    pub fn pinhole(&self) -> &Pinhole {
        on_model!(self, c => &c.pinhole)
    }

    /// First radial coefficient (OpenCV's stereo rectification uses it to guess a focal length).
    pub fn k1(&self) -> f64 {
        match self {
            Camera::RadTan(c) => c.k1,
            Camera::KannalaBrandt(c) => c.k[0],
        }
    }

    /// From EuRoC/Kalibr names: `pinhole` + `radial-tangential` (or `radtan`, `plumb_bob`)
    /// or `equidistant` (or `fisheye`, `kannala_brandt`), intrinsics `[fu, fv, cu, cv]`.
    pub fn from_kalibr(
        camera_model: &str,
        intrinsics: &[f64],
        distortion_model: &str,
        coefficients: &[f64],
    ) -> Result<Self> {
        let bad = |name, value: String, reason| crate::Error::InvalidParameter {
            name,
            value,
            reason,
        };
        if camera_model != "pinhole" {
            return Err(bad(
                "camera_model",
                camera_model.into(),
                "only pinhole is known",
            ));
        }
        let &[fx, fy, cx, cy] = intrinsics else {
            return Err(bad(
                "intrinsics",
                format!("{intrinsics:?}"),
                "need [fu, fv, cu, cv]",
            ));
        };
        let pinhole = Pinhole::new(fx, fy, cx, cy)?;
        match distortion_model {
            "radial-tangential" | "radtan" | "plumb_bob" => {
                Ok(Camera::RadTan(RadTan::new(pinhole, coefficients)?))
            }
            "equidistant" | "fisheye" | "kannala_brandt" => {
                let &[k1, k2, k3, k4] = coefficients else {
                    return Err(bad(
                        "equidistant coefficients",
                        format!("{coefficients:?}"),
                        "need [k1, k2, k3, k4]",
                    ));
                };
                Ok(Camera::KannalaBrandt(KannalaBrandt::new(
                    pinhole,
                    [k1, k2, k3, k4],
                )?))
            }
            other => Err(bad(
                "distortion_model",
                other.into(),
                "expected radial-tangential or equidistant",
            )),
        }
    }
}

impl CameraModel for Camera {
    fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        on_model!(self, c => c.project(p))
    }

    fn project_jacobian(&self, p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        on_model!(self, c => c.project_jacobian(p))
    }

    fn unproject(&self, uv: &Vector2<f64>) -> Option<Vector3<f64>> {
        on_model!(self, c => c.unproject(uv))
    }

    fn unproject_jacobian(&self, uv: &Vector2<f64>) -> Option<(Vector3<f64>, Matrix3x2<f64>)> {
        on_model!(self, c => c.unproject_jacobian(uv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{SMatrix, SVector};
    use proptest::prelude::*;

    fn euroc_cam0() -> Camera {
        let k = Pinhole::new(458.654, 457.296, 367.215, 248.375).unwrap();
        Camera::RadTan(
            RadTan::new(k, &[-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]).unwrap(),
        )
    }

    fn fisheye() -> Camera {
        let k = Pinhole::new(380.0, 381.0, 320.0, 240.0).unwrap();
        Camera::KannalaBrandt(KannalaBrandt::new(k, [0.01, -0.005, 0.002, -0.0005]).unwrap())
    }

    /// The central-difference Jacobian of `f` at `x` with step `h`.
    fn central_differences<const R: usize, const C: usize>(
        f: impl Fn(&SVector<f64, C>) -> SVector<f64, R>,
        x: &SVector<f64, C>,
        h: f64,
    ) -> SMatrix<f64, R, C> {
        let mut j = SMatrix::<f64, R, C>::zeros();
        for i in 0..C {
            let (mut a, mut b) = (*x, *x);
            a[i] += h;
            b[i] -= h;
            j.set_column(i, &((f(&a) - f(&b)) / (2.0 * h)));
        }
        j
    }

    proptest! {
        #[test]
        fn project_jacobians_match_differences(
            x in -0.8f64..0.8, y in -0.6f64..0.6, z in 0.5f64..5.0, fish in any::<bool>()
        ) {
            let c = if fish { fisheye() } else { euroc_cam0() };
            let p = Vector3::new(x * z, y * z, z);
            let (uv, j) = c.project_jacobian(&p).unwrap();
            prop_assert!((uv - c.project(&p).unwrap()).norm() < 1e-12);
            let n = central_differences(|p| c.project(p).unwrap(), &p, 1e-6);
            prop_assert!((j - n).norm() < 1e-5 * (1.0 + n.norm()), "{j} vs {n}");
        }

        #[test]
        fn unproject_inverts_project_with_jacobians(
            u in 0.0f64..752.0, v in 0.0f64..480.0, fish in any::<bool>()
        ) {
            let c = if fish { fisheye() } else { euroc_cam0() };
            let uv = Vector2::new(u, v);
            let (ray, j) = c.unproject_jacobian(&uv).unwrap();
            let back = c.project(&(ray * 2.5)).unwrap();
            prop_assert!((back - uv).norm() < 1e-7, "{back} vs {uv}");
            let n = central_differences(|uv| c.unproject(uv).unwrap(), &uv, 1e-4);
            prop_assert!((j - n).norm() < 1e-6 * (1.0 + n.norm()), "{j} vs {n}");
        }
    }

    #[test]
    fn kannala_brandt_on_and_near_the_axis() {
        let c = fisheye();
        let uv = c.project(&Vector3::new(0.0, 0.0, 2.0)).unwrap();
        assert!((uv - Vector2::new(320.0, 240.0)).norm() < 1e-12);
        let ray = c.unproject(&uv).unwrap();
        assert!((ray - Vector3::z()).norm() < 1e-12);
        // Wide angles (beyond 90°) still round-trip.
        let p = Vector3::new(1.0, 0.5, -0.2);
        let back = c.unproject(&c.project(&p).unwrap()).unwrap();
        assert!((back - p.normalize()).norm() < 1e-9);
    }

    #[test]
    fn undistortion_converges_at_the_image_corners() {
        let c = euroc_cam0();
        let k = *c.pinhole();
        for (u, v) in [(0.0, 0.0), (751.0, 0.0), (0.0, 479.0), (751.0, 479.0)] {
            let uv = Vector2::new(u, v);
            let und = c.undistort(&uv, &k).unwrap();
            let ray = k.unproject(&und).unwrap();
            assert!((c.project(&ray).unwrap() - uv).norm() < 1e-8);
            // barrel distortion: corners move outwards when undistorted
            assert!(
                (und - Vector2::new(k.cx, k.cy)).norm() > (uv - Vector2::new(k.cx, k.cy)).norm()
            );
        }
    }

    #[test]
    fn bad_input_gives_none_or_errors() {
        let c = euroc_cam0();
        assert!(c.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        assert!(c.project(&Vector3::new(f64::NAN, 0.0, 1.0)).is_none());
        assert!(c.unproject(&Vector2::new(f64::NAN, 1.0)).is_none());
        assert!(
            fisheye()
                .unproject(&Vector2::new(f64::INFINITY, 1.0))
                .is_none()
        );
        assert!(Pinhole::new(-1.0, 1.0, 0.0, 0.0).is_err());
        assert!(Camera::from_kalibr("pinhole", &[1.0, 1.0, 0.0], "radtan", &[0.0; 4]).is_err());
        assert!(Camera::from_kalibr("omni", &[1.0; 4], "radtan", &[0.0; 4]).is_err());
        assert!(Camera::from_kalibr("pinhole", &[1.0; 4], "radtan", &[0.0; 3]).is_err());
        assert!(Camera::from_kalibr("pinhole", &[1.0; 4], "equidistant", &[0.0; 4]).is_ok());
    }
}
