//! `T_wo`, the ENU frame O in the SLAM world W (`p_w = T_wo · p_o`), from pairs of positions
//! collected while visual-inertial tracking and GPS are both good.
//!
//! Once the IMU is initialised both frames are gravity aligned, so `T_wo` has 4 degrees of
//! freedom: a yaw and a translation. [`align_4dof`] solves the weighted least squares in closed
//! form (the yaw from the weighted 2-D cross-covariance, the translation from the weighted
//! centroids). A visual-only world is not gravity aligned and may have an arbitrary scale:
//! [`align_6dof_or_7dof`] fits the 6-DoF rigid or 7-DoF similarity transform (Umeyama 1991, weighted).
//!
//! Whether the motion so far determines the rotation is in [`Alignment::observable`]: with
//! weights equal to the pairs' inverse variances, the Gauss-Newton information of the rotation
//! is `Σ wᵢ ([aᵢ]×)ᵀ [aᵢ]×` (`aᵢ` the centred ENU positions); for the 4-DoF fit its yaw entry is
//! `Σ wᵢ (aᵢₓ² + aᵢᵧ²)`. The rotation's standard deviation is the inverse square root of the
//! weakest direction; a robot standing still or driving a straight line (for 6-DoF) is not
//! observable whatever the number of pairs. [`Aligner`] keeps a sliding window of pairs.

use std::collections::VecDeque;

use nalgebra::{Matrix3, Vector3};
use slam_optim::lie::{Se3, So3};

use crate::error::{Error, Result};

/// One correspondence: the body (or antenna) position in the SLAM world and in ENU at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AlignmentPair {
    /// Time, s.
    pub t: f64,
    /// Position in the SLAM world W, m.
    pub slam: Vector3<f64>,
    /// Position in the ENU frame O, m.
    pub enu: Vector3<f64>,
    /// Inverse variance of the pair's disagreement, 1/m² (e.g. `1 / (σ_gps² + σ_slam²)`).
    pub weight: f64,
}

/// Which transform to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AlignmentModel {
    /// Yaw + translation (both frames gravity aligned).
    Yaw4Dof,
    /// Rotation + translation.
    Rigid6Dof,
    /// Rotation + translation + scale (visual-only, monocular).
    Similarity7Dof,
}

/// A fitted `T_wo`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// `T_wo`: maps ENU coordinates into the SLAM world (rotation and translation).
    pub t_wo: Se3,
    /// Scale `s` of `p_w = s R p_o + t` (1 except for the 7-DoF fit).
    pub scale: f64,
    /// Root-mean-square residual over the pairs, m.
    pub rms: f64,
    /// Standard deviation of the rotation in its weakest direction, rad (yaw for 4-DoF).
    pub rotation_sigma: f64,
    /// Standard deviation of the translation per axis, m (`1 / √Σw`).
    pub translation_sigma: f64,
    /// Number of pairs used.
    pub pairs: usize,
    /// Whether enough pairs spread widely enough: `pairs >= min_pairs` and
    /// `rotation_sigma <= max_rotation_sigma`.
    pub observable: bool,
}

impl Alignment {
    /// `p_w` of an ENU position.
    pub fn enu_to_world(&self, enu: &Vector3<f64>) -> Vector3<f64> {
        self.t_wo.rotation.act(enu) * self.scale + self.t_wo.translation
    }
}

/// Settings of the alignment and its observability test.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AlignmentConfig {
    /// Transform to fit.
    pub model: AlignmentModel,
    /// Sliding window length, s.
    pub window: f64,
    /// Most pairs kept (the oldest go first).
    pub max_pairs: usize,
    /// Fewest pairs for an observable fit.
    pub min_pairs: usize,
    /// Largest rotation standard deviation for an observable fit, rad.
    pub max_rotation_sigma: f64,
    /// Outlier gate on `weight · |residual|²` (χ², 3 degrees of freedom; 16.27 is the 99.9%
    /// quantile): pairs beyond it are left out and the fit is redone, until the set is stable.
    pub outlier_chi2: f64,
}

impl Default for AlignmentConfig {
    /// 4-DoF, 60 s window, at most 600 pairs, at least 10, yaw σ ≤ 1°, 99.9% outlier gate.
    fn default() -> Self {
        Self {
            model: AlignmentModel::Yaw4Dof,
            window: 60.0,
            max_pairs: 600,
            min_pairs: 10,
            max_rotation_sigma: 1f64.to_radians(),
            outlier_chi2: 16.27,
        }
    }
}

