//! Ray-cast rendering of a [`World`] through a slam-camera [`CameraCalibration`], with adaptive
//! (coverage) supersampling.
//!
//! Every pixel-centre ray is cast once (the textures are mip-mapped, so the surface interior is
//! already pre-filtered); pixels on a geometric edge (a neighbour sees another quad) are cast
//! again with `n x n` sub-pixel rays that only find which quad each sub-ray hits, and every quad
//! seen is shaded once, along the mean of its sub-rays, weighted by its share of them (the
//! coverage sampling of MSAA): silhouettes are anti-aliased at a few percent of the cost of
//! supersampling everything, and at a fraction of the cost of shading every sub-ray. Rays are
//! precomputed per camera (slam-camera's model unprojects each pixel once), and quads are culled per 16x16 tile
//! by the bounding box of their projection, so a pixel tests only the few quads that can cover
//! it; a tile's quads are sorted by the distance of their plane, which bounds the distance of
//! any hit, so a ray stops testing as soon as the remaining quads are all farther than its
//! nearest hit. A ray is `d = (x, y, 1)` in normalised coordinates: its depth, quad coordinates
//! and inside test are ratios of dot products with `d` (a plane-induced homography per quad), so
//! a candidate costs three dot products and no division.

use nalgebra::{Isometry3, Vector2, Vector3};
use slam_camera::{CameraCalibration, CameraModel};

use crate::world::World;

const TILE: usize = 16;
/// Rays closer than this to the camera centre are ignored (metres).
const NEAR: f64 = 1e-3;
/// Marker of a pixel whose ray hits nothing.
const SKY: u32 = u32::MAX;

/// The per-camera precomputation: undistorted ray of every pixel centre and each tile's bounds.
#[derive(Debug, Clone)]
pub struct Renderer {
    width: usize,
    height: usize,
    /// Normalised undistorted coordinates `(x/z, y/z)` of each pixel centre, row major.
    rays: Vec<Vector2<f64>>,
    /// `|(x, y, 1)|` of each pixel-centre ray: distance along the ray per unit of depth.
    ray_norms: Vec<f64>,
    /// Angular size of each pixel, radians.
    pixel_angle: Vec<f64>,
    /// Bounding boxes `[xmin, xmax, ymin, ymax]` (normalised coordinates) of the rays of each
    /// tile, including its sub-pixel rays.
    tiles: Vec<[f64; 4]>,
    tiles_x: usize,
    /// Sub-pixel rays per side on edge pixels.
    supersampling: usize,
}

/// A rendered view: radiance (albedo x shade, 0..1) and z-depth of every pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Radiance, row major.
    pub radiance: Vec<f32>,
    /// Depth along the optical axis of the pixel-centre ray, metres; 0 where nothing is hit.
    pub depth: Vec<f32>,
}

/// A quad in the camera frame with what its intersection needs precomputed.
///
/// For the ray `λ·d`, `d = (x, y, 1)`, the plane `n·p = n·o` (`n = u × v`) is met at depth
/// `λ = (n·o) / (n·d)`, and the quad coordinates of that point are `s = (S·d) / (n·d)`,
/// `r = (R·d) / (n·d)` with `S`, `R` fixed per quad and pose.
#[derive(Debug, Clone, Copy)]
struct CamQuad {
    /// `u × v` (not normalised).
    n: Vector3<f64>,
    n_dot_o: f64,
    /// Numerators of the quad coordinates: `s = s_coef·d / n·d`.
    s_coef: Vector3<f64>,
    r_coef: Vector3<f64>,
    inv_norm_n: f64,
    /// Distance of the quad's plane from the camera centre: no ray hits the quad nearer.
    distance: f64,
    /// Texels per unit of the quad coordinates `s` and `r` (`|u|` and `|v|` times the density).
    texels_s: f64,
    texels_r: f64,
    texels_per_metre: f64,
    shade: f64,
    texture: usize,
}

