//! Error statistics as evo reports them.

/// Statistics of a list of errors (evo's `get_all_statistics` without `sse`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Statistics {
    /// Root mean square.
    pub rmse: f64,
    /// Mean.
    pub mean: f64,
    /// Median (mean of the two middle values for an even count, as numpy).
    pub median: f64,
    /// Population standard deviation (numpy's `std`, `ddof = 0`).
    pub std: f64,
    /// Smallest error.
    pub min: f64,
    /// Largest error.
    pub max: f64,
}

impl Statistics {
    /// The statistics of `errors`; `None` when empty or when an error is not finite.
    pub fn of(errors: &[f64]) -> Option<Self> {
        if errors.is_empty() || !errors.iter().all(|e| e.is_finite()) {
            return None;
        }
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let squares = errors.iter().map(|e| e * e).sum::<f64>();
        let variance = errors.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / n;
        // The median by selection (linear time) rather than a full sort.
        let mut work = errors.to_vec();
        let mid = work.len() / 2;
        let (below, upper, _) = work.select_nth_unstable_by(mid, f64::total_cmp);
        let upper = *upper;
        let median = if errors.len() % 2 == 1 {
            upper
        } else {
            0.5 * (below.iter().copied().fold(f64::NEG_INFINITY, f64::max) + upper)
        };
        let min = errors.iter().copied().fold(f64::INFINITY, f64::min);
        let max = errors.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Self {
            rmse: (squares / n).sqrt(),
            mean,
            median,
            std: variance.sqrt(),
            min,
            max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_computed_values() {
        let s = Statistics::of(&[1.0, 2.0, 3.0, 4.0]).expect("finite");
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.median, 2.5);
        assert_eq!(s.min, 1.0);
        assert_eq!(s.max, 4.0);
        assert!((s.rmse - 7.5f64.sqrt()).abs() < 1e-15);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-15);
        assert_eq!(
            Statistics::of(&[3.0, 1.0, 2.0]).map(|s| s.median),
            Some(2.0)
        );
    }

    #[test]
    fn empty_or_nan_gives_none() {
        assert_eq!(Statistics::of(&[]), None);
        assert_eq!(Statistics::of(&[1.0, f64::NAN]), None);
    }
}
