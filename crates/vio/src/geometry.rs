//! Two-view geometry of keyframes: the linear triangulation of a point seen in two views and
//! the epipolar line of a keypoint in another view; the models of a monocular start from
//! correspondences alone in [`two_view`].

use nalgebra::{Matrix3, Matrix4, Vector2, Vector3};
use slam_optim::lie::{LieGroup, Se3};

pub mod two_view;

/// The point seen along the unit-plane rays `x1 = (u1, v1, 1)` from `t_1w` and `x2` from `t_2w`
/// by the linear (DLT) triangulation of ORB-SLAM2's `Triangulate`: the right singular vector of
/// the four epipolar equations. `None` when it lies at infinity or the rays are degenerate.
pub fn triangulate(
    x1: &Vector2<f64>,
    t_1w: &Se3,
    x2: &Vector2<f64>,
    t_2w: &Se3,
) -> Option<Vector3<f64>> {
    let rows = |x: &Vector2<f64>, t: &Se3| {
        let p = t.matrix();
        let (r0, r1, r2) = (p.row(0), p.row(1), p.row(2));
        [r2 * x.x - r0, r2 * x.y - r1]
    };
    let [a0, a1] = rows(x1, t_1w);
    let [a2, a3] = rows(x2, t_2w);
    let a = Matrix4::from_rows(&[a0, a1, a2, a3]);
    let svd = a.svd(false, true);
    let v_t = svd.v_t?;
    // The singular vector of the smallest singular value.
    let (smallest, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let h = v_t.row(smallest);
    if h[3].abs() < 1e-12 || !h[3].is_finite() {
        return None;
    }
    let p = Vector3::new(h[0], h[1], h[2]) / h[3];
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// The fundamental matrix `F₂₁` mapping a pixel of view 1 to its epipolar line in view 2
/// (`x₂ᵀ F₂₁ x₁ = 0`), from the poses and the two pinholes `k1`, `k2`.
pub fn fundamental(t_1w: &Se3, k1: &Matrix3<f64>, t_2w: &Se3, k2: &Matrix3<f64>) -> Matrix3<f64> {
    let t_21 = t_2w.compose(&t_1w.inverse());
    let r = t_21.rotation.matrix();
    let t = t_21.translation;
    let skew = Matrix3::new(0.0, -t.z, t.y, t.z, 0.0, -t.x, -t.y, t.x, 0.0);
    let (Some(k1_inv), Some(k2_inv)) = (k1.try_inverse(), k2.try_inverse()) else {
        return Matrix3::zeros();
    };
    k2_inv.transpose() * skew * r * k1_inv
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    fn unit_plane(t_cw: &Se3, p: &Vector3<f64>) -> Vector2<f64> {
        let pc = t_cw.act(p);
        Vector2::new(pc.x / pc.z, pc.y / pc.z)
    }

    #[test]
    fn triangulates_the_point_two_views_see() {
        let t_1w = Se3::exp(&Vector6::new(0.02, -0.05, 0.01, 0.1, 0.0, 0.2));
        let t_2w = Se3::exp(&Vector6::new(-0.03, 0.04, 0.02, -0.4, 0.05, 0.1));
        for p in [Vector3::new(0.3, -0.2, 4.0), Vector3::new(-1.0, 0.5, 12.0)] {
            let x1 = unit_plane(&t_1w, &p);
            let x2 = unit_plane(&t_2w, &p);
            let q = triangulate(&x1, &t_1w, &x2, &t_2w).unwrap();
            assert!((q - p).norm() < 1e-9 * p.norm(), "{q} vs {p}");
        }
        // Two views from the same centre see no depth: whatever comes back lies on the ray
        // (the parallax checks of the callers reject such pairs before).
        let x = Vector2::new(0.1, 0.2);
        if let Some(p) = triangulate(&x, &t_1w, &x, &t_1w) {
            assert!((unit_plane(&t_1w, &p) - x).norm() < 1e-9);
        }
    }

    #[test]
    fn corresponding_pixels_lie_on_their_epipolar_lines() {
        let k = Matrix3::new(400.0, 0.0, 320.0, 0.0, 410.0, 240.0, 0.0, 0.0, 1.0);
        let t_1w = Se3::exp(&Vector6::new(0.02, -0.05, 0.01, 0.1, 0.0, 0.2));
        let t_2w = Se3::exp(&Vector6::new(-0.03, 0.04, 0.02, -0.4, 0.05, 0.1));
        let f = fundamental(&t_1w, &k, &t_2w, &k);
        for p in [Vector3::new(0.3, -0.2, 4.0), Vector3::new(-1.0, 0.5, 12.0)] {
            let pixel = |t: &Se3| {
                let x = unit_plane(t, &p);
                k * Vector3::new(x.x, x.y, 1.0)
            };
            let (x1, x2) = (pixel(&t_1w), pixel(&t_2w));
            let line = f * x1;
            let distance = x2.dot(&line) / line.xy().norm();
            assert!(distance.abs() < 1e-9, "{distance}");
        }
    }
}