/// Where a ray `λ·(x, y, 1)` meets a quad.
#[derive(Debug, Clone, Copy)]
struct RayHit {
    quad: u32,
    /// Depth along the optical axis, metres.
    depth: f64,
    /// Quad coordinates, each in `[0, 1]`.
    s: f64,
    r: f64,
    /// `n·d`, negative: the obliquity of the view.
    n_dot_d: f64,
}

impl CamQuad {
    /// The hit of the ray `λ·d` (`d.z = 1`) if nearer than the depth `depth_max`.
    #[inline(always)]
    fn hit(&self, d: &Vector3<f64>, index: u32, depth_max: f64) -> Option<RayHit> {
        let den = self.n.dot(d);
        // One-sided; a NaN ray hits nothing.
        if den >= 0.0 || den.is_nan() {
            return None;
        }
        // With both `n·o` and `den` negative, `λ < depth_max` iff `n·o > depth_max · den` and
        // `λ > NEAR` iff `n·o < NEAR · den`: no division for the quads that lose.
        if self.n_dot_o <= depth_max * den || self.n_dot_o >= NEAR * den {
            return None;
        }
        // `0 ≤ s ≤ 1` iff `den ≤ S·d ≤ 0`, the same for `r`.
        let sn = self.s_coef.dot(d);
        if sn > 0.0 || sn < den {
            return None;
        }
        let rn = self.r_coef.dot(d);
        if rn > 0.0 || rn < den {
            return None;
        }
        let inv = 1.0 / den;
        Some(RayHit {
            quad: index,
            depth: self.n_dot_o * inv,
            s: sn * inv,
            r: rn * inv,
            n_dot_d: den,
        })
    }

    /// Where the ray `λ·d` meets the quad's plane, without the inside test: the shading point
    /// of a sub-ray bundle whose rays all hit the quad (their mean hits it too, by convexity).
    #[inline]
    fn plane_hit(&self, d: &Vector3<f64>, index: u32) -> RayHit {
        let den = self.n.dot(d);
        let inv = 1.0 / den;
        RayHit {
            quad: index,
            depth: self.n_dot_o * inv,
            s: (self.s_coef.dot(d) * inv).clamp(0.0, 1.0),
            r: (self.r_coef.dot(d) * inv).clamp(0.0, 1.0),
            n_dot_d: den,
        }
    }
}

/// The world transformed into one camera pose, with per-tile candidate lists.
struct View<'a> {
    world: &'a World,
    quads: Vec<CamQuad>,
    /// Candidate quad indices of each tile.
    candidates: Vec<Vec<u32>>,
}

