//! The simulated cameras as slam-camera calibrations: EuRoC's stereo pair (raw, and as an ideal
//! rectified rig) and a TUM-like RGB-D camera.

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use slam_camera::{Camera, CameraCalibration, Pinhole, RadTan};
use slam_optim::lie::Se3;

/// A radial-tangential camera with coefficients `[k1, k2, p1, p2]` (all zero: an ideal pinhole).
fn radtan(fx: f64, fy: f64, cx: f64, cy: f64, [k1, k2, p1, p2]: [f64; 4]) -> Camera {
    Camera::RadTan(RadTan {
        pinhole: Pinhole { fx, fy, cx, cy },
        k1,
        k2,
        p1,
        p2,
        k3: 0.0,
    })
}

/// `T_bc` from a row-major 4x4 matrix whose rotation part is orthonormalised (EuRoC's
/// calibration rotations are orthonormal to about 1e-9 only).
fn t_bc_from_rows(m: [f64; 16]) -> Se3 {
    let m = Matrix4::from_row_slice(&m);
    let r = Matrix3::from(m.fixed_view::<3, 3>(0, 0));
    let rotation = UnitQuaternion::from_matrix_eps(&r, 1e-12, 100, UnitQuaternion::identity());
    Se3::from_isometry(&Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rotation,
    ))
}

/// EuRoC's cam0 (VI-Sensor MT9M034, 752x480 at 20 Hz): intrinsics, distortion and `T_BS` from
/// its sensor.yaml.
pub fn euroc_cam0() -> CameraCalibration {
    CameraCalibration {
        camera: radtan(
            458.654,
            457.296,
            367.215,
            248.375,
            [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05],
        ),
        resolution: (752, 480),
        rate_hz: 20.0,
        t_bc: t_bc_from_rows([
            0.0148655429818,
            -0.999880929698,
            0.00414029679422,
            -0.0216401454975, //
            0.999557249008,
            0.0149672133247,
            0.025715529948,
            -0.064676986768, //
            -0.0257744366974,
            0.00375618835797,
            0.999660727178,
            0.00981073058949, //
            0.0,
            0.0,
            0.0,
            1.0,
        ]),
    }
}

/// EuRoC's cam1, from its sensor.yaml.
pub fn euroc_cam1() -> CameraCalibration {
    CameraCalibration {
        camera: radtan(
            457.587,
            456.134,
            379.999,
            255.238,
            [-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05],
        ),
        t_bc: t_bc_from_rows([
            0.0125552670891,
            -0.999755099723,
            0.0182237714554,
            -0.0198435579556, //
            0.999598781151,
            0.0130119051815,
            0.0251588363115,
            0.0453689425024, //
            -0.0253898008918,
            0.0179005838253,
            0.999517347078,
            0.00786212447038, //
            0.0,
            0.0,
            0.0,
            1.0,
        ]),
        ..euroc_cam0()
    }
}

/// A TUM-like RGB-D camera (640x480, 30 Hz, the ROS default Kinect intrinsics
/// fx = fy = 525, cx = 319.5, cy = 239.5, no distortion), mounted where EuRoC's cam0 is.
pub fn tum_rgbd() -> CameraCalibration {
    CameraCalibration {
        camera: radtan(525.0, 525.0, 319.5, 239.5, [0.0; 4]),
        resolution: (640, 480),
        rate_hz: 30.0,
        t_bc: euroc_cam0().t_bc,
    }
}

/// A stereo pair.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StereoRig {
    /// Left camera (cam0).
    pub left: CameraCalibration,
    /// Right camera (cam1).
    pub right: CameraCalibration,
}

/// Common pinhole of EuRoC's rig after stereo rectification, as published with ORB-SLAM2's
/// EuRoC settings.
const EUROC_RECTIFIED: (f64, f64, f64) = (435.2047, 367.4517, 252.2009);

