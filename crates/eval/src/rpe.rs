//! Relative pose error: the pose pairs evo's `filters.id_pairs_from_delta` selects and the error
//! `E = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j)` of reference `Q` and estimate `P` (TUM RGB-D benchmark).

use slam_optim::lie::{Se3, So3};

/// The unit of the RPE's delta.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum DeltaUnit {
    /// Index distance.
    #[default]
    Frames,
    /// Travelled path length in metres (on the poses the pairs are taken from).
    Metres,
}

impl std::str::FromStr for DeltaUnit {
    type Err = String;

    /// `frames` (or `f`) and `m` (or `metres`, `meters`), as evo's `--delta_unit`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "frames" | "f" => Ok(Self::Frames),
            "m" | "metres" | "meters" => Ok(Self::Metres),
            other => Err(format!("unknown delta unit {other:?} (frames, m)")),
        }
    }
}

/// Which pose pairs the RPE compares.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RpeSettings {
    /// Distance between the poses of a pair: frames (a whole number) or metres.
    pub delta: f64,
    /// The unit of `delta`.
    pub unit: DeltaUnit,
    /// All pairs `(i, j)` at the distance instead of consecutive ones.
    pub all_pairs: bool,
    /// Relative tolerance of the path distance for all pairs in metres (evo: 0.1).
    pub rel_delta_tol: f64,
    /// Take the pairs from the reference's path instead of the estimate's (evo's default: the
    /// estimate's).
    pub pairs_from_reference: bool,
}

impl Default for RpeSettings {
    /// evo's defaults: consecutive pairs one frame apart.
    fn default() -> Self {
        Self {
            delta: 1.0,
            unit: DeltaUnit::Frames,
            all_pairs: false,
            rel_delta_tol: 0.1,
            pairs_from_reference: false,
        }
    }
}

/// The index pairs for `settings` on `poses` (evo's `id_pairs_from_delta`).
pub fn pairs(poses: &[Se3], settings: &RpeSettings) -> Vec<(usize, usize)> {
    let n = poses.len();
    match settings.unit {
        DeltaUnit::Frames => {
            let delta = settings.delta as usize;
            if delta == 0 {
                return Vec::new();
            }
            if settings.all_pairs {
                (0..n.saturating_sub(delta))
                    .map(|i| (i, i + delta))
                    .collect()
            } else {
                let ids: Vec<usize> = (0..n).step_by(delta).collect();
                ids.windows(2).map(|w| (w[0], w[1])).collect()
            }
        }
        DeltaUnit::Metres if settings.all_pairs => pairs_by_path_all(
            poses,
            settings.delta,
            settings.rel_delta_tol * settings.delta,
        ),
        DeltaUnit::Metres => pairs_by_path(poses, settings.delta),
    }
}

/// Consecutive pairs: a new pose each time the path travelled since the last one reaches
/// `delta` (evo's `filter_pairs_by_path`, `all_pairs=False`).
fn pairs_by_path(poses: &[Se3], delta: f64) -> Vec<(usize, usize)> {
    if poses.is_empty() {
        return Vec::new();
    }
    let mut ids = vec![0];
    let mut path = 0.0;
    for i in 1..poses.len() {
        path += (poses[i].translation - poses[i - 1].translation).norm();
        if path >= delta {
            ids.push(i);
            path = 0.0;
        }
    }
    ids.windows(2).map(|w| (w[0], w[1])).collect()
}

/// All pairs: for each `i`, the later pose whose accumulated path distance from `i` is nearest
/// to `delta`, kept when within `tol`. evo scans all later poses (O(n²)); the accumulated
/// distances increase, so a binary search finds the same first minimiser.
fn pairs_by_path_all(poses: &[Se3], delta: f64, tol: f64) -> Vec<(usize, usize)> {
    let mut distances = Vec::with_capacity(poses.len());
    let mut total = 0.0;
    distances.push(0.0);
    for w in poses.windows(2) {
        total += (w[0].translation - w[1].translation).norm();
        distances.push(total);
    }
    let mut out = Vec::new();
    for i in 0..distances.len().saturating_sub(1) {
        let from_here = |j: usize| ((distances[j] - distances[i]) - delta).abs();
        // the first j > i with (d_j - d_i) - delta >= 0; the minimiser is it or the one before
        let later = &distances[i + 1..];
        let k = i + 1 + later.partition_point(|&d| (d - distances[i]) - delta < 0.0);
        let mut best = if k >= distances.len() || (k > i + 1 && from_here(k - 1) <= from_here(k)) {
            k - 1
        } else {
            k
        };
        while best > i + 1 && from_here(best - 1) == from_here(best) {
            best -= 1;
        }
        if from_here(best) <= tol {
            out.push((i, best));
        }
    }
    out
}

