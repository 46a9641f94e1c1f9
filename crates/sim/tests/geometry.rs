//! Rendered images against the exact geometry: stereo disparity vs ground-truth depth (rectified
//! rig, and raw distorted images rectified with the known calibration), RGB-D depth vs the
//! world's surfaces.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use slam_camera::{CameraCalibration, CameraModel};
use slam_sim::{Renderer, StereoRig, camera};

mod common;

use common::{rectified_rig, simulate};

/// Block-matching disparity of left pixel `(u, v)` along the same row of `right`: ZNCC of a
/// 11x11 window over integer disparities, refined by a parabola. `None` if ambiguous or weak.
fn disparity(left: &[u8], right: &[u8], w: usize, u: usize, v: usize, max_d: usize) -> Option<f64> {
    const R: usize = 5;
    let patch = |img: &[u8], cu: usize| -> Vec<f64> {
        let mut p = Vec::with_capacity((2 * R + 1) * (2 * R + 1));
        for y in v - R..=v + R {
            for x in cu - R..=cu + R {
                p.push(img[y * w + x] as f64);
            }
        }
        let m = p.iter().sum::<f64>() / p.len() as f64;
        let s = p.iter().map(|x| (x - m).powi(2)).sum::<f64>().sqrt();
        p.iter().map(|x| (x - m) / s.max(1e-9)).collect()
    };
    let a = patch(left, u);
    if a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let scores: Vec<f64> = (0..=max_d.min(u - R))
        .map(|d| a.iter().zip(patch(right, u - d)).map(|(x, y)| x * y).sum())
        .collect();
    let (best, &score) = scores
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(y.1))?;
    // Unique and strong: no other disparity (beyond ±2) comes close.
    let second = scores
        .iter()
        .enumerate()
        .filter(|(d, _)| d.abs_diff(best) > 2)
        .map(|(_, s)| *s)
        .fold(f64::MIN, f64::max);
    if score < 0.9 || second > 0.8 * score || best == 0 || best + 1 >= scores.len() {
        return None;
    }
    let (l, c, r) = (scores[best - 1], scores[best], scores[best + 1]);
    Some(best as f64 + 0.5 * (l - r) / (l - 2.0 * c + r))
}

