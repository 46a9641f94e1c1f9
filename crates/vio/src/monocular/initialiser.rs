//! The two-view initialiser: RANSAC of both models on shared samples, the model choice, and
//! the reconstruction check of every motion the chosen model admits.

use nalgebra::{Matrix3, Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use slam_optim::camera::StereoPinhole;
use slam_optim::lie::{LieGroup, Se3};

use super::bundle::{self, Point};
use crate::frame::Frame;
use crate::geometry::triangulate;
use crate::geometry::two_view::{
    epipolar_errors, essential_motions, fundamental_eight_point, homography_dlt,
    homography_motions, transfer_errors,
};
use crate::local_mapping::triangulation::intrinsics;

/// Correspondences of one RANSAC sample: the minimum of the eight-point algorithm, used for
/// the homography too so that both models see the same data.
const SAMPLE_SIZE: usize = 8;
/// χ² at 95 % of 1 dof: the gate of a distance to an epipolar line (σ²).
const CHI2_EPIPOLAR: f64 = 3.841;
/// χ² at 95 % of 2 dof: the gate of a homography's transfer error, and the score each
/// inlier's error is subtracted from for both models (so that their scores compare).
const CHI2_TRANSFER: f64 = 5.991;
/// A triangulated point must reproject within 2 σ in both views.
const REPROJECTION_GATE_SIGMAS2: f64 = 4.0;
/// Rays closer than this cosine (0.36°) count for a motion but make no map point, and may
/// triangulate behind a camera (a point near infinity) without refuting the motion.
const NEAR_INFINITY_COS: f64 = 0.99998;
/// The parallax of a motion is that of its 51st most parallactic point (ORB-SLAM2): a few
/// outliers close to the cameras cannot fake it.
const PARALLAX_RANK: usize = 50;
/// A fundamental-matrix motion is ambiguous when another one triangulates more than this
/// fraction of its points with parallax.
const FUNDAMENTAL_SIMILAR: f64 = 0.7;
/// A homography motion is ambiguous when the second best triangulates this fraction of its
/// points with parallax or more.
const HOMOGRAPHY_SIMILAR: f64 = 0.75;

/// Settings of [`initialise`]; the defaults are ORB-SLAM2's.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MonocularStartConfig {
    /// RANSAC iterations (each fits both models to one sample).
    pub iterations: usize,
    /// Seed of the sample draws: the same input gives the same start.
    pub seed: u64,
    /// σ of a keypoint at level 0, pixels; at level `l` it is `σ · scale_factors[l]`.
    pub sigma: f64,
    /// `R_H = S_H / (S_H + S_F)` above which the homography is reconstructed.
    pub homography_ratio: f64,
    /// Fewer matches than this: no attempt.
    pub min_matches: usize,
    /// Points the best motion must triangulate (and keep after the bundle adjustment).
    pub min_points: usize,
    /// Fraction of the model's inliers the best motion must triangulate.
    pub min_triangulated_fraction: f64,
    /// Parallax (degrees) the best motion's points must reach.
    pub min_parallax_deg: f64,
    /// Levenberg-Marquardt iterations of the two-view bundle adjustment.
    pub ba_iterations: usize,
}

impl Default for MonocularStartConfig {
    fn default() -> Self {
        Self {
            iterations: 200,
            seed: 0,
            sigma: 1.0,
            homography_ratio: 0.40,
            min_matches: 100,
            min_points: 50,
            min_triangulated_fraction: 0.9,
            min_parallax_deg: 1.0,
            ba_iterations: 20,
        }
    }
}

/// The model a start was reconstructed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TwoViewModel {
    /// A homography: a planar scene (or one far away).
    Homography,
    /// A fundamental matrix: a scene with depth.
    Fundamental,
}

