//! Points tracked by runs of consecutive cameras: how the bundle-adjustment scenes choose which
//! cameras observe each generated point.

use crate::camera::StereoPinhole;
use crate::lie::Se3;
use nalgebra::{Vector2, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::ops::RangeInclusive;

/// Cameras `T_cw` with one pinhole and image size.
pub(super) struct Cameras<'a> {
    t_cw: &'a [Se3],
    camera: StereoPinhole,
    width: f64,
    height: f64,
}

/// The observations `(camera, point, measurement)` of the points a scene generated.
pub(super) type Observations<M> = Vec<(usize, usize, M)>;

impl<'a> Cameras<'a> {
    /// The cameras at `t_cw`, `width × height` pixels.
    pub(super) fn new(t_cw: &'a [Se3], camera: StereoPinhole, width: f64, height: f64) -> Self {
        Self {
            t_cw,
            camera,
            width,
            height,
        }
    }

    /// The cameras that see `p` (more than 0.1 m in front, inside the image), with its exact
    /// pixel and depth.
    fn visible(&self, p: &Vector3<f64>) -> Vec<(usize, Vector2<f64>, f64)> {
        let c = &self.camera;
        self.t_cw
            .iter()
            .enumerate()
            .filter_map(|(i, t_cw)| {
                let pc = t_cw.act(p);
                let u = c.fx * pc.x / pc.z + c.cx;
                let v = c.fy * pc.y / pc.z + c.cy;
                (pc.z > 0.1 && (0.0..self.width).contains(&u) && (0.0..self.height).contains(&v))
                    .then_some((i, Vector2::new(u, v), pc.z))
            })
            .collect()
    }

    /// `count` points from `sample_point`, each kept when at least the shortest of
    /// `track_lengths` cameras see it and observed by a random run of that many consecutive
    /// ones of those; `measure` turns its exact pixel and depth into a (noisy) measurement.
    pub(super) fn track<M>(
        &self,
        rng: &mut ChaCha8Rng,
        count: usize,
        track_lengths: RangeInclusive<usize>,
        mut sample_point: impl FnMut(&mut ChaCha8Rng) -> Vector3<f64>,
        mut measure: impl FnMut(&mut ChaCha8Rng, Vector2<f64>, f64) -> M,
    ) -> (Vec<Vector3<f64>>, Observations<M>) {
        let (shortest, longest) = track_lengths.into_inner();
        let mut points = Vec::with_capacity(count);
        let mut observations = Vec::new();
        while points.len() < count {
            let p = sample_point(rng);
            let visible = self.visible(&p);
            if visible.len() < shortest {
                continue;
            }
            let track = rng.random_range(shortest..=longest.min(visible.len()));
            let first = rng.random_range(0..=visible.len() - track);
            let index = points.len();
            for &(c, pixel, depth) in &visible[first..first + track] {
                observations.push((c, index, measure(rng, pixel, depth)));
            }
            points.push(p);
        }
        (points, observations)
    }
}