impl StereoRig {
    /// EuRoC's raw (distorted, unrectified) stereo pair.
    pub fn euroc() -> Self {
        StereoRig {
            left: euroc_cam0(),
            right: euroc_cam1(),
        }
    }

    /// EuRoC's pair as an ideal rectified rig: both cameras share one orientation whose x axis
    /// is the baseline (so epipolar lines are image rows), the optical axis as close as possible
    /// to the mean of the raw ones, the camera centres of the raw cameras, and ORB-SLAM2's
    /// rectified pinhole (fx = fy = 435.2047, cx = 367.4517, cy = 252.2009, no distortion).
    pub fn euroc_rectified() -> Self {
        let (f, cx, cy) = EUROC_RECTIFIED;
        Self::rectify(&Self::euroc(), f, cx, cy)
    }

    /// The ideal rectified rig of `raw` with the common pinhole `(f, cx, cy)` and the raw image
    /// size (a simulated rig that needs no remapping; slam-camera's `StereoRectification`
    /// computes the remap of a real one).
    pub fn rectify(raw: &StereoRig, f: f64, cx: f64, cy: f64) -> Self {
        let c0 = raw.left.t_bc.translation;
        let c1 = raw.right.t_bc.translation;
        let x = (c1 - c0).normalize();
        let z_mean =
            raw.left.t_bc.rotation.act(&Vector3::z()) + raw.right.t_bc.rotation.act(&Vector3::z());
        let z = (z_mean - x * x.dot(&z_mean)).normalize();
        let y = z.cross(&x);
        let r_b_rect = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        let rotation = UnitQuaternion::from_rotation_matrix(&r_b_rect);
        let rectified = |cam: &CameraCalibration| CameraCalibration {
            camera: radtan(f, f, cx, cy, [0.0; 4]),
            t_bc: Se3::from_isometry(&Isometry3::from_parts(
                cam.t_bc.translation.into(),
                rotation,
            )),
            ..*cam
        };
        StereoRig {
            left: rectified(&raw.left),
            right: rectified(&raw.right),
        }
    }

    /// Distance between the camera centres, metres.
    pub fn baseline(&self) -> f64 {
        (self.right.t_bc.translation - self.left.t_bc.translation).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_camera::CameraModel;

    #[test]
    fn rectified_rig_matches_orbslam2_reference() {
        let rig = StereoRig::euroc_rectified();
        let fx = rig.left.camera.pinhole().fx;
        // fx·baseline published with ORB-SLAM2's EuRoC settings: 47.9064.
        assert!(
            (fx * rig.baseline() - 47.9064).abs() < 0.01,
            "{}",
            fx * rig.baseline()
        );
        // cam1's centre is on the rectified x axis of cam0.
        let t_c0c1 = rig.left.t_bc.to_isometry().inverse() * rig.right.t_bc.to_isometry();
        let t = t_c0c1.translation.vector;
        assert!(t.y.abs() < 1e-12 && t.z.abs() < 1e-12 && t.x > 0.0);
        assert!(t_c0c1.rotation.angle() < 1e-12);
        // The rectified optical axis is within a degree of the raw ones.
        let z = rig.left.t_bc.rotation.act(&Vector3::z());
        assert!(z.angle(&euroc_cam0().t_bc.rotation.act(&Vector3::z())) < 0.02);
        // No distortion left: a pixel's ray is the pinhole's.
        let uv = nalgebra::Vector2::new(3.0, 470.0);
        let ray = rig.left.camera.unproject(&uv).unwrap();
        assert_eq!(ray.xy(), rig.left.camera.pinhole().to_normalized(&uv));
    }

    #[test]
    fn euroc_extrinsics_as_in_sensor_yaml() {
        let t = euroc_cam0().t_bc.matrix();
        assert!(
            (t[(0, 1)] + 0.999880929698).abs() < 1e-8 && (t[(1, 3)] + 0.064676986768).abs() < 1e-15
        );
    }
}