/// Weighted centroids of both sides, the total weight, and the pairs checked.
fn centroids(pairs: &[AlignmentPair], min: usize) -> Result<(Vector3<f64>, Vector3<f64>, f64)> {
    if pairs.len() < min {
        return Err(Error::Degenerate(format!(
            "alignment needs at least {min} pairs, got {}",
            pairs.len()
        )));
    }
    let mut w_sum = 0.0;
    let (mut cw, mut co) = (Vector3::zeros(), Vector3::zeros());
    for (i, p) in pairs.iter().enumerate() {
        let finite = p.slam.iter().chain(p.enu.iter()).all(|x| x.is_finite());
        if !(finite && p.weight.is_finite() && p.weight > 0.0) {
            return Err(Error::NonFinite {
                what: format!("alignment pair {i} (positions or weight <= 0)"),
                value: format!("{p:?}"),
            });
        }
        w_sum += p.weight;
        cw += p.slam * p.weight;
        co += p.enu * p.weight;
    }
    Ok((cw / w_sum, co / w_sum, w_sum))
}

/// Root-mean-square residual of `p_w ≈ s R p_o + t`.
fn rms(pairs: &[AlignmentPair], r: &So3, s: f64, t: &Vector3<f64>) -> f64 {
    let sum: f64 = pairs
        .iter()
        .map(|p| (p.slam - (r.act(&p.enu) * s + t)).norm_squared())
        .sum();
    (sum / pairs.len() as f64).sqrt()
}

/// The weighted 4-DoF fit (yaw + translation); `min_pairs` and `max_yaw_sigma` decide
/// [`Alignment::observable`]. An error with fewer than 2 pairs or bad numbers.
pub fn align_4dof(
    pairs: &[AlignmentPair],
    min_pairs: usize,
    max_yaw_sigma: f64,
) -> Result<Alignment> {
    let (cw, co, w_sum) = centroids(pairs, 2)?;
    let (mut dot, mut cross, mut info) = (0.0, 0.0, 0.0);
    for p in pairs {
        let a = p.enu - co;
        let b = p.slam - cw;
        dot += p.weight * (a.x * b.x + a.y * b.y);
        cross += p.weight * (a.x * b.y - a.y * b.x);
        info += p.weight * (a.x * a.x + a.y * a.y);
    }
    let yaw = cross.atan2(dot);
    let r = So3::from_yaw(yaw);
    let t = cw - r.act(&co);
    let rotation_sigma = if info > 0.0 {
        info.sqrt().recip()
    } else {
        f64::INFINITY
    };
    Ok(Alignment {
        t_wo: Se3::new(r, t),
        scale: 1.0,
        rms: rms(pairs, &r, 1.0, &t),
        rotation_sigma,
        translation_sigma: w_sum.sqrt().recip(),
        pairs: pairs.len(),
        observable: pairs.len() >= min_pairs && rotation_sigma <= max_yaw_sigma,
    })
}

/// The weighted Umeyama fit (`slam_optim::align::umeyama_weighted`, ENU onto SLAM): rigid
/// (6-DoF) or with scale (7-DoF), with the rotation's information from the spread of the ENU
/// points. An error with fewer than 3 pairs or bad numbers.
pub fn align_6dof_or_7dof(
    pairs: &[AlignmentPair],
    with_scale: bool,
    min_pairs: usize,
    max_rotation_sigma: f64,
) -> Result<Alignment> {
    let (_, co, w_sum) = centroids(pairs, 3)?;
    let enu: Vec<Vector3<f64>> = pairs.iter().map(|p| p.enu).collect();
    let slam: Vec<Vector3<f64>> = pairs.iter().map(|p| p.slam).collect();
    let weights: Vec<f64> = pairs.iter().map(|p| p.weight).collect();
    let fit = slam_optim::align::umeyama_weighted(&enu, &slam, &weights, with_scale)
        .map_err(|e| Error::Degenerate(format!("alignment: {e}")))?;
    let (r, t, scale) = (
        fit.transform.rotation,
        fit.transform.translation,
        fit.transform.scale,
    );
    let info = pairs.iter().fold(Matrix3::zeros(), |info, p| {
        let a = p.enu - co;
        info + (Matrix3::identity() * a.norm_squared() - a * a.transpose()) * p.weight
    });
    let weakest = info.symmetric_eigenvalues().min();
    let rotation_sigma = if weakest > 0.0 {
        weakest.sqrt().recip() / scale
    } else {
        f64::INFINITY
    };
    Ok(Alignment {
        t_wo: Se3::new(r, t),
        scale,
        rms: rms(pairs, &r, scale, &t),
        rotation_sigma,
        translation_sigma: w_sum.sqrt().recip(),
        pairs: pairs.len(),
        observable: pairs.len() >= min_pairs && rotation_sigma <= max_rotation_sigma,
    })
}

