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
