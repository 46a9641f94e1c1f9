//! Synthetic problems with known ground truth, for tests, benchmarks and the examples' default
//! runs: pose graphs, pose-only frames, bundle adjustment and the visual part of a
//! visual-inertial one.

mod body_stereo;
mod bundle;
mod tracks;

pub use body_stereo::{BodyStereoProblem, BodyStereoScene};
pub use bundle::{BundleKeys, BundleProblem, BundleScene};

use crate::camera::{Measurement, StereoPinhole};
use crate::g2o::{Edge, PoseGraph};
use crate::lie::{LieGroup, Se3, So3};
use crate::pose_only::PoseObservation;
use nalgebra::{Matrix6, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// A sample of `N(0, σ²)`: `σ·z`, so any `σ` is taken (a normal distribution refuses negative
/// or NaN ones).
fn gaussian(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    sigma * rng.sample::<f64, _>(StandardNormal)
}

/// `points` each moved by `N(0, σ²)` in every coordinate: the initial guess of a scene.
fn perturbed_points(
    rng: &mut ChaCha8Rng,
    points: &[Vector3<f64>],
    sigma: f64,
) -> Vec<Vector3<f64>> {
    points
        .iter()
        .map(|p| p + Vector3::from_fn(|_, _| gaussian(rng, sigma)))
        .collect()
}

/// A 3D grid pose graph: a robot snakes through an `nx × ny × nz` lattice of poses (1 m apart,
/// random headings), odometry links consecutive poses, and loop closures link lattice
/// neighbours with probability `loop_probability`. Measurements carry Gaussian noise of
/// `rotation_sigma` (rad) and `translation_sigma` (m); the initial values are the composed noisy
/// odometry, so they drift like a real dead-reckoning guess.
#[derive(Debug, Clone)]
pub struct GridPoseGraph {
    /// Lattice size.
    pub size: [usize; 3],
    /// Probability of a loop closure to each lattice neighbour not linked by odometry.
    pub loop_probability: f64,
    /// Rotation noise, radians.
    pub rotation_sigma: f64,
    /// Translation noise, metres.
    pub translation_sigma: f64,
    /// Random seed.
    pub seed: u64,
}

impl Default for GridPoseGraph {
    /// About the size of sphere2500: 2500 poses, ~5000 edges.
    fn default() -> Self {
        Self {
            size: [10, 10, 25],
            loop_probability: 0.5,
            rotation_sigma: 0.01,
            translation_sigma: 0.05,
            seed: 1,
        }
    }
}

impl GridPoseGraph {
    /// The pose graph (initial values from odometry) and the ground-truth poses `T_wb`, by vertex
    /// id.
    ///
    /// # Panics
    ///
    /// If `loop_probability` is not in `[0, 1]` (settings are code, not data).
    pub fn generate(&self) -> (PoseGraph<Se3, 6>, Vec<Se3>) {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let [nx, ny, nz] = self.size;
        // Boustrophedon order through the lattice so consecutive poses are neighbours.
        let mut cells = Vec::with_capacity(nx * ny * nz);
        for z in 0..nz {
            for yi in 0..ny {
                let y = if z % 2 == 0 { yi } else { ny - 1 - yi };
                for xi in 0..nx {
                    let x = if (z * ny + yi) % 2 == 0 {
                        xi
                    } else {
                        nx - 1 - xi
                    };
                    cells.push([x, y, z]);
                }
            }
        }
        let truth_t_wb: Vec<Se3> = cells
            .iter()
            .map(|c| {
                let yaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
                Se3::new(
                    So3::from_yaw(yaw),
                    Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64),
                )
            })
            .collect();
        let index_of: std::collections::HashMap<[usize; 3], usize> =
            cells.iter().enumerate().map(|(i, &c)| (c, i)).collect();

        let info_diag = Vector6::new(
            1.0 / self.rotation_sigma.powi(2),
            1.0 / self.rotation_sigma.powi(2),
            1.0 / self.rotation_sigma.powi(2),
            1.0 / self.translation_sigma.powi(2),
            1.0 / self.translation_sigma.powi(2),
            1.0 / self.translation_sigma.powi(2),
        );
        let noisy_edge = |rng: &mut ChaCha8Rng, i: usize, j: usize| {
            let noise = Vector6::from_fn(|k, _| {
                if k < 3 {
                    gaussian(rng, self.rotation_sigma)
                } else {
                    gaussian(rng, self.translation_sigma)
                }
            });
            Edge {
                from: i,
                to: j,
                measured: truth_t_wb[i].between(&truth_t_wb[j]).plus(&noise),
                information: Matrix6::from_diagonal(&info_diag),
            }
        };

        let mut edges: Vec<Edge<Se3, 6>> = (1..truth_t_wb.len())
            .map(|j| noisy_edge(&mut rng, j - 1, j))
            .collect();
        for (i, c) in cells.iter().enumerate() {
            for axis in 0..3 {
                let mut n = *c;
                n[axis] += 1;
                if n[axis] >= self.size[axis] {
                    continue;
                }
                let j = index_of[&n];
                if j.abs_diff(i) > 1 && rng.random_bool(self.loop_probability) {
                    edges.push(noisy_edge(&mut rng, i, j));
                }
            }
        }

        let mut initial_t_wb = vec![truth_t_wb[0]];
        for e in edges.iter().take(truth_t_wb.len() - 1) {
            let last_t_wb = initial_t_wb[initial_t_wb.len() - 1];
            initial_t_wb.push(last_t_wb.compose(&e.measured));
        }
        let graph = PoseGraph {
            vertices: initial_t_wb.into_iter().enumerate().collect(),
            edges,
            fixed: Vec::new(),
        };
        (graph, truth_t_wb)
    }
}