/// The relative error `E = (Q_i⁻¹ Q_j)⁻¹ (P_i⁻¹ P_j)` of reference `q` and estimate `p` over the
/// pair `(i, j)`, as its translation norm (metres) and rotation angle (radians).
///
/// Written out instead of composing four poses: `|t(E)| = |R_Pi^T (t_Pj - t_Pi) - R_Qi^T (t_Qj -
/// t_Qi)|` because `E`'s translation is the difference of the two relative translations rotated
/// by `(R_Qi^T R_Qj)^T`, which keeps the norm; the rotation is the plain quaternion product.
pub fn relative_error(q: &[Se3], p: &[Se3], (i, j): (usize, usize)) -> (f64, f64) {
    let dq = q[i].inverse_act(&q[j].translation);
    let dp = p[i].inverse_act(&p[j].translation);
    let (qi, qj) = (q[i].rotation.quaternion(), q[j].rotation.quaternion());
    let (pi, pj) = (p[i].rotation.quaternion(), p[j].rotation.quaternion());
    let r = (qi.inverse() * qj).inverse() * (pi.inverse() * pj);
    ((dp - dq).norm(), So3::from_quaternion(r).angle())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn line(steps: &[f64]) -> Vec<Se3> {
        let mut x = 0.0;
        let mut out = vec![Se3::from_translation(Vector3::zeros())];
        for s in steps {
            x += s;
            out.push(Se3::from_translation(Vector3::new(x, 0.0, 0.0)));
        }
        out
    }

    #[test]
    fn frame_pairs() {
        let poses = line(&[1.0; 6]);
        let consecutive = RpeSettings {
            delta: 2.0,
            ..RpeSettings::default()
        };
        assert_eq!(pairs(&poses, &consecutive), vec![(0, 2), (2, 4), (4, 6)]);
        let all = RpeSettings {
            all_pairs: true,
            ..consecutive
        };
        assert_eq!(pairs(&poses, &all).len(), 5);
    }

    #[test]
    fn path_pairs_match_a_brute_force_scan() {
        let steps: Vec<f64> = (0..200)
            .map(|i| 0.05 + 0.04 * ((i as f64) * 0.7).sin().abs())
            .collect();
        let poses = line(&steps);
        let settings = RpeSettings {
            delta: 1.0,
            unit: DeltaUnit::Metres,
            all_pairs: true,
            ..RpeSettings::default()
        };
        let d: Vec<f64> = poses.iter().map(|p| p.translation.x).collect();
        let mut brute = Vec::new();
        for i in 0..d.len() - 1 {
            let errs: Vec<f64> = d[i + 1..]
                .iter()
                .map(|x| ((x - d[i]) - 1.0).abs())
                .collect();
            let (k, e) =
                errs.iter().enumerate().fold(
                    (0, f64::INFINITY),
                    |b, (k, &e)| if e < b.1 { (k, e) } else { b },
                );
            if e <= 0.1 {
                brute.push((i, i + 1 + k));
            }
        }
        assert_eq!(pairs(&poses, &settings), brute);
        let consecutive = pairs(
            &poses,
            &RpeSettings {
                all_pairs: false,
                ..settings
            },
        );
        assert!(consecutive.windows(2).all(|w| w[0].1 == w[1].0));
        assert!(consecutive.iter().all(|&(i, j)| d[j] - d[i] >= 1.0));
    }

    #[test]
    fn identical_trajectories_have_identity_errors() {
        let poses = line(&[0.3, 0.4]);
        let (t, r) = relative_error(&poses, &poses, (0, 2));
        assert!(t < 1e-15 && r < 1e-15);
    }
}