/// A sliding window of pairs and the fit over it.
#[derive(Debug, Clone)]
pub struct Aligner {
    config: AlignmentConfig,
    pairs: VecDeque<AlignmentPair>,
}

impl Aligner {
    /// An empty window.
    pub fn new(config: AlignmentConfig) -> Self {
        Self {
            config,
            pairs: VecDeque::new(),
        }
    }

    /// Adds a pair (times must increase) and drops those older than the window.
    pub fn push(&mut self, pair: AlignmentPair) -> Result<()> {
        if let Some(last) = self.pairs.back()
            && (pair.t <= last.t || pair.t.is_nan())
        {
            return Err(Error::NonIncreasingTime {
                what: "alignment pair",
                time: pair.t,
                previous: last.t,
            });
        }
        self.pairs.push_back(pair);
        while self.pairs.len() > self.config.max_pairs
            || self
                .pairs
                .front()
                .is_some_and(|p| p.t < pair.t - self.config.window)
        {
            self.pairs.pop_front();
        }
        Ok(())
    }

    /// Pairs in the window.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether the window is empty.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Forgets every pair (e.g. after a loop closure moved the map).
    pub fn clear(&mut self) {
        self.pairs.clear();
    }

    /// The fit over the window with the configured model, leaving out the pairs beyond the
    /// outlier gate (GPS multipath while tracking) and refitting until the inliers are stable
    /// (at most 10 rounds). [`Alignment::pairs`] counts the inliers.
    pub fn estimate(&self) -> Result<Alignment> {
        let all: Vec<AlignmentPair> = self.pairs.iter().copied().collect();
        let mut inliers = all.clone();
        let mut fit = self.fit(&inliers)?;
        for _ in 0..10 {
            let next: Vec<AlignmentPair> = all
                .iter()
                .filter(|p| {
                    p.weight * (p.slam - fit.enu_to_world(&p.enu)).norm_squared()
                        <= self.config.outlier_chi2
                })
                .copied()
                .collect();
            if next.len() == inliers.len() || next.len() < 3 {
                break;
            }
            inliers = next;
            fit = self.fit(&inliers)?;
        }
        Ok(fit)
    }