/// Median absolute error between block-matched and true disparities over a grid of textured
/// points with smooth depth; also returns how many points were measured.
fn disparity_errors(
    left: &[u8],
    right: &[u8],
    depth: &[f32],
    w: usize,
    h: usize,
    fb: f64,
) -> (f64, usize) {
    let mut errors = Vec::new();
    for v in (20..h - 20).step_by(9) {
        for u in (130..w - 20).step_by(9) {
            let z = depth[v * w + u] as f64;
            // Away from depth discontinuities: the whole window within 1% of the centre depth.
            let smooth = (v - 6..=v + 6)
                .all(|y| (u - 6..=u + 6).all(|x| ((depth[y * w + x] as f64) - z).abs() < 0.01 * z));
            if z <= 0.0 || !smooth {
                continue;
            }
            if let Some(d) = disparity(left, right, w, u, v, 120) {
                errors.push((d - fb / z).abs());
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    (
        errors
            .get(errors.len() / 2)
            .copied()
            .unwrap_or(f64::INFINITY),
        errors.len(),
    )
}

#[test]
fn rectified_stereo_disparity_equals_ground_truth() {
    let sim = simulate("indoor-easy-rectified", 3.0, 11);
    let (_, fb) = rectified_rig();
    for index in [0, 25, 50] {
        let f = sim.frame(index).unwrap();
        let (median, n) = disparity_errors(&f.images[0], &f.images[1], &f.depths[0], 752, 480, fb);
        assert!(n > 300, "frame {index}: only {n} points");
        assert!(
            median < 0.3,
            "frame {index}: median disparity error {median} px"
        );
        eprintln!("rectified frame {index}: median |error| {median:.3} px over {n} points");
    }
}

/// Bilinear sample of an 8-bit image at `(x, y)` (pixel centres at integers).
fn bilinear(img: &[u8], w: usize, h: usize, x: f64, y: f64) -> Option<f64> {
    if !(x >= 0.0 && y >= 0.0 && x < (w - 1) as f64 && y < (h - 1) as f64) {
        return None;
    }
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let p = |xx: usize, yy: usize| img[yy * w + xx] as f64;
    Some(
        (p(x0, y0) * (1.0 - fx) + p(x0 + 1, y0) * fx) * (1.0 - fy)
            + (p(x0, y0 + 1) * (1.0 - fx) + p(x0 + 1, y0 + 1) * fx) * fy,
    )
}

/// Remaps a raw (distorted) image into the rectified camera `rect` with the raw calibration.
fn rectify(img: &[u8], raw: &CameraCalibration, rect: &CameraCalibration) -> Vec<u8> {
    let r_raw_rect = raw.t_bc.to_isometry().rotation.inverse() * rect.t_bc.to_isometry().rotation;
    let k = rect.camera.pinhole();
    let (w, h) = (rect.resolution.0 as usize, rect.resolution.1 as usize);
    let (raw_w, raw_h) = (raw.resolution.0 as usize, raw.resolution.1 as usize);
    let mut out = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let ray = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let px = raw.camera.project(&(r_raw_rect * ray));
            let value = px.and_then(|p| bilinear(img, raw_w, raw_h, p.x, p.y));
            out[v * w + u] = value.map_or(0, |g| g.round() as u8);
        }
    }
    out
}

#[test]
fn raw_stereo_rectified_with_the_calibration_has_exact_disparity() {
    let sim = simulate("indoor-easy", 3.0, 12);
    let (raw, (rect, fb)) = (StereoRig::euroc(), rectified_rig());
    let depth_renderer = Renderer::new(&rect.left, 1);
    for index in [10, 40] {
        let f = sim.frame(index).unwrap();
        let left = rectify(&f.images[0], &raw.left, &rect.left);
        let right = rectify(&f.images[1], &raw.right, &rect.right);
        let t_wc = sim.state(f.stamp).t_wb() * rect.left.t_bc.to_isometry();
        let depth = depth_renderer.render(&sim.world, &t_wc).depth;
        let (median, n) = disparity_errors(&left, &right, &depth, 752, 480, fb);
        assert!(n > 300, "frame {index}: only {n} points");
        assert!(
            median < 0.3,
            "frame {index}: median disparity error {median} px"
        );
        eprintln!("raw->rectified frame {index}: median |error| {median:.3} px over {n} points");
    }
}

#[test]
fn rgbd_depth_is_the_distance_to_the_surfaces() {
    let sim = simulate("rgbd-easy", 2.0, 13);
    let cam = camera::tum_rgbd();
    let k = *cam.camera.pinhole();
    let width = cam.resolution.0 as usize;
    for index in [0, 30] {
        let f = sim.frame(index).unwrap();
        let t_wc = sim.camera_pose(0, f.stamp).unwrap();
        let mut checked = 0;
        for (i, &z) in f.depths[0].iter().enumerate().step_by(101) {
            let (u, v) = ((i % width) as f64, (i / width) as f64);
            assert!(z > 0.0, "the room is closed");
            // Back-project, and check the point is on a quad of the world.
            let p_c = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0) * z as f64;
            let p = t_wc * Point3::from(p_c);
            let on_quad = sim.world.quads.iter().any(|q| {
                let n = q.normal();
                let d = p - q.origin;
                let (s, r) = (
                    d.dot(&q.u) / q.u.norm_squared(),
                    d.dot(&q.v) / q.v.norm_squared(),
                );
                n.dot(&d).abs() < 2e-6 * z as f64
                    && (-1e-6..=1.0 + 1e-6).contains(&s)
                    && (-1e-6..=1.0 + 1e-6).contains(&r)
            });
            assert!(on_quad, "pixel ({u}, {v}) depth {z}: {p:?} on no quad");
            checked += 1;
        }
        assert!(checked > 2000);
    }
    // Looking straight down at the floor from 1.5 m, every pixel has depth 1.5.
    let down = Isometry3::from_parts(
        Vector3::new(0.2, -0.1, 1.5).into(),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.4),
    );
    let img = Renderer::new(&cam, 4).render(&sim.world, &down);
    assert!(
        img.depth.iter().all(|&z| (z - 1.5).abs() < 1e-6),
        "fronto-parallel floor"
    );
}