/// Why two views do not start a map yet: tracking keeps the reference frame (or takes a new
/// one) and tries again with the next frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotYet {
    /// Too few keypoint matches to try.
    #[error("{matches} matches, {required} needed")]
    TooFewMatches {
        /// Matches given (with valid indices).
        matches: usize,
        /// [`MonocularStartConfig::min_matches`].
        required: usize,
    },
    /// No RANSAC sample gave a model with an inlier.
    #[error("no homography or fundamental matrix fits the matches")]
    NoModel,
    /// The homography's singular values coincide: a rotation without translation (or a motion
    /// along the plane's normal), whose depth cannot be recovered.
    #[error("homography of a rotation without translation")]
    PureRotation,
    /// The best motion triangulates too few points.
    #[error("{model:?}: the best motion triangulates {good} points, {required} needed")]
    TooFewPoints {
        /// The model chosen.
        model: TwoViewModel,
        /// Points the best motion triangulates.
        good: usize,
        /// Points required (the larger of the minimum and the fraction of the inliers).
        required: usize,
    },
    /// Two motions explain the points about as well.
    #[error("{model:?}: no clear motion ({best} against {second} points with parallax)")]
    Ambiguous {
        /// The model chosen.
        model: TwoViewModel,
        /// Points the best motion triangulates with parallax.
        best: usize,
        /// Points the runner-up triangulates with parallax.
        second: usize,
    },
    /// The points are seen under too small an angle for their depth to be known.
    #[error("{model:?}: parallax {parallax_deg:.2}°, {required_deg}° needed")]
    LowParallax {
        /// The model chosen.
        model: TwoViewModel,
        /// The parallax of the best motion, degrees.
        parallax_deg: f64,
        /// [`MonocularStartConfig::min_parallax_deg`].
        required_deg: f64,
    },
    /// After the bundle adjustment too few points are within the reprojection gates (or the
    /// solver failed).
    #[error("{points} points after the bundle adjustment, {required} needed")]
    BundleAdjustment {
        /// Points in front of both cameras within the χ² gates.
        points: usize,
        /// [`MonocularStartConfig::min_points`].
        required: usize,
    },
}

/// A point of the start: the keypoints of the two views it is triangulated from and its
/// position in the reference camera's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialPoint {
    /// Keypoint index in the reference frame.
    pub reference: usize,
    /// Keypoint index in the current frame.
    pub current: usize,
    /// Position in the reference camera's frame (median depth 1 over the start's points).
    pub p_r: Vector3<f64>,
}

/// An accepted start: the motion between the two views and the points, after the bundle
/// adjustment, in the reference camera's frame at the scale of median depth 1.
#[derive(Debug, Clone)]
pub struct TwoViewStart {
    /// The model reconstructed.
    pub model: TwoViewModel,
    /// `R_H = S_H / (S_H + S_F)` of the two RANSAC scores.
    pub homography_ratio: f64,
    /// The current camera from the reference one (`p_c = T_cr · p_r`).
    pub t_cr: Se3,
    /// The triangulated points.
    pub points: Vec<InitialPoint>,
    /// Parallax of the chosen motion, degrees (before the bundle adjustment).
    pub parallax_deg: f64,
    /// The median depth the bundle-adjusted reconstruction had at unit baseline, divided out.
    pub median_depth: f64,
}

/// The matched keypoints of the two views, pixels, with `1/σ²` at each keypoint's level.
struct Correspondences {
    /// `(reference keypoint, current keypoint)`.
    pairs: Vec<(usize, usize)>,
    x1: Vec<Vector2<f64>>,
    x2: Vec<Vector2<f64>>,
    information1: Vec<f64>,
    information2: Vec<f64>,
}

impl Correspondences {
    /// The matches of `reference` and `current` whose indices exist (others are dropped).
    fn new(reference: &Frame, current: &Frame, matches: &[(usize, usize)], sigma: f64) -> Self {
        let pixel = |f: &Frame, i: usize| {
            let k = &f.keypoints[i];
            let s = sigma * f64::from(f.scale_factors[k.octave as usize]);
            (Vector2::new(f64::from(k.x), f64::from(k.y)), 1.0 / (s * s))
        };
        let valid = |f: &Frame, i: usize| {
            f.keypoints
                .get(i)
                .is_some_and(|k| (k.octave as usize) < f.scale_factors.len())
        };
        let mut c = Self {
            pairs: Vec::new(),
            x1: Vec::new(),
            x2: Vec::new(),
            information1: Vec::new(),
            information2: Vec::new(),
        };
        for &(i1, i2) in matches {
            if !valid(reference, i1) || !valid(current, i2) {
                continue;
            }
            let ((x1, w1), (x2, w2)) = (pixel(reference, i1), pixel(current, i2));
            c.pairs.push((i1, i2));
            c.x1.push(x1);
            c.x2.push(x2);
            c.information1.push(w1);
            c.information2.push(w2);
        }
        c
    }

