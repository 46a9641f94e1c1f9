//! Constructed frames for the unit tests, benchmarks and fuzz seeds (behind the `synthetic`
//! feature): exact projections of known points with distinct descriptors, so that what decides
//! an outcome is the geometry, not the feature extraction.

use nalgebra::Vector3;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::Se3;
use slam_orb::{Descriptor, Features, KeyPoint};

use crate::frame::Frame;

/// A pinhole stereo camera of 640x480 pixels, 400 px focal length, 10 cm baseline.
pub const CAMERA: StereoPinhole = StereoPinhole {
    fx: 400.0,
    fy: 400.0,
    cx: 320.0,
    cy: 240.0,
    bf: 40.0,
};

/// A pseudo-random descriptor per point (xorshift): distinct points are ~128 bits apart.
pub fn descriptor(seed: u64) -> Descriptor {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    std::array::from_fn(|_| {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s as u8
    })
}

/// The frame `id` of `camera` seeing `points` from `t_cw`: a level-0 keypoint (angle 0) with
/// the point's descriptor at each projection inside the 640x480 image, with its depth and right
/// column when `with_depth`.
pub fn observe(
    id: u64,
    camera: StereoPinhole,
    t_cw: &Se3,
    points: &[Vector3<f64>],
    with_depth: bool,
) -> Frame {
    let (mut keypoints, mut descriptors, mut u_right, mut depth) = (vec![], vec![], vec![], vec![]);
    for (k, p) in points.iter().enumerate() {
        let pc = t_cw.act(p);
        let u = camera.fx * pc.x / pc.z + camera.cx;
        let v = camera.fy * pc.y / pc.z + camera.cy;
        if pc.z <= 0.1 || !(0.0..640.0).contains(&u) || !(0.0..480.0).contains(&v) {
            continue;
        }
        keypoints.push(KeyPoint {
            x: u as f32,
            y: v as f32,
            size: 31.0,
            angle: 0.0,
            response: 1.0,
            octave: 0,
        });
        descriptors.push(descriptor(k as u64));
        u_right.push(with_depth.then(|| (u - camera.bf / pc.z) as f32));
        depth.push(with_depth.then_some(pc.z as f32));
    }
    let features = Features {
        keypoints,
        descriptors,
    };
    let scales = (0..8).map(|l| 1.2f32.powi(l)).collect();
    let mut frame = Frame::assemble(
        id,
        id as f64 * 0.1,
        camera,
        features,
        u_right,
        depth,
        [0.0, 640.0, 0.0, 480.0],
        scales,
    );
    frame.t_cw = Some(*t_cw);
    frame
}

/// Two monocular views of the same points (no depth): the reference at the origin, the current
/// camera at `t_cr`, each keypoint the point's projection plus Gaussian noise of `noise_px`
/// pixels per axis; a fraction `outliers` of the current keypoints is replaced by a uniformly
/// random pixel. Only the points in front of both views and inside both images are kept.
#[derive(Debug, Clone)]
pub struct MonocularPair {
    /// The first view, `T_cw` the identity.
    pub reference: Frame,
    /// The second view, `T_cw = t_cr`.
    pub current: Frame,
    /// `(reference keypoint, current keypoint)`.
    pub matches: Vec<(usize, usize)>,
    /// The point of each match (of the outliers too), reference camera frame.
    pub points: Vec<Vector3<f64>>,
    /// Which matches are outliers.
    pub outlier: Vec<bool>,
}

impl MonocularPair {
    /// The pair of [`CAMERA`] seeing `points`, drawn from `seed`.
    pub fn new(
        points: &[Vector3<f64>],
        t_cr: &Se3,
        noise_px: f64,
        outliers: f64,
        seed: u64,
    ) -> Self {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let gaussian = |rng: &mut rand_chacha::ChaCha8Rng| {
            // Box-Muller.
            let (a, b): (f64, f64) = (rng.random(), rng.random());
            (-2.0 * (1.0 - a).ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let c = CAMERA;
        let project = |pc: Vector3<f64>| {
            let (u, v) = (c.fx * pc.x / pc.z + c.cx, c.fy * pc.y / pc.z + c.cy);
            (pc.z > 0.1 && (0.0..640.0).contains(&u) && (0.0..480.0).contains(&v)).then_some((u, v))
        };
        let keypoint = |(u, v): (f64, f64)| KeyPoint {
            x: u as f32,
            y: v as f32,
            size: 31.0,
            angle: 0.0,
            response: 1.0,
            octave: 0,
        };
        let (mut k1, mut k2, mut kept, mut outlier) = (vec![], vec![], vec![], vec![]);
        for p in points {
            let (Some(x1), Some(x2)) = (project(*p), project(t_cr.act(p))) else {
                continue;
            };
            let x1 = (
                x1.0 + noise_px * gaussian(&mut rng),
                x1.1 + noise_px * gaussian(&mut rng),
            );
            let wrong = rng.random::<f64>() < outliers;
            let x2 = if wrong {
                (rng.random_range(0.0..640.0), rng.random_range(0.0..480.0))
            } else {
                (
                    x2.0 + noise_px * gaussian(&mut rng),
                    x2.1 + noise_px * gaussian(&mut rng),
                )
            };
            k1.push(keypoint(x1));
            k2.push(keypoint(x2));
            kept.push(*p);
            outlier.push(wrong);
        }
        let frame = |id: u64, keypoints: Vec<KeyPoint>, t_cw: Se3| {
            let n = keypoints.len();
            let features = Features {
                keypoints,
                descriptors: (0..n as u64).map(descriptor).collect(),
            };
            let scales = (0..8).map(|l| 1.2f32.powi(l)).collect();
            let mut frame = Frame::assemble(
                id,
                id as f64 * 0.1,
                StereoPinhole { bf: 0.0, ..c },
                features,
                vec![None; n],
                vec![None; n],
                [0.0, 640.0, 0.0, 480.0],
                scales,
            );
            frame.t_cw = Some(t_cw);
            frame
        };
        let n = kept.len();
        Self {
            reference: frame(0, k1, Se3::from_translation(Vector3::zeros())),
            current: frame(1, k2, *t_cr),
            matches: (0..n).map(|i| (i, i)).collect(),
            points: kept,
            outlier,
        }
    }
}

/// `n` points drawn from `seed` at depths `4 ≤ z ≤ 10` m of the origin camera, inside
/// [`CAMERA`]'s view (`|x/z| ≤ 0.62`, `|y/z| ≤ 0.45`): a scene with depth.
pub fn points_with_depth(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let z = rng.random_range(4.0..10.0);
            let (x, y): (f64, f64) = (rng.random_range(-0.62..0.62), rng.random_range(-0.45..0.45));
            Vector3::new(x * z, y * z, z)
        })
        .collect()
}