impl Renderer {
    /// Precomputes the rays of `camera`; `supersampling` sub-pixel rays per side (≥ 1) on edges.
    pub fn new(camera: &CameraCalibration, supersampling: usize) -> Self {
        let (w, h) = (
            (camera.resolution.0 as usize).max(1),
            (camera.resolution.1 as usize).max(1),
        );
        let model = &camera.camera;
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let uv = Vector2::new(u as f64, v as f64);
                // Beyond the model's valid region (or the half space `z > 0` the rays
                // `(x, y, 1)` span) fall back to the pinhole ray.
                let n = model.unproject(&uv).filter(|ray| ray.z > 0.0).map_or_else(
                    || model.pinhole().to_normalized(&uv),
                    |ray| ray.xy() / ray.z,
                );
                rays.push(n);
            }
        }
        let ray_norms = rays.iter().map(|n| homogeneous(n).norm()).collect();
        let mut renderer = Renderer {
            width: w,
            height: h,
            rays,
            ray_norms,
            pixel_angle: Vec::new(),
            tiles: Vec::new(),
            tiles_x: w.div_ceil(TILE),
            supersampling: supersampling.max(1),
        };
        renderer.pixel_angle = (0..w * h)
            .map(|i| {
                let (u, v) = ((i % w) as f64, (i / w) as f64);
                let d = |du: f64, dv: f64| direction(&renderer.ray_at(u + du, v + dv));
                let a = d(0.5, 0.0).angle(&d(-0.5, 0.0));
                let b = d(0.0, 0.5).angle(&d(0.0, -0.5));
                (a * b).sqrt()
            })
            .collect();
        let tiles_y = h.div_ceil(TILE);
        for ty in 0..tiles_y {
            for tx in 0..renderer.tiles_x {
                let mut b = [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ];
                let (x0, y0) = (tx * TILE, ty * TILE);
                let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
                // The tile's border, half a pixel outside its pixel centres (the sub-pixel rays
                // stay inside it); the interior projects inside the border's hull for any
                // monotonic distortion, and a margin covers the rest.
                let mut add = |u: f64, v: f64| {
                    let n = renderer.ray_at(u, v);
                    b[0] = b[0].min(n.x);
                    b[1] = b[1].max(n.x);
                    b[2] = b[2].min(n.y);
                    b[3] = b[3].max(n.y);
                };
                let (ua, ub) = (x0 as f64 - 0.5, x1 as f64 - 0.5);
                let (va, vb) = (y0 as f64 - 0.5, y1 as f64 - 0.5);
                for i in 0..=4 * TILE {
                    let f = i as f64 / (4 * TILE) as f64;
                    add(ua + f * (ub - ua), va);
                    add(ua + f * (ub - ua), vb);
                    add(ua, va + f * (vb - va));
                    add(ub, va + f * (vb - va));
                }
                let margin = 1e-3 * ((b[1] - b[0]) + (b[3] - b[2]));
                renderer
                    .tiles
                    .push([b[0] - margin, b[1] + margin, b[2] - margin, b[3] + margin]);
            }
        }
        renderer
    }

    /// Image size.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Normalised ray coordinates at a sub-pixel position, bilinear between pixel centres
    /// (extrapolated half a pixel past the border).
    #[inline(always)]
    fn ray_at(&self, u: f64, v: f64) -> Vector2<f64> {
        let (w, h) = (self.width, self.height);
        let ui = (u.floor().max(0.0) as usize).min(w.saturating_sub(2));
        let vi = (v.floor().max(0.0) as usize).min(h.saturating_sub(2));
        let (fu, fv) = (u - ui as f64, v - vi as f64);
        let (uj, vj) = ((ui + 1).min(w - 1), (vi + 1).min(h - 1));
        let r = &self.rays;
        let top = r[vi * w + ui] * (1.0 - fu) + r[vi * w + uj] * fu;
        let bottom = r[vj * w + ui] * (1.0 - fu) + r[vj * w + uj] * fu;
        top * (1.0 - fv) + bottom * fv
    }

    fn view<'a>(&self, world: &'a World, t_wc: &Isometry3<f64>) -> View<'a> {
        let t_cw = t_wc.inverse();
        let mut quads = Vec::with_capacity(world.quads.len());
        let mut boxes = Vec::with_capacity(world.quads.len());
        for q in &world.quads {
            let origin = (t_cw * q.origin).coords;
            let u = t_cw.rotation * q.u;
            let v = t_cw.rotation * q.v;
            let n = u.cross(&v);
            let (uu, uv, vv) = (u.dot(&u), u.dot(&v), v.dot(&v));
            let inv_det = 1.0 / (uu * vv - uv * uv);
            // `s = A·(p − o)` and `r = B·(p − o)` in the plane, with `p = λ·d` and
            // `λ = (n·o) / (n·d)`: `s = ((n·o) A − (A·o) n)·d / (n·d)`, the same for `r`.
            let a = (u * vv - v * uv) * inv_det;
            let b = (v * uu - u * uv) * inv_det;
            let n_dot_o = n.dot(&origin);
            let inv_norm_n = 1.0 / n.norm();
            let cq = CamQuad {
                n,
                n_dot_o,
                s_coef: a * n_dot_o - n * a.dot(&origin),
                r_coef: b * n_dot_o - n * b.dot(&origin),
                inv_norm_n,
                distance: n_dot_o.abs() * inv_norm_n,
                texels_s: q.u.norm() * q.texels_per_metre,
                texels_r: q.v.norm() * q.texels_per_metre,
                texels_per_metre: q.texels_per_metre,
                shade: q.shade,
                texture: q.texture,
            };
            // One-sided: the camera must be on the normal's side (n·(0 - o) > 0).
            let visible = cq.n_dot_o < 0.0;
            boxes.push(
                visible
                    .then(|| projected_bounds(&[origin, origin + u, origin + u + v, origin + v]))
                    .flatten(),
            );
            quads.push(cq);
        }
        // Nearest plane first (ties by index, so the order is deterministic).
        let mut order: Vec<u32> = (0..quads.len() as u32).collect();
        order.sort_by(|&a, &b| {
            quads[a as usize]
                .distance
                .total_cmp(&quads[b as usize].distance)
                .then(a.cmp(&b))
        });
        let candidates = self
            .tiles
            .iter()
            .map(|t| {
                order
                    .iter()
                    .copied()
                    .filter(|&i| {
                        boxes[i as usize].as_ref().is_some_and(|b| {
                            b[0] <= t[1] && b[1] >= t[0] && b[2] <= t[3] && b[3] >= t[2]
                        })
                    })
                    .collect()
            })
            .collect();
        View {
            world,
            quads,
            candidates,
        }
    }

    /// Renders `world` seen from the camera pose `t_wc`.
    pub fn render(&self, world: &World, t_wc: &Isometry3<f64>) -> Rendered {
        let view = self.view(world, t_wc);
        let w = self.width;
        let first = self.centre_rays(&view, true);
        let mut radiance: Vec<f32> = first.iter().map(|p| p.1).collect();
        let depth = first.iter().map(|p| p.2).collect();
        let ids: Vec<u32> = first.iter().map(|p| p.0).collect();
        drop(first);
        // Pass 2: coverage-sample the pixels on geometric edges.
        if self.supersampling > 1 {
            let n = self.supersampling;
            let offsets: Vec<(f64, f64)> = (0..n * n)
                .map(|k| {
                    let at = |i: usize| (i as f64 + 0.5) / n as f64 - 0.5;
                    (at(k % n), at(k / n))
                })
                .collect();
            let row2 = |(y, row): (usize, &mut [f32])| {
                slam_simd::widest(
                    #[inline(always)]
                    || edge_row(self, &view, &ids, &offsets, y, row),
                );
            };
            for_rows(&mut radiance, w, row2);
        }
        Rendered {
            width: w,
            height: self.height,
            radiance,
            depth,
        }
    }

    /// The depth of every pixel-centre ray, without shading or supersampling: what a frame
    /// whose image is black still reports (the same values as [`Renderer::render`]'s depth).
    pub fn depth(&self, world: &World, t_wc: &Isometry3<f64>) -> Vec<f32> {
        let view = self.view(world, t_wc);
        self.centre_rays(&view, false)
            .into_iter()
            .map(|p| p.2)
            .collect()
    }

    /// Pass 1, one ray per pixel centre: `(quad or SKY, radiance, depth)` of every pixel; the
    /// radiance is left 0 unless `shade`.
    fn centre_rays(&self, view: &View, shade: bool) -> Vec<(u32, f32, f32)> {
        let w = self.width;
        let mut first = vec![(SKY, 0.0f32, 0.0f32); w * self.height];
        let row = |(y, row): (usize, &mut [(u32, f32, f32)])| {
            slam_simd::widest(
                #[inline(always)]
                || centre_row(self, view, y, row, shade),
            );
        };
        for_rows(&mut first, w, row);
        first
    }

    /// Which pixels of row `y` have an 8-neighbour that sees another quad (or the sky): the
    /// pixels on geometric edges. Row against row, so the comparisons run as straight loops.
    fn edges_of_row(&self, ids: &[u32], y: usize) -> Vec<bool> {
        let w = self.width;
        let row = &ids[y * w..(y + 1) * w];
        let mut edges = vec![false; w];
        for yy in y.saturating_sub(1)..=(y + 1).min(self.height - 1) {
            let other = &ids[yy * w..(yy + 1) * w];
            // Same column, then the left and right neighbours.
            for ((e, a), b) in edges.iter_mut().zip(row).zip(other) {
                *e |= a != b;
            }
            for ((e, a), b) in edges[1..].iter_mut().zip(&row[1..]).zip(other) {
                *e |= a != b;
            }
            for ((e, a), b) in edges.iter_mut().zip(row).zip(&other[1..]) {
                *e |= a != b;
            }
        }
        edges
    }
}