    fn fit(&self, pairs: &[AlignmentPair]) -> Result<Alignment> {
        let c = &self.config;
        match c.model {
            AlignmentModel::Yaw4Dof => align_4dof(pairs, c.min_pairs, c.max_rotation_sigma),
            AlignmentModel::Rigid6Dof => {
                align_6dof_or_7dof(pairs, false, c.min_pairs, c.max_rotation_sigma)
            }
            AlignmentModel::Similarity7Dof => {
                align_6dof_or_7dof(pairs, true, c.min_pairs, c.max_rotation_sigma)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;
    use slam_optim::lie::LieGroup;

    /// Pairs on a curve in ENU mapped by `t_wo` (and scale), with a deterministic wobble.
    fn pairs(t_wo: &Se3, scale: f64, n: usize, extent: f64, noise: f64) -> Vec<AlignmentPair> {
        (0..n)
            .map(|i| {
                let s = i as f64 / n as f64;
                let enu = Vector3::new(extent * (3.0 * s).cos(), extent * (2.0 * s).sin(), 2.0 * s);
                let wobble = Vector3::new(
                    (i as f64 * 1.7).sin(),
                    (i as f64 * 2.3).cos(),
                    (i as f64 * 0.9).sin(),
                );
                AlignmentPair {
                    t: i as f64 * 0.25,
                    slam: t_wo.rotation.act(&enu) * scale + t_wo.translation + wobble * noise,
                    enu,
                    weight: 1.0,
                }
            })
            .collect()
    }

    #[test]
    fn four_dof_recovers_yaw_and_translation() {
        let truth = Se3::new(So3::from_yaw(-2.5), Vector3::new(100.0, -20.0, 3.0));
        let a = align_4dof(&pairs(&truth, 1.0, 200, 50.0, 0.0), 10, 0.01).unwrap();
        assert!(truth.minus(&a.t_wo).norm() < 1e-9 && a.rms < 1e-9);
        assert!(a.observable && a.rotation_sigma < 0.01);
        // With noise: close, and the yaw σ is about the error scale.
        let a = align_4dof(&pairs(&truth, 1.0, 200, 50.0, 1.0), 10, 0.01).unwrap();
        let err = truth.minus(&a.t_wo);
        assert!(err[2].abs() < 0.01 && a.rms > 0.5, "{err} {}", a.rms);
        // Standing still: not observable.
        let a = align_4dof(&pairs(&truth, 1.0, 200, 0.01, 0.0), 10, 0.01).unwrap();
        assert!(!a.observable);
        assert!(align_4dof(&pairs(&truth, 1.0, 1, 5.0, 0.0), 1, 0.01).is_err());
    }

    #[test]
    fn umeyama_recovers_rigid_and_similarity() {
        let truth = Se3::exp(&Vector6::new(0.3, -0.2, 1.2, 5.0, 6.0, -7.0));
        let a = align_6dof_or_7dof(&pairs(&truth, 1.0, 100, 30.0, 0.0), false, 10, 0.05).unwrap();
        assert!(truth.minus(&a.t_wo).norm() < 1e-8 && (a.scale - 1.0).abs() < 1e-12);
        assert!(a.observable);
        let a = align_6dof_or_7dof(&pairs(&truth, 0.37, 100, 30.0, 0.0), true, 10, 0.05).unwrap();
        assert!(truth.minus(&a.t_wo).norm() < 1e-8 && (a.scale - 0.37).abs() < 1e-10);
        assert!(
            (a.enu_to_world(&Vector3::new(1.0, 2.0, 3.0))
                - (truth.rotation.act(&Vector3::new(1.0, 2.0, 3.0)) * 0.37 + truth.translation))
                .norm()
                < 1e-8
        );
        // On a straight line the rotation about it is free: not observable.
        let line: Vec<AlignmentPair> = (0..50)
            .map(|i| {
                let enu = Vector3::new(i as f64, 0.0, 0.0);
                AlignmentPair {
                    t: i as f64,
                    slam: truth.rotation.act(&enu),
                    enu,
                    weight: 1.0,
                }
            })
            .collect();
        assert!(
            !align_6dof_or_7dof(&line, false, 10, 0.05)
                .unwrap()
                .observable
        );
    }

    #[test]
    fn window_slides_and_bad_pairs_are_errors() {
        let truth = Se3::new(So3::from_yaw(0.6), Vector3::new(1.0, 2.0, 0.0));
        let mut aligner = Aligner::new(AlignmentConfig {
            window: 10.0,
            ..Default::default()
        });
        for p in pairs(&truth, 1.0, 200, 40.0, 0.0) {
            aligner.push(p).unwrap();
        }
        // 0.25 s spacing over a 10 s window, both ends included.
        assert_eq!(aligner.len(), 41);
        let a = aligner.estimate().unwrap();
        assert!(truth.minus(&a.t_wo).norm() < 1e-9);
        // Two 20 m multipath outliers: left out, the fit stays exact.
        let mut with_outliers = Aligner::new(AlignmentConfig {
            window: 10.0,
            ..Default::default()
        });
        for (i, mut p) in pairs(&truth, 1.0, 200, 40.0, 0.0).into_iter().enumerate() {
            if i == 170 || i == 185 {
                p.enu.x += 20.0;
            }
            with_outliers.push(p).unwrap();
        }
        let a = with_outliers.estimate().unwrap();
        assert!(truth.minus(&a.t_wo).norm() < 1e-9 && a.pairs == 39, "{a:?}");
        let last = AlignmentPair {
            t: 0.0,
            slam: Vector3::zeros(),
            enu: Vector3::zeros(),
            weight: 1.0,
        };
        assert!(aligner.push(last).is_err());
        let nan = AlignmentPair {
            t: 100.0,
            weight: f64::NAN,
            ..last
        };
        aligner.push(nan).unwrap();
        assert!(aligner.estimate().is_err());
        aligner.clear();
        assert!(aligner.is_empty() && aligner.estimate().is_err());
    }
}