/// The rectified EuRoC stereo camera ORB-SLAM2 uses (fx·baseline = 47.9064).
pub const EUROC_RECTIFIED: StereoPinhole = StereoPinhole {
    fx: 435.2047,
    fy: 435.2047,
    cx: 367.4517,
    cy: 252.2009,
    bf: 47.9064,
};

/// A frame for pose-only optimisation: points 1–20 m in front of a 752x480 camera, alternately
/// monocular and stereo observations with 1 px noise, a fraction replaced by random pixels.
#[derive(Debug, Clone)]
pub struct PoseOnlyScene {
    /// The true `T_cw`.
    pub truth_t_cw: Se3,
    /// The observations (information 1).
    pub observations: Vec<PoseObservation>,
    /// Which observations are gross outliers.
    pub outliers: Vec<bool>,
}

impl PoseOnlyScene {
    /// A camera pose `T_cw` away from the identity.
    pub fn default_t_cw() -> Se3 {
        Se3::exp(&Vector6::new(0.1, -0.3, 0.05, 0.5, -0.2, 1.0))
    }

    /// `n` observations seen from `truth_t_cw` with the given outlier fraction.
    ///
    /// # Panics
    ///
    /// If `outlier_fraction` is not in `[0, 1]` (settings are code, not data).
    pub fn generate(truth_t_cw: &Se3, n: usize, outlier_fraction: f64, seed: u64) -> Self {
        let camera = EUROC_RECTIFIED;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t_wc = truth_t_cw.inverse();
        let (observations, outliers) = (0..n)
            .map(|i| {
                let z = rng.random_range(1.0..20.0);
                let u = rng.random_range(0.0..752.0);
                let v = rng.random_range(0.0..480.0);
                let pc = Vector3::new(
                    (u - camera.cx) * z / camera.fx,
                    (v - camera.cy) * z / camera.fy,
                    z,
                );
                let mut m = Vector3::new(u, v, u - camera.bf / z)
                    + Vector3::from_fn(|_, _| gaussian(&mut rng, 1.0));
                let outlier = rng.random_bool(outlier_fraction);
                if outlier {
                    m.x = rng.random_range(0.0..752.0);
                    m.y = rng.random_range(0.0..480.0);
                    m.z = m.x - rng.random_range(0.0..40.0);
                }
                let measurement = if i % 2 == 0 {
                    Measurement::Mono(m.xy())
                } else {
                    Measurement::Stereo(m)
                };
                let observation = PoseObservation {
                    point: t_wc.act(&pc),
                    measurement,
                    information: 1.0.into(),
                };
                (observation, outlier)
            })
            .unzip();
        Self {
            truth_t_cw: *truth_t_cw,
            observations,
            outliers,
        }
    }
}