impl View<'_> {
    /// The nearest hit of the ray `λ·d` (`d.z = 1`, `|d| = norm`) among `candidates`.
    #[inline(always)]
    fn cast(&self, d: &Vector3<f64>, norm: f64, candidates: &[u32]) -> Option<RayHit> {
        let mut best: Option<RayHit> = None;
        let mut best_depth = f64::INFINITY;
        // The distance along the ray of the best hit: the candidates' planes are sorted by
        // their distance, which no hit on them undercuts.
        let mut best_distance = f64::INFINITY;
        for &qi in candidates {
            let quad = &self.quads[qi as usize];
            if quad.distance >= best_distance {
                break; // this quad and all after it are farther than the hit
            }
            if let Some(hit) = quad.hit(d, qi, best_depth) {
                best_depth = hit.depth;
                best_distance = hit.depth * norm;
                best = Some(hit);
            }
        }
        best
    }

    /// Radiance at a hit for a pixel of angular size `angle` on a ray of norm `norm`: the
    /// footprint on the surface grows with distance and obliquity (capped at 5x for grazing
    /// views).
    #[inline(always)]
    fn shade(&self, hit: &RayHit, norm: f64, angle: f64) -> f64 {
        let q = &self.quads[hit.quad as usize];
        let cos = (-hit.n_dot_d * q.inv_norm_n / norm).max(0.2);
        let footprint = hit.depth * norm * angle / cos * q.texels_per_metre;
        q.shade
            * self.world.textures[q.texture].sample(
                hit.s * q.texels_s,
                hit.r * q.texels_r,
                footprint,
            )
    }
}

