//! What a run counted, with the keys of the examples' `--json` contract (a key whose value is
//! not known is `null`).

use slam_eval::Evaluation;

/// The figures of one run over a sequence.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// What ran (a folder, or the simulated scenario with its seed).
    pub sequence: String,
    /// Frames given to the tracker.
    pub frames: usize,
    /// Frames with a pose.
    pub tracked: usize,
    /// Frames lost.
    pub lost: usize,
    /// Keyframes in the map at the end.
    pub keyframes: usize,
    /// Map points at the end.
    pub map_points: usize,
    /// SE(3)-aligned APE RMSE against the ground truth, metres.
    pub ate_rmse: Option<f64>,
    /// Sim(3)-aligned APE RMSE, metres.
    pub ate_sim3_rmse: Option<f64>,
    /// The Sim(3) alignment's scale minus 1.
    pub scale_error: Option<f64>,
    /// Median time per frame, milliseconds (what it covers: [`RunReport::timed`]).
    pub median_frame_ms: Option<f64>,
    /// 99th percentile of the time per frame, milliseconds.
    pub p99_frame_ms: Option<f64>,
    /// Median wall-clock time of a local BA, milliseconds (null without one).
    pub local_ba_ms: Option<f64>,
    /// What the frame time covers.
    #[serde(skip)]
    pub timed: &'static str,
}

impl RunReport {
    /// A report from the per-frame times (ms), the counts and the two evaluations.
    pub(crate) fn new(
        sequence: String,
        mut frame_ms: Vec<f64>,
        (tracked, lost): (usize, usize),
        (keyframes, map_points): (usize, usize),
        (se3, sim3): (Option<Evaluation>, Option<Evaluation>),
        timed: &'static str,
    ) -> Self {
        frame_ms.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            let last = frame_ms.len().checked_sub(1)?;
            frame_ms.get(((last as f64) * q).round() as usize).copied()
        };
        Self {
            sequence,
            frames: frame_ms.len(),
            tracked,
            lost,
            keyframes,
            map_points,
            ate_rmse: se3.map(|e| e.ape.rmse),
            ate_sim3_rmse: sim3.as_ref().map(|e| e.ape.rmse),
            scale_error: sim3.map(|e| e.scale() - 1.0),
            median_frame_ms: frame_ms.get(frame_ms.len() / 2).copied(),
            p99_frame_ms: quantile(0.99),
            local_ba_ms: None,
            timed,
        }
    }

    /// The report with local mapping's figures.
    pub(crate) fn with_mapping(mut self, stats: &slam_vio::MappingStats) -> Self {
        let mut ba = stats.local_ba_ms.clone();
        ba.sort_by(f64::total_cmp);
        self.local_ba_ms = ba.get(ba.len() / 2).copied();
        self
    }
}

impl std::fmt::Display for RunReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}: {} frames, {} tracked, {} lost",
            self.sequence, self.frames, self.tracked, self.lost
        )?;
        writeln!(
            f,
            "map: {} keyframes, {} points",
            self.keyframes, self.map_points
        )?;
        if let (Some(median), Some(p99)) = (self.median_frame_ms, self.p99_frame_ms) {
            writeln!(
                f,
                "frame time median {median:.2} ms, p99 {p99:.2} ms ({})",
                self.timed
            )?;
        }
        if let Some(ba) = self.local_ba_ms {
            writeln!(f, "local BA median {ba:.2} ms per keyframe")?;
        }
        match (self.ate_rmse, self.ate_sim3_rmse) {
            (Some(se3), Some(sim3)) => write!(
                f,
                "ATE RMSE {se3:.4} m (SE3 alignment), {sim3:.4} m (Sim3, scale error {:+.4})",
                self.scale_error.unwrap_or(f64::NAN)
            ),
            _ => write!(f, "no ground truth: no ATE"),
        }
    }
}