    fn len(&self) -> usize {
        self.pairs.len()
    }
}

/// A model's estimator from correspondences (pixels of view 1, of view 2).
type Estimator = fn(&[Vector2<f64>], &[Vector2<f64>]) -> Option<Matrix3<f64>>;

/// A RANSAC result: the model, its score and which correspondences are its inliers.
struct Fit {
    model: Matrix3<f64>,
    score: f64,
    inliers: Vec<bool>,
}

/// The start from `reference` and `current` (both undistorted keypoints of the same camera)
/// and their keypoint `matches` `(reference index, current index)`, or why not yet. Matches
/// with an index out of range are ignored.
pub fn initialise(
    reference: &Frame,
    current: &Frame,
    matches: &[(usize, usize)],
    config: &MonocularStartConfig,
) -> Result<TwoViewStart, NotYet> {
    let c = Correspondences::new(reference, current, matches, config.sigma);
    let required = config.min_matches.max(SAMPLE_SIZE);
    if c.len() < required {
        return Err(NotYet::TooFewMatches {
            matches: c.len(),
            required,
        });
    }
    let samples = samples(c.len(), config.iterations, config.seed);
    let (homography, fundamental) = join(
        || best_fit(&c, &samples, homography_dlt, score_homography),
        || best_fit(&c, &samples, fundamental_eight_point, score_fundamental),
    );
    let (s_h, s_f) = (
        homography.as_ref().map_or(0.0, |f| f.score),
        fundamental.as_ref().map_or(0.0, |f| f.score),
    );
    if s_h + s_f <= 0.0 {
        return Err(NotYet::NoModel);
    }
    let ratio = s_h / (s_h + s_f);
    let camera = &reference.camera;
    let k = intrinsics(reference);
    let (model, fit, motions): (_, _, Vec<Se3>) = match (homography, fundamental) {
        (Some(h), _) if ratio > config.homography_ratio => {
            let k_inv = k.try_inverse().ok_or(NotYet::NoModel)?;
            let motions = homography_motions(&(k_inv * h.model * k)).ok_or(NotYet::PureRotation)?;
            (TwoViewModel::Homography, h, motions.to_vec())
        }
        (_, Some(f)) => {
            let motions =
                essential_motions(&(k.transpose() * f.model * k)).ok_or(NotYet::NoModel)?;
            (TwoViewModel::Fundamental, f, motions.to_vec())
        }
        _ => return Err(NotYet::NoModel),
    };
    let best = choose_motion(model, &c, &fit.inliers, camera, &motions, config)?;
    let points: Vec<Point> = best
        .points
        .iter()
        .map(|&(i, p)| (c.pairs[i].0, c.pairs[i].1, p))
        .collect();
    let refined = bundle::refine(
        reference,
        current,
        &best.t_cr,
        &points,
        config.ba_iterations,
    );
    let (t_cr, points) = refined.unwrap_or((best.t_cr, Vec::new()));
    if points.len() < config.min_points {
        return Err(NotYet::BundleAdjustment {
            points: points.len(),
            required: config.min_points,
        });
    }
    let (t_cr, points, median_depth) =
        bundle::to_unit_median_depth(&t_cr, points).ok_or(NotYet::BundleAdjustment {
            points: 0,
            required: config.min_points,
        })?;
    Ok(TwoViewStart {
        model,
        homography_ratio: ratio,
        t_cr,
        points: points
            .into_iter()
            .map(|(reference, current, p_r)| InitialPoint {
                reference,
                current,
                p_r,
            })
            .collect(),
        parallax_deg: best.parallax_deg,
        median_depth,
    })
}

/// `iterations` samples of [`SAMPLE_SIZE`] distinct indices below `n`, drawn from `seed`.
fn samples(n: usize, iterations: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..iterations)
        .map(|_| rand::seq::index::sample(&mut rng, n, SAMPLE_SIZE).into_vec())
        .collect()
}

/// Runs `a` and `b`, in parallel with the `parallel` feature.
fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    #[cfg(feature = "parallel")]
    return rayon::join(a, b);
    #[cfg(not(feature = "parallel"))]
    (a(), b())
}

