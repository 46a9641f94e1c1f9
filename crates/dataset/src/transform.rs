//! Rigid transforms as calibration files write them (4x4 matrices), checked before use.

use nalgebra::{Matrix3, Matrix4, RowVector4};
use slam_optim::lie::{Se3, So3};

/// How far from orthonormal a written rotation may be: files print 6 to 16 digits.
const ROTATION_TOLERANCE: f64 = 1e-4;

/// `m` as an [`Se3`] when it is a finite rigid transform (last row `0 0 0 1`, a rotation
/// block orthonormal with determinant 1 to the files' precision), else why not.
pub(crate) fn rigid(m: &Matrix4<f64>) -> Result<Se3, &'static str> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err("not all numbers are finite");
    }
    if m.fixed_view::<1, 4>(3, 0) != RowVector4::new(0.0, 0.0, 0.0, 1.0) {
        return Err("the last row must be 0 0 0 1");
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    if (r.transpose() * r - Matrix3::identity()).amax() > ROTATION_TOLERANCE
        || (r.determinant() - 1.0).abs() > ROTATION_TOLERANCE
    {
        return Err("the 3x3 block is not a rotation");
    }
    Ok(Se3::new(
        So3::from_matrix(&r),
        m.fixed_view::<3, 1>(0, 3).into_owned(),
    ))
}
