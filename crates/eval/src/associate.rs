//! Association of two trajectories by timestamp, exactly as evo's
//! `sync.associate_trajectories` (nearest-time method) does it.

/// Index pairs of associated poses.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Association {
    /// Indices into the reference (ground truth).
    pub reference: Vec<usize>,
    /// Indices into the estimate, same length.
    pub estimate: Vec<usize>,
}

/// Associates `reference` and `estimate` stamps (both non-decreasing): `offset` is added to
/// the estimate's stamps, pairs differ by at most `max_diff` seconds.
///
/// evo's rule, replicated step by step so that the same pairs come out: it starts from the
/// trajectory with fewer poses (the estimate when the counts are equal) and, for each of its
/// stamps inside the other's range ± `max_diff`, takes the nearest stamp of the other found by
/// a right-sided binary search (ties go to the earlier stamp). A stamp of the longer trajectory
/// may be used by several poses of the shorter one.
pub fn associate(reference: &[f64], estimate: &[f64], max_diff: f64, offset: f64) -> Association {
    let estimate_longer = estimate.len() > reference.len();
    let (short, long, offset) = if estimate_longer {
        (reference, estimate, offset)
    } else {
        (estimate, reference, -offset)
    };
    let (short_ids, long_ids) = matching_time_indices(short, long, max_diff, offset);
    if estimate_longer {
        Association {
            reference: short_ids,
            estimate: long_ids,
        }
    } else {
        Association {
            reference: long_ids,
            estimate: short_ids,
        }
    }
}

/// evo's `matching_time_indices` for sorted stamps.
fn matching_time_indices(
    first: &[f64],
    second: &[f64],
    max_diff: f64,
    offset: f64,
) -> (Vec<usize>, Vec<usize>) {
    // evo adds the offset to a copy of the stamps; adding it on each read rounds the same way.
    let at = |k: usize| second[k] + offset;
    let (mut ids_1, mut ids_2) = (Vec::new(), Vec::new());
    let (Some(&lo), Some(&hi)) = (second.first(), second.last()) else {
        return (ids_1, ids_2);
    };
    let (lo, hi) = (lo + offset, hi + offset);
    for (i, &s) in first.iter().enumerate() {
        if s < lo - max_diff || s > hi + max_diff {
            continue;
        }
        // numpy's searchsorted(side="right"), clamped to the last index
        let upper = second
            .partition_point(|&x| x + offset <= s)
            .min(second.len() - 1);
        let diff_ub = at(upper) - s;
        let diff_lb = if upper > 0 {
            s - at(upper - 1)
        } else {
            f64::INFINITY
        };
        let best = if diff_ub <= max_diff && diff_ub < diff_lb {
            upper
        } else if diff_lb <= max_diff && diff_lb <= diff_ub {
            upper - 1
        } else {
            continue;
        };
        ids_1.push(i);
        ids_2.push(best);
    }
    (ids_1, ids_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_within_tolerance() {
        let gt = [0.0, 1.0, 2.0, 3.0, 4.0];
        let est = [0.004, 1.02, 2.5, 3.001];
        let a = associate(&gt, &est, 0.01, 0.0);
        assert_eq!(a.estimate, vec![0, 3]);
        assert_eq!(a.reference, vec![0, 3]);
        // an offset moves the estimate onto the reference
        let shifted: Vec<f64> = est.iter().map(|s| s + 10.0).collect();
        assert_eq!(associate(&gt, &shifted, 0.01, -10.0), a);
    }

    #[test]
    fn ties_go_to_the_earlier_stamp_and_stamps_may_repeat() {
        let long = [0.0, 1.0, 2.0];
        let short = [0.5, 0.6];
        let a = associate(&long, &short, 0.5, 0.0);
        assert_eq!(a.reference, vec![0, 1]);
        assert_eq!(a.estimate, vec![0, 1]);
        let b = associate(&long, &[1.0, 1.01], 0.1, 0.0);
        assert_eq!(b.reference, vec![1, 1]);
    }

    #[test]
    fn empty_inputs_give_no_pairs() {
        assert_eq!(associate(&[], &[1.0], 0.1, 0.0), Association::default());
        assert_eq!(associate(&[1.0], &[], 0.1, 0.0), Association::default());
    }
}