/// The best-scoring model `estimate` fits to a sample (then refitted to its inliers); `None`
/// when no sample gives one with a positive score.
fn best_fit(
    c: &Correspondences,
    samples: &[Vec<usize>],
    estimate: Estimator,
    score: fn(&Correspondences, &Matrix3<f64>, &mut [bool]) -> Option<f64>,
) -> Option<Fit> {
    let mut best: Option<Fit> = None;
    let mut inliers = vec![false; c.len()];
    for sample in samples {
        let x1: Vec<_> = sample.iter().map(|&i| c.x1[i]).collect();
        let x2: Vec<_> = sample.iter().map(|&i| c.x2[i]).collect();
        let Some(model) = estimate(&x1, &x2) else {
            continue;
        };
        let Some(s) = score(c, &model, &mut inliers) else {
            continue;
        };
        if s > best.as_ref().map_or(0.0, |b| b.score) {
            best = Some(Fit {
                model,
                score: s,
                inliers: inliers.clone(),
            });
        }
    }
    // The best sample's model fitted again to all its inliers, kept when it scores at least
    // as well: a minimal sample's model carries its eight points' noise into the motion.
    let best = best?;
    let x1: Vec<_> = (0..c.len())
        .filter(|&i| best.inliers[i])
        .map(|i| c.x1[i])
        .collect();
    let x2: Vec<_> = (0..c.len())
        .filter(|&i| best.inliers[i])
        .map(|i| c.x2[i])
        .collect();
    let refit = estimate(&x1, &x2).and_then(|model| {
        let s = score(c, &model, &mut inliers)?;
        (s >= best.score).then_some(Fit {
            model,
            score: s,
            inliers,
        })
    });
    Some(refit.unwrap_or(best))
}

/// ORB-SLAM2's homography score: for each view a transfer error within the χ² gate adds
/// `gate − χ²`; an inlier is within it in both. `None` for a singular homography.
fn score_homography(c: &Correspondences, h_21: &Matrix3<f64>, inliers: &mut [bool]) -> Option<f64> {
    let h_12 = h_21.try_inverse()?;
    let mut score = 0.0;
    for (i, inlier) in inliers.iter_mut().enumerate() {
        let (e1, e2) = transfer_errors(h_21, &h_12, &c.x1[i], &c.x2[i]);
        let (chi1, chi2) = (e1 * c.information1[i], e2 * c.information2[i]);
        *inlier = chi1 <= CHI2_TRANSFER && chi2 <= CHI2_TRANSFER;
        score +=
            gated(chi1, CHI2_TRANSFER, CHI2_TRANSFER) + gated(chi2, CHI2_TRANSFER, CHI2_TRANSFER);
    }
    Some(score)
}

/// ORB-SLAM2's fundamental-matrix score: each epipolar distance within the 1-dof gate adds
/// `5.991 − χ²` (the homography's scale, so that the two scores compare).
fn score_fundamental(
    c: &Correspondences,
    f_21: &Matrix3<f64>,
    inliers: &mut [bool],
) -> Option<f64> {
    let mut score = 0.0;
    for (i, inlier) in inliers.iter_mut().enumerate() {
        let (e1, e2) = epipolar_errors(f_21, &c.x1[i], &c.x2[i]);
        let (chi1, chi2) = (e1 * c.information1[i], e2 * c.information2[i]);
        *inlier = chi1 <= CHI2_EPIPOLAR && chi2 <= CHI2_EPIPOLAR;
        score +=
            gated(chi1, CHI2_EPIPOLAR, CHI2_TRANSFER) + gated(chi2, CHI2_EPIPOLAR, CHI2_TRANSFER);
    }
    Some(score)
}

/// `score − χ²` when `χ²` is within `gate`, else 0.
fn gated(chi2: f64, gate: f64, score: f64) -> f64 {
    if chi2 <= gate { score - chi2 } else { 0.0 }
}

/// One motion hypothesis checked by triangulating the inliers.
struct Reconstruction {
    t_cr: Se3,
    /// Inliers that triangulate in front of both views within the reprojection gates.
    good: usize,
    parallax_deg: f64,
    /// `(correspondence, position in the reference frame)` of the good points with parallax.
    points: Vec<(usize, Vector3<f64>)>,
}

