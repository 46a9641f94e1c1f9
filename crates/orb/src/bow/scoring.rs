//! DBoW2's weighting schemes and similarity scores, with DBoW2's numbering (the integers of
//! the text format's first line) and its formulas to the floating-point operation.

use super::vector::BowVector;
use crate::error::{Error, Result};

/// How word weights are formed (DBoW2's `WeightingType`; the discriminant is the file code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Weighting {
    /// Term frequency times the inverse document frequency of the training set (ORB-SLAM2).
    TfIdf = 0,
    /// Term frequency only.
    Tf = 1,
    /// Inverse document frequency only (each word counted once per image).
    Idf = 2,
    /// 1 for every word present.
    Binary = 3,
}

/// How two bag-of-words vectors are compared (DBoW2's `ScoringType`; discriminant = file code).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Scoring {
    /// `1 - ½‖v/|v|₁ - w/|w|₁‖₁` in `[0, 1]` (ORB-SLAM2).
    L1 = 0,
    /// `1 - √(1 - v·w)` on L2-normalised vectors, in `[0, 1]`.
    L2 = 1,
    /// `2 Σ vᵢwᵢ/(vᵢ+wᵢ)` on L1-normalised vectors, in `[0, 1]`.
    ChiSquare = 2,
    /// Kullback-Leibler divergence of `v` from `w` (lower is more similar; words absent from
    /// `w` count with DBoW2's `log(DBL_EPSILON)`).
    KullbackLeibler = 3,
    /// Bhattacharyya coefficient `Σ √(vᵢwᵢ)` on L1-normalised vectors, in `[0, 1]`.
    Bhattacharyya = 4,
    /// Plain dot product of the unnormalised vectors.
    DotProduct = 5,
}

/// The command-line names of the weightings.
const WEIGHTING_NAMES: [(&str, Weighting); 4] = [
    ("tf-idf", Weighting::TfIdf),
    ("tf", Weighting::Tf),
    ("idf", Weighting::Idf),
    ("binary", Weighting::Binary),
];

/// The command-line names of the scorings.
const SCORING_NAMES: [(&str, Scoring); 6] = [
    ("l1", Scoring::L1),
    ("l2", Scoring::L2),
    ("chi-square", Scoring::ChiSquare),
    ("kl", Scoring::KullbackLeibler),
    ("bhattacharyya", Scoring::Bhattacharyya),
    ("dot", Scoring::DotProduct),
];

/// The value named `name` in `table`, else the error "unknown WHAT "name"".
fn by_name<T: Copy>(table: &[(&str, T)], name: &str, what: &str) -> std::result::Result<T, String> {
    let found = table.iter().find(|(n, _)| *n == name);
    found
        .map(|&(_, value)| value)
        .ok_or_else(|| format!("unknown {what} {name:?}"))
}

impl std::str::FromStr for Weighting {
    type Err = String;

    /// `tf-idf`, `tf`, `idf` or `binary`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        by_name(&WEIGHTING_NAMES, s, "weighting")
    }
}

impl std::str::FromStr for Scoring {
    type Err = String;

    /// `l1`, `l2`, `chi-square`, `kl`, `bhattacharyya` or `dot`.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        by_name(&SCORING_NAMES, s, "scoring")
    }
}

impl Scoring {
    /// Every scoring, in file-code order.
    pub const ALL: [Scoring; 6] = [
        Scoring::L1,
        Scoring::L2,
        Scoring::ChiSquare,
        Scoring::KullbackLeibler,
        Scoring::Bhattacharyya,
        Scoring::DotProduct,
    ];
}

/// DBoW2's `GeneralScoring::LOG_EPS`.
const LOG_EPS: f64 = -52.0 * std::f64::consts::LN_2; // ln(DBL_EPSILON) = ln(2^-52)

impl Weighting {
    /// The weighting of file code `code`.
    pub fn from_code(code: i64) -> Result<Self> {
        Ok(match code {
            0 => Self::TfIdf,
            1 => Self::Tf,
            2 => Self::Idf,
            3 => Self::Binary,
            _ => {
                return Err(Error::invalid(
                    "weighting",
                    code,
                    "must be 0 (tf-idf), 1 (tf), 2 (idf) or 3 (binary)",
                ));
            }
        })
    }

    /// Whether repeated words add up (tf, tf-idf) or count once (idf, binary).
    pub(crate) fn counts_frequency(self) -> bool {
        matches!(self, Self::TfIdf | Self::Tf)
    }

    /// Whether leaf weights are inverse document frequencies (else all 1).
    pub(crate) fn uses_idf(self) -> bool {
        matches!(self, Self::TfIdf | Self::Idf)
    }
}

impl Scoring {
    /// The scoring of file code `code`.
    pub fn from_code(code: i64) -> Result<Self> {
        Ok(match code {
            0 => Self::L1,
            1 => Self::L2,
            2 => Self::ChiSquare,
            3 => Self::KullbackLeibler,
            4 => Self::Bhattacharyya,
            5 => Self::DotProduct,
            _ => {
                return Err(Error::invalid(
                    "scoring",
                    code,
                    "must be in 0..=5 (L1, L2, chi-square, KL, Bhattacharyya, dot)",
                ));
            }
        })
    }

    /// The norm vectors are divided by after a transform: `Some(true)` L2, `Some(false)` L1.
    pub(crate) fn normalization(self) -> Option<bool> {
        match self {
            Self::L2 => Some(true),
            Self::DotProduct => None,
            _ => Some(false),
        }
    }