/// The ray `(x, y, 1)` of normalised coordinates.
#[inline]
fn homogeneous(n: &Vector2<f64>) -> Vector3<f64> {
    Vector3::new(n.x, n.y, 1.0)
}

/// `|(x, y, 1)|`.
#[inline]
fn ray_norm(n: &Vector2<f64>) -> f64 {
    (n.x * n.x + n.y * n.y + 1.0).sqrt()
}

/// Unit ray of normalised coordinates.
#[inline]
fn direction(n: &Vector2<f64>) -> Vector3<f64> {
    homogeneous(n).normalize()
}

/// Pass 1 of row `y`: `(quad or SKY, radiance, depth)` of each pixel-centre ray, the radiance
/// left 0 unless `shade`; run through `slam_simd::widest`.
#[inline(always)]
fn centre_row(r: &Renderer, view: &View, y: usize, row: &mut [(u32, f32, f32)], shade: bool) {
    let w = r.width;
    let sky = view.world.sky as f32;
    let (rays, norms) = (
        &r.rays[y * w..(y + 1) * w],
        &r.ray_norms[y * w..(y + 1) * w],
    );
    let angles = &r.pixel_angle[y * w..(y + 1) * w];
    let tiles = &view.candidates[(y / TILE) * r.tiles_x..];
    for (x, px) in row.iter_mut().enumerate() {
        let cands = &tiles[x / TILE];
        *px = match view.cast(&homogeneous(&rays[x]), norms[x], cands) {
            Some(hit) => (
                hit.quad,
                if shade {
                    view.shade(&hit, norms[x], angles[x]) as f32
                } else {
                    0.0
                },
                hit.depth as f32,
            ),
            None => (SKY, if shade { sky } else { 0.0 }, 0.0),
        };
    }
}

