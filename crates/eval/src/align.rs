//! Umeyama's least-squares similarity between two point sets (Umeyama 1991), as evo's
//! `geometry.umeyama_alignment`.

use nalgebra::{Matrix3, Vector3};
use slam_optim::lie::{Sim3, So3};

use crate::error::{Error, Result};

/// The alignment applied to the estimate before computing errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Alignment {
    /// Rotation and translation (evo `-a`).
    #[default]
    Se3,
    /// Rotation, translation and scale (evo `-as`), for monocular estimates.
    Sim3,
    /// No alignment.
    None,
}

impl std::str::FromStr for Alignment {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "se3" => Ok(Self::Se3),
            "sim3" => Ok(Self::Sim3),
            "none" => Ok(Self::None),
            other => Err(format!("unknown alignment {other:?} (se3, sim3, none)")),
        }
    }
}

/// The similarity `S` minimising `Σ |y_i - S x_i|²` (scale fixed to 1 unless `with_scale`).
/// Needs at least two distinct points; collinear points are fine in 3D as long as the
/// cross-covariance has rank two, otherwise (like evo) it is an error.
pub fn umeyama(x: &[Vector3<f64>], y: &[Vector3<f64>], with_scale: bool) -> Result<Sim3> {
    if x.len() != y.len() || x.is_empty() {
        return Err(Error::Invalid(format!(
            "alignment needs two equally long, non-empty point sets (found {} and {})",
            x.len(),
            y.len()
        )));
    }
    let n = x.len() as f64;
    let mean = |p: &[Vector3<f64>]| p.iter().sum::<Vector3<f64>>() / n;
    let (mean_x, mean_y) = (mean(x), mean(y));
    let mut sigma_x = 0.0;
    let mut cov = Matrix3::zeros();
    for (a, b) in x.iter().zip(y) {
        let (dx, dy) = (a - mean_x, b - mean_y);
        sigma_x += dx.norm_squared();
        cov += dy * dx.transpose();
    }
    sigma_x /= n;
    cov /= n;
    if !cov.iter().all(|v| v.is_finite()) {
        return Err(Error::Invalid(
            "non-finite positions in the alignment".into(),
        ));
    }
    let svd = cov.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::Invalid("SVD of the cross-covariance failed".into()));
    };
    let d = svd.singular_values;
    if d.iter().filter(|&&s| s > f64::EPSILON).count() < 2 {
        return Err(Error::Invalid(
            "degenerate covariance rank, Umeyama alignment is not possible".into(),
        ));
    }
    // Flip the direction of the smallest singular value for a proper rotation (Kabsch).
    let mut s = Vector3::repeat(1.0);
    if u.determinant() * v_t.determinant() < 0.0 {
        s[d.imin()] = -1.0;
    }
    let r = u * Matrix3::from_diagonal(&s) * v_t;
    let c = if with_scale { d.dot(&s) / sigma_x } else { 1.0 };
    let t = mean_y - r * mean_x * c;
    Ok(Sim3::new(So3::from_matrix(&r), t, c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use slam_optim::lie::LieGroup;

    #[test]
    fn recovers_a_similarity() {
        let x: Vec<Vector3<f64>> = (0..20)
            .map(|i| {
                let t = i as f64;
                Vector3::new(t.sin(), (0.3 * t).cos(), 0.1 * t)
            })
            .collect();
        let truth = Sim3::new(
            So3::exp(&Vector3::new(0.3, -1.2, 2.0)),
            Vector3::new(1.0, 2.0, -3.0),
            2.5,
        );
        let y: Vec<Vector3<f64>> = x.iter().map(|p| truth.act(p)).collect();
        let s = umeyama(&x, &y, true).expect("aligned");
        assert_relative_eq!(s.scale, 2.5, epsilon = 1e-12);
        assert_relative_eq!(s.translation, truth.translation, epsilon = 1e-12);
        assert_relative_eq!(
            s.rotation.matrix(),
            truth.rotation.matrix(),
            epsilon = 1e-12
        );
        let rigid = umeyama(&x, &y, false).expect("aligned");
        assert_eq!(rigid.scale, 1.0);
        assert_relative_eq!(
            rigid.rotation.matrix(),
            truth.rotation.matrix(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let p = vec![Vector3::new(1.0, 2.0, 3.0); 5];
        assert!(umeyama(&p, &p, true).is_err());
        assert!(umeyama(&[], &[], false).is_err());
        let nan = vec![
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::zeros(),
            Vector3::x(),
        ];
        assert!(umeyama(&nan, &nan, false).is_err());
    }
}