    /// Whether a larger score means more similar (all but Kullback-Leibler).
    pub fn higher_is_better(self) -> bool {
        self != Self::KullbackLeibler
    }

    /// The score of `v` against `w` exactly as DBoW2's scoring objects compute it (both
    /// vectors as produced by a transform with this scoring).
    pub fn score(self, v: &BowVector, w: &BowVector) -> f64 {
        let mut acc = 0.0;
        let (a, b) = (v.entries(), w.entries());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            let ((wa, x), (wb, y)) = (a[i], b[j]);
            match wa.cmp(&wb) {
                std::cmp::Ordering::Equal => {
                    acc += self.common_term(x, y);
                    i += 1;
                    j += 1;
                }
                std::cmp::Ordering::Less => i += 1,
                std::cmp::Ordering::Greater => j += 1,
            }
        }
        self.finish(acc, self.query_base(v))
    }

    /// What a word present in both vectors (weights `q`, `d`) adds to the accumulator. For
    /// Kullback-Leibler it is relative to [`Scoring::query_base`], which counts every word
    /// of the query as absent from the other vector.
    pub(crate) fn common_term(self, q: f64, d: f64) -> f64 {
        match self {
            Self::L1 => (q - d).abs() - q.abs() - d.abs(),
            Self::L2 | Self::DotProduct => q * d,
            Self::ChiSquare => {
                if q + d != 0.0 {
                    q * d / (q + d)
                } else {
                    0.0
                }
            }
            Self::KullbackLeibler => {
                if q != 0.0 && d != 0.0 {
                    q * (q / d).ln() - q * (q.ln() - LOG_EPS)
                } else {
                    0.0
                }
            }
            Self::Bhattacharyya => (q * d).sqrt(),
        }
    }

    /// The part of the score that depends on the query alone (only Kullback-Leibler has one).
    pub(crate) fn query_base(self, v: &BowVector) -> f64 {
        match self {
            Self::KullbackLeibler => v
                .entries()
                .iter()
                .filter(|e| e.1 != 0.0)
                .map(|e| e.1 * (e.1.ln() - LOG_EPS))
                .sum(),
            _ => 0.0,
        }
    }

    /// The score from the accumulated common terms and the query's base.
    pub(crate) fn finish(self, acc: f64, base: f64) -> f64 {
        match self {
            Self::L1 => -acc / 2.0,
            Self::L2 => {
                if acc >= 1.0 {
                    1.0 // rounding
                } else {
                    1.0 - (1.0 - acc).sqrt()
                }
            }
            Self::ChiSquare => 2.0 * acc,
            Self::KullbackLeibler => base + acc,
            Self::Bhattacharyya | Self::DotProduct => acc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn normalized(pairs: Vec<(u32, f64)>, s: Scoring) -> BowVector {
        let mut v = BowVector::from_pairs(pairs);
        if let Some(l2) = s.normalization() {
            v.normalize(l2);
        }
        v
    }

    #[test]
    fn log_eps_is_dbl_epsilon() {
        assert_eq!(LOG_EPS, f64::EPSILON.ln());
    }

    #[test]
    fn codes_round_trip_and_reject_unknown() {
        for c in 0..6 {
            assert_eq!(Scoring::from_code(c).map(|s| s as i64), Ok(c));
        }
        for c in 0..4 {
            assert_eq!(Weighting::from_code(c).map(|w| w as i64), Ok(c));
        }
        assert!(Scoring::from_code(6).is_err() && Weighting::from_code(-1).is_err());
    }

    #[test]
    fn scores_match_their_definitions() {
        let a = vec![(1, 2.0), (3, 1.0), (4, 1.0)];
        let b = vec![(1, 1.0), (2, 1.0), (4, 2.0)];
        // dense versions over words 1..=4
        let dense = |p: &BowVector| -> Vec<f64> { (1..=4).map(|w| p.get(w)).collect() };
        for s in Scoring::ALL {
            let (v, w) = (normalized(a.clone(), s), normalized(b.clone(), s));
            let (x, y) = (dense(&v), dense(&w));
            let pairs = x.iter().zip(&y);
            let expected = match s {
                Scoring::L1 => 1.0 - 0.5 * pairs.map(|(p, q)| (p - q).abs()).sum::<f64>(),
                Scoring::L2 => 1.0 - (1.0 - pairs.map(|(p, q)| p * q).sum::<f64>()).sqrt(),
                Scoring::ChiSquare => {
                    2.0 * pairs
                        .filter(|(p, q)| *p + *q > 0.0)
                        .map(|(p, q)| p * q / (p + q))
                        .sum::<f64>()
                }
                Scoring::KullbackLeibler => pairs
                    .filter(|(p, _)| **p > 0.0)
                    .map(|(p, q)| {
                        if *q > 0.0 {
                            p * (p / q).ln()
                        } else {
                            p * (p.ln() - LOG_EPS)
                        }
                    })
                    .sum(),
                Scoring::Bhattacharyya => pairs.map(|(p, q)| (p * q).sqrt()).sum(),
                Scoring::DotProduct => pairs.map(|(p, q)| p * q).sum(),
            };
            let got = s.score(&v, &w);
            assert!((got - expected).abs() < 1e-12, "{s:?}: {got} vs {expected}");
            if s != Scoring::KullbackLeibler && s != Scoring::DotProduct {
                assert!((s.score(&v, &v) - 1.0).abs() < 1e-12, "{s:?} self-score");
            }
        }
    }
}