/// Pass 2 of row `y`: the edge pixels' coverage samples (`offsets` from the pixel centre), each
/// quad seen shaded once along the mean of its sub-rays and weighted by their count; run
/// through [`widest`].
#[inline(always)]
fn edge_row(
    r: &Renderer,
    view: &View,
    ids: &[u32],
    offsets: &[(f64, f64)],
    y: usize,
    row: &mut [f32],
) {
    let w = r.width;
    let edges = r.edges_of_row(ids, y);
    let samples = offsets.len() as f64;
    // Per quad seen by the pixel's sub-rays: (quad, count, sum of their rays).
    let mut seen: Vec<(u32, u32, Vector2<f64>)> = Vec::with_capacity(offsets.len());
    for (x, out) in row.iter_mut().enumerate() {
        if !edges[x] {
            continue;
        }
        let cands = &view.candidates[(y / TILE) * r.tiles_x + x / TILE];
        seen.clear();
        for &(du, dv) in offsets {
            let ray = r.ray_at(x as f64 + du, y as f64 + dv);
            let quad = view
                .cast(&homogeneous(&ray), ray_norm(&ray), cands)
                .map_or(SKY, |h| h.quad);
            match seen.iter_mut().find(|g| g.0 == quad) {
                Some(g) => {
                    g.1 += 1;
                    g.2 += ray;
                }
                None => seen.push((quad, 1, ray)),
            }
        }
        // All sub-rays on the centre's quad: the centre's shading stands.
        if seen.len() == 1 && seen[0].0 == ids[y * w + x] {
            continue;
        }
        let angle = r.pixel_angle[y * w + x];
        let sum: f64 = seen
            .iter()
            .map(|&(quad, count, rays)| {
                let value = if quad == SKY {
                    view.world.sky
                } else {
                    let ray = rays / count as f64;
                    let hit = view.quads[quad as usize].plane_hit(&homogeneous(&ray), quad);
                    view.shade(&hit, ray_norm(&ray), angle)
                };
                count as f64 * value
            })
            .sum();
        *out = (sum / samples) as f32;
    }
}

/// Bounding box in normalised coordinates of a convex polygon (camera frame) clipped to
/// `z ≥ NEAR`; `None` if it is entirely behind.
fn projected_bounds(poly: &[Vector3<f64>; 4]) -> Option<[f64; 4]> {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut any = false;
    let mut add = |p: &Vector3<f64>| {
        let (x, y) = (p.x / p.z, p.y / p.z);
        b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        any = true;
    };
    for i in 0..4 {
        let (a, c) = (&poly[i], &poly[(i + 1) % 4]);
        if a.z >= NEAR {
            add(a);
        }
        // Sutherland-Hodgman against the near plane: add the crossing point of each edge.
        if (a.z >= NEAR) != (c.z >= NEAR) {
            let f = (NEAR - a.z) / (c.z - a.z);
            add(&(a + (c - a) * f));
        }
    }
    any.then_some(b)
}

