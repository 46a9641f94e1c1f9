//! The camera side of the reprojection factors: one weighted observation of a point at a
//! camera-frame position `pc`, whatever parametrises the pose that puts the point there.

use crate::camera::{Information, Measurement, StereoPinhole, projection_jacobian, residual};
use crate::factor::EvalError;
use nalgebra::{Matrix3, Vector3};

/// A measurement in a rectified pinhole camera with its [`Information`]; the factors chain
/// its rows into their variables.
#[derive(Debug, Clone)]
pub(crate) struct WeightedObservation {
    camera: StereoPinhole,
    measurement: Measurement,
    information: Information,
    /// `√(1/σ²)` of the [decorrelated](Information::decorrelate) rows.
    sqrt_weights: [f64; 3],
}

impl WeightedObservation {
    pub(crate) fn new(
        camera: StereoPinhole,
        measurement: Measurement,
        information: Information,
    ) -> Self {
        Self {
            camera,
            measurement,
            information,
            sqrt_weights: information.weights().map(f64::sqrt),
        }
    }

    /// Rows of the residual: 2 monocular, 3 stereo.
    pub(crate) fn rows(&self) -> usize {
        self.measurement.rows()
    }

    /// Writes the whitened residual `measurement − projection` of `pc` into `out` (its
    /// [`rows`](Self::rows) long). Fails when the point is not in front of the camera (depth ≤ ε
    /// or NaN).
    pub(crate) fn whitened_residual(
        &self,
        pc: &Vector3<f64>,
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let r = residual(&self.camera, pc, &self.measurement).ok_or_else(|| {
            EvalError(format!(
                "point is not in front of the camera (depth {})",
                pc.z
            ))
        })?;
        let r = self.information.decorrelate([r.x, r.y, r.z]);
        for ((o, r), w) in out.iter_mut().zip(r).zip(self.sqrt_weights) {
            *o = w * r;
        }
        Ok(())
    }

    /// The rows of `∂projection/∂pc · d_pc` (`d_pc` the camera-frame point's derivative by
    /// some 3-vector, e.g. `R_cw` for a world point), decorrelated, each with its `√(1/σ²)`:
    /// the whitened residual's derivative is minus the row times the weight.
    pub(crate) fn projection_rows(
        &self,
        pc: &Vector3<f64>,
        d_pc: &Matrix3<f64>,
    ) -> impl Iterator<Item = (Vector3<f64>, f64)> {
        let m = projection_jacobian(&self.camera, pc) * d_pc;
        let rows = self
            .information
            .decorrelate([0, 1, 2].map(|i| m.row(i).transpose()));
        rows.into_iter().zip(self.sqrt_weights).take(self.rows())
    }
}