/// The motion that clearly triangulates the most inliers, with enough of them and enough
/// parallax (ORB-SLAM2's `ReconstructH` / `ReconstructF` acceptance), or why not.
fn choose_motion(
    model: TwoViewModel,
    c: &Correspondences,
    inliers: &[bool],
    camera: &StereoPinhole,
    motions: &[Se3],
    config: &MonocularStartConfig,
) -> Result<Reconstruction, NotYet> {
    let mut checked: Vec<Reconstruction> = motions
        .iter()
        .map(|m| check_motion(m, c, inliers, camera))
        .collect();
    // Ranked by the points they triangulate with parallax: ORB-SLAM2 also counts those near
    // infinity, which any motion that puts them near its epipole explains. Measured on the
    // planar test scene (a sideways step before a plane 6 m away): its count gives the true
    // motion 345 points and the plane's dual motion, forward, 293 (ambiguous: no start); with
    // parallax only 345 against 124.
    checked.sort_by_key(|r| std::cmp::Reverse((r.points.len(), r.good)));
    let mut checked = checked.into_iter();
    let best = checked.next().ok_or(NotYet::NoModel)?;
    let second = checked.next().map_or(0, |r| r.points.len());
    let n_inliers = inliers.iter().filter(|i| **i).count();
    let required = config
        .min_points
        .max((config.min_triangulated_fraction * n_inliers as f64).ceil() as usize);
    if best.good < required {
        return Err(NotYet::TooFewPoints {
            model,
            good: best.good,
            required,
        });
    }
    let n_best = best.points.len();
    let similar = match model {
        TwoViewModel::Fundamental => second as f64 > FUNDAMENTAL_SIMILAR * n_best as f64,
        TwoViewModel::Homography => second as f64 >= HOMOGRAPHY_SIMILAR * n_best as f64,
    };
    if similar {
        return Err(NotYet::Ambiguous {
            model,
            best: n_best,
            second,
        });
    }
    if best.parallax_deg < config.min_parallax_deg {
        return Err(NotYet::LowParallax {
            model,
            parallax_deg: best.parallax_deg,
            required_deg: config.min_parallax_deg,
        });
    }
    Ok(best)
}

/// ORB-SLAM2's `CheckRT`: each inlier triangulated under the motion `t_cr` (unit baseline),
/// good when in front of both cameras (unless nearly at infinity) and reprojecting within
/// 2 σ in both views.
fn check_motion(
    t_cr: &Se3,
    c: &Correspondences,
    inliers: &[bool],
    camera: &StereoPinhole,
) -> Reconstruction {
    let ray = |x: &Vector2<f64>| {
        Vector2::new((x.x - camera.cx) / camera.fx, (x.y - camera.cy) / camera.fy)
    };
    let project = |p: &Vector3<f64>| {
        Vector2::new(
            camera.fx * p.x / p.z + camera.cx,
            camera.fy * p.y / p.z + camera.cy,
        )
    };
    let centre = t_cr.inverse().translation;
    let mut cosines = Vec::new();
    let mut points = Vec::new();
    for i in (0..c.len()).filter(|&i| inliers[i]) {
        let Some(p_r) = triangulate(&ray(&c.x1[i]), &Se3::identity(), &ray(&c.x2[i]), t_cr) else {
            continue;
        };
        let p_c = t_cr.act(&p_r);
        let cos = p_r.dot(&(p_r - centre)) / (p_r.norm() * (p_r - centre).norm());
        if !cos.is_finite() {
            continue;
        }
        let at_infinity = cos >= NEAR_INFINITY_COS;
        if !at_infinity && (p_r.z <= 0.0 || p_c.z <= 0.0) {
            continue;
        }
        let e1 = (project(&p_r) - c.x1[i]).norm_squared() * c.information1[i];
        let e2 = (project(&p_c) - c.x2[i]).norm_squared() * c.information2[i];
        if !(e1 <= REPROJECTION_GATE_SIGMAS2 && e2 <= REPROJECTION_GATE_SIGMAS2) {
            continue;
        }
        cosines.push(cos);
        if !at_infinity {
            points.push((i, p_r));
        }
    }
    cosines.sort_by(f64::total_cmp);
    let parallax_deg = cosines
        .get(PARALLAX_RANK.min(cosines.len().saturating_sub(1)))
        .map_or(0.0, |cos| cos.clamp(-1.0, 1.0).acos().to_degrees());
    Reconstruction {
        t_cr: *t_cr,
        good: cosines.len(),
        parallax_deg,
        points,
    }
}