/// Applies `f` to every row `(index, row)` of a row-major buffer, in parallel if enabled.
fn for_rows<T: Send>(buffer: &mut [T], width: usize, f: impl Fn((usize, &mut [T])) + Sync + Send) {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        buffer.par_chunks_mut(width).enumerate().for_each(f);
    }
    #[cfg(not(feature = "parallel"))]
    buffer.chunks_mut(width).enumerate().for_each(f);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::euroc_cam0;
    use crate::trajectory::Trajectory;

    #[test]
    fn culling_agrees_with_brute_force() {
        let world = World::indoor_room(4);
        let cam = euroc_cam0();
        let r = Renderer::new(&cam, 1);
        let traj = Trajectory::indoor_difficult(4);
        for k in 0..4 {
            let t_wc = traj.state(k as f64 * 2.7).t_wb() * cam.t_bc.to_isometry();
            let img = r.render(&world, &t_wc);
            for i in (0..img.depth.len()).step_by(997) {
                let d = t_wc.rotation * direction(&r.rays[i]);
                let hit = world
                    .intersect(&t_wc.translation.vector.into(), &d, NEAR)
                    .unwrap();
                let z = hit.t * direction(&r.rays[i]).z;
                assert!(
                    (img.depth[i] as f64 - z).abs() < 1e-5 * z,
                    "pixel {i}: {} vs {z}",
                    img.depth[i]
                );
            }
        }
    }

    #[test]
    fn edge_rows_agree_with_the_eight_neighbour_definition() {
        let r = Renderer::new(&euroc_cam0(), 3);
        let (w, h) = r.size();
        // Blocky ids: a few regions with straight and diagonal borders.
        let ids: Vec<u32> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                ((x / 37 + y / 23 + (x + y) / 101) % 3) as u32
            })
            .collect();
        for y in [0, 1, 22, 23, 240, h - 1] {
            let edges = r.edges_of_row(&ids, y);
            for x in 0..w {
                let id = ids[y * w + x];
                let brute = (y.saturating_sub(1)..=(y + 1).min(h - 1)).any(|yy| {
                    (x.saturating_sub(1)..=(x + 1).min(w - 1)).any(|xx| ids[yy * w + xx] != id)
                });
                assert_eq!(edges[x], brute, "({x}, {y})");
            }
        }
    }

    #[test]
    fn depth_only_pass_agrees_with_the_full_render() {
        let world = World::outdoor(2);
        let cam = euroc_cam0();
        let r = Renderer::new(&cam, 3);
        let t_wc = Trajectory::outdoor_loop(2).state(5.0).t_wb() * cam.t_bc.to_isometry();
        let full = r.render(&world, &t_wc);
        assert_eq!(r.depth(&world, &t_wc), full.depth);
        assert!(full.depth.iter().filter(|&&z| z > 0.0).count() > full.depth.len() / 2);
    }

    #[test]
    fn edge_pixels_average_their_coverage() {
        use crate::texture::Texture;
        use crate::world::Quad;
        use nalgebra::Point3;
        use slam_camera::{Camera, Pinhole, RadTan};
        use slam_optim::lie::{LieGroup, Se3};
        let pinhole = Pinhole::new(400.0, 400.0, 80.0, 60.0).unwrap();
        let camera = Camera::RadTan(RadTan::new(pinhole, &[0.0; 4]).unwrap());
        let cam = CameraCalibration::new(camera, (160, 120), Se3::identity(), 20.0).unwrap();
        // A uniform quad (radiance 1) at z = 2 whose right edge projects to u = 100.3, on a
        // black sky: pixel 100 spans [99.5, 100.5], so 80% of it is covered.
        let x_edge = (100.3 - 80.0) * 2.0 / 400.0;
        let world = World {
            quads: vec![Quad {
                origin: Point3::new(-3.0, -3.0, 2.0),
                u: Vector3::new(0.0, 6.0, 0.0),
                v: Vector3::new(x_edge + 3.0, 0.0, 0.0),
                texture: 0,
                texels_per_metre: 1.0,
                shade: 1.0,
            }],
            textures: vec![Texture::from_texels_checked(4, 4, vec![1.0; 16]).unwrap()],
            sky: 0.0,
        };
        assert!(world.quads[0].normal().z < 0.0, "faces the camera");
        for n in [1usize, 4, 8] {
            let img = Renderer::new(&cam, n).render(&world, &Isometry3::identity());
            let at = |u: usize| img.radiance[60 * 160 + u] as f64;
            assert_eq!(at(99), 1.0);
            assert_eq!(at(101), 0.0);
            let expected = if n == 1 { 1.0 } else { 0.8 };
            assert!(
                (at(100) - expected).abs() <= 0.5 / n as f64 + 1e-9,
                "n {n}: {}",
                at(100)
            );
            assert!((img.depth[60 * 160 + 100] - 2.0).abs() < 1e-6);
        }
    }
}
