//! What a run counted, with the keys of the examples' `--json` contract (a key whose value is
//! not known is `null`).

use slam_dataset::SkippedRow;
use slam_eval::Evaluation;

/// How many of the skipped frames the human summary lists with their reasons.
const SKIPPED_SHOWN: usize = 3;

/// The figures of one run over a sequence.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// What ran (a folder, or the simulated scenario with its seed).
    pub sequence: String,
    /// Frames of the sequence: given to the tracker or skipped.
    pub frames: usize,
    /// Frames with a pose.
    pub tracked: usize,
    /// Frames lost.
    pub lost: usize,
    /// Frames skipped as bad input, never given to the tracker (see [`SkippedFrame`]).
    pub skipped_frames: usize,
    /// Why each was skipped, in frame order.
    #[serde(skip)]
    pub skipped: Vec<SkippedFrame>,
    /// IMU samples dropped as bad input (rows of the record that do not parse); `null` when
    /// the run uses no IMU.
    pub skipped_imu_samples: Option<usize>,
    /// Those rows, with their file, line and value.
    #[serde(skip)]
    pub skipped_imu: Vec<SkippedRow>,
    /// Keyframes at the end, over every map.
    pub keyframes: usize,
    /// Keyframes local mapping inserted over the run (a loaded map's not counted).
    pub keyframes_inserted: usize,
    /// Of those and a loaded map's, keyframes culled as redundant (ORB-SLAM's culling: 90 % of
    /// their points seen by 3 others). The only way a keyframe leaves the map: `keyframes` is
    /// the loaded ones plus `keyframes_inserted` minus `keyframes_culled`.
    pub keyframes_culled: usize,
    /// Map points at the end, over every map.
    pub map_points: usize,
    /// Maps in the atlas at the end (a new one starts when tracking stays lost; the lost one
    /// is kept).
    pub maps: usize,
    /// Loops closed over the run; `null` when loop closing was off.
    pub loops_closed: Option<usize>,
    /// The sequence time of each closed loop's keyframe, seconds from the first frame.
    pub loop_times_s: Vec<f64>,
    /// Maps merged into another over the run (the active map found a map set aside again);
    /// `null` when loop closing, which finds them, was off.
    pub maps_merged: Option<usize>,
    /// Frames tracked again after a lost stretch.
    pub relocalisations: usize,
    /// Of the tracked frames, those whose pose is the IMU's alone (vision lost them).
    pub imu_only_frames: usize,
    /// Times the map was thrown away and started again (never).
    pub map_resets: usize,
    /// The trajectory's accuracy.
    #[serde(flatten)]
    pub accuracy: Accuracy,
    /// How long frames and local BAs took.
    #[serde(flatten)]
    pub timing: Timing,
    /// The IMU initialisation.
    #[serde(flatten)]
    pub imu: ImuFigures,
    /// The vision outages and the GPS fallback.
    #[serde(flatten)]
    pub gps: GpsFigures,
}

/// The vision outages' figures (`null`s where nothing was measured: no frame carried by GPS,
/// no ground truth, no outage that ended).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct GpsFigures {
    /// Frames whose pose the GPS fallback gave (vision lost them).
    pub gps_frames: usize,
    /// Position RMS of those frames' body poses against the ground truth (the run's SE(3)
    /// alignment), metres.
    pub gps_outage_rms_m: Option<f64>,
    /// Largest heading error of those frames, degrees.
    pub gps_outage_heading_deg: Option<f64>,
    /// The most frames with images (the outage over) any stretch without vision took before
    /// vision tracked again.
    pub resumed_after_frames: Option<usize>,
    /// Position RMS of the keyframes georeferenced by the global GPS fusion against the
    /// truth in ENU (no alignment: both in WGS84), metres; `null` without GPS or an ENU
    /// truth.
    pub geo_rmse_m: Option<f64>,
}

/// The IMU initialisation's figures (`null`s without an IMU, an initialisation or a ground
/// truth that has them).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ImuFigures {
    /// Sequence time (from the first frame) at which the initialisation was accepted, s.
    pub imu_initialised_s: Option<f64>,
    /// Angle between the estimated and the true gravity direction, degrees.
    pub gravity_error_deg: Option<f64>,
    /// Norm of the gyroscope bias error at the initialisation, rad/s.
    pub gyro_bias_error: Option<f64>,
    /// Norm of the accelerometer bias error at the initialisation, m/s².
    pub accel_bias_error: Option<f64>,
    /// Angle between the given `T_bc`'s rotation and the hand-eye rotation that the
    /// keyframes' rotations and the gyro give, degrees (`null`: no IMU, or too little
    /// rotation to tell); the summary warns above 2°.
    pub t_bc_rotation_error_deg: Option<f64>,
    /// The camera–IMU time offset estimated by the end of the run, ms (`t_imu = t_camera +
    /// offset`; `null` when not estimated: `--estimate-time-offset`).
    pub time_offset_ms: Option<f64>,
}

/// A frame the run skipped: an image that is missing, does not decode or has the wrong sample
/// depth, or that the front end refused (the wrong size, a depth image without depth).
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedFrame {
    /// Its index in the sequence.
    pub index: usize,
    /// Its stamp, seconds.
    pub stamp: f64,
    /// Why, naming the file and the value.
    pub reason: String,
}

impl std::fmt::Display for SkippedFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "frame {} at {:.6} s: {}",
            self.index, self.stamp, self.reason
        )
    }
}

/// The trajectory's accuracy against the ground truth (`null`s without one).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Accuracy {
    /// SE(3)-aligned APE RMSE against the ground truth, metres.
    pub ate_rmse: Option<f64>,
    /// Sim(3)-aligned APE RMSE, metres.
    pub ate_sim3_rmse: Option<f64>,
    /// The Sim(3) alignment's scale minus 1.
    pub scale_error: Option<f64>,
}

impl Accuracy {
    /// The figures of the SE(3)- and the Sim(3)-aligned evaluations.
    fn new(se3: Option<Evaluation>, sim3: Option<Evaluation>) -> Self {
        Self {
            ate_rmse: se3.map(|e| e.ape.rmse),
            ate_sim3_rmse: sim3.as_ref().map(|e| e.ape.rmse),
            scale_error: sim3.map(|e| e.scale() - 1.0),
        }
    }
}

/// How long the frames and the local BAs took.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Median time per frame, milliseconds (what it covers: [`Timing::timed`]).
    pub median_frame_ms: Option<f64>,
    /// 99th percentile of the time per frame, milliseconds.
    pub p99_frame_ms: Option<f64>,
    /// Median wall-clock time of a local BA, milliseconds (null without one).
    pub local_ba_ms: Option<f64>,
    /// Median time of loop detection and verification per keyframe, milliseconds (null
    /// without loop closing).
    pub loop_detection_ms: Option<f64>,
    /// Largest time of a global BA after a loop, milliseconds (null without one).
    pub global_ba_ms: Option<f64>,
    /// What the frame time covers.
    #[serde(skip)]
    pub timed: &'static str,
}

impl Timing {
    /// The quantiles of the per-frame times `frame_ms` (sorted in place), no local BA yet.
    fn new(frame_ms: &mut [f64], timed: &'static str) -> Self {
        frame_ms.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            let last = frame_ms.len().checked_sub(1)?;
            frame_ms.get(((last as f64) * q).round() as usize).copied()
        };
        Self {
            median_frame_ms: frame_ms.get(frame_ms.len() / 2).copied(),
            p99_frame_ms: quantile(0.99),
            loop_detection_ms: None,
            global_ba_ms: None,
            local_ba_ms: None,
            timed,
        }
    }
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
        Self {
            sequence,
            frames: frame_ms.len(),
            tracked,
            lost,
            skipped_frames: 0,
            skipped: Vec::new(),
            skipped_imu_samples: None,
            skipped_imu: Vec::new(),
            keyframes,
            keyframes_inserted: 0,
            keyframes_culled: 0,
            map_points,
            maps: 1,
            loops_closed: None,
            loop_times_s: Vec::new(),
            maps_merged: None,
            relocalisations: 0,
            imu_only_frames: 0,
            map_resets: 0,
            accuracy: Accuracy::new(se3, sim3),
            timing: Timing::new(&mut frame_ms, timed),
            imu: ImuFigures::default(),
            gps: GpsFigures::default(),
        }
    }

    /// The report with the vision outages' figures.
    pub(crate) fn with_gps(mut self, gps: GpsFigures) -> Self {
        self.gps = gps;
        self
    }

    /// The report with the frames the run skipped (counted in `frames`, not timed) and, when
    /// it used the IMU, the IMU samples dropped.
    pub(crate) fn with_skipped(
        mut self,
        skipped: Vec<SkippedFrame>,
        imu: Option<Vec<SkippedRow>>,
    ) -> Self {
        self.frames += skipped.len();
        self.skipped_frames = skipped.len();
        self.skipped = skipped;
        self.skipped_imu_samples = imu.as_ref().map(Vec::len);
        self.skipped_imu = imu.unwrap_or_default();
        self
    }

    /// The report with the IMU initialisation's figures.
    pub(crate) fn with_imu(mut self, imu: ImuFigures) -> Self {
        self.imu = imu;
        self
    }

    /// The report with loop closing's figures.
    pub(crate) fn with_loops(mut self, stats: Option<&slam_vio::LoopStats>, t0: f64) -> Self {
        let loops = |s: &slam_vio::LoopStats| -> Vec<f64> {
            s.corrections
                .iter()
                .filter(|c| c.merged_into.is_none())
                .map(|c| c.stamp - t0)
                .collect()
        };
        self.loop_times_s = stats.map(loops).unwrap_or_default();
        self.loops_closed = stats.map(|_| self.loop_times_s.len());
        self.maps_merged = stats.map(|s| s.corrections.len() - self.loop_times_s.len());
        if let Some(stats) = stats {
            let mut detection = stats.detection_ms.clone();
            detection.sort_by(f64::total_cmp);
            self.timing.loop_detection_ms = detection.get(detection.len() / 2).copied();
            self.timing.global_ba_ms = stats.global_ba_ms.iter().copied().reduce(f64::max);
        }
        self
    }

    /// The report with the number of recoveries from a lost stretch.
    pub(crate) fn with_relocalisations(mut self, relocalisations: usize) -> Self {
        self.relocalisations = relocalisations;
        self
    }

    /// The report with the number of maps at the end.
    pub(crate) fn with_maps(mut self, maps: usize) -> Self {
        self.maps = maps;
        self
    }

    /// The report with the number of frames whose pose the IMU alone gave.
    pub(crate) fn with_imu_only_frames(mut self, frames: usize) -> Self {
        self.imu_only_frames = frames;
        self
    }

    /// The report with local mapping's figures.
    pub(crate) fn with_mapping(mut self, stats: &slam_vio::MappingStats) -> Self {
        let mut ba = stats.local_ba_ms.clone();
        ba.sort_by(f64::total_cmp);
        self.timing.local_ba_ms = ba.get(ba.len() / 2).copied();
        self.keyframes_inserted = stats.keyframes;
        self.keyframes_culled = stats.culled_keyframes;
        self
    }
}

impl std::fmt::Display for RunReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} frames, {} tracked, {} lost",
            self.sequence, self.frames, self.tracked, self.lost
        )?;
        if self.imu_only_frames > 0 {
            write!(f, " ({} tracked by the IMU alone)", self.imu_only_frames)?;
        }
        if self.gps.gps_frames > 0 {
            write!(f, " ({} tracked by the GPS fallback)", self.gps.gps_frames)?;
        }
        writeln!(f)?;
        let gps = &self.gps;
        if let (Some(rms), Some(heading)) = (gps.gps_outage_rms_m, gps.gps_outage_heading_deg) {
            writeln!(
                f,
                "GPS fallback: position RMS {rms:.3} m, heading error up to {heading:.2}°"
            )?;
        }
        if let Some(frames) = gps.resumed_after_frames {
            writeln!(
                f,
                "vision tracked again at most {frames} frames after the images came back"
            )?;
        }
        if let Some(rms) = gps.geo_rmse_m {
            writeln!(f, "georeferenced keyframes: position RMS {rms:.3} m in ENU")?;
        }
        list_skipped(f, "frames", &self.skipped)?;
        list_skipped(f, "IMU samples", &self.skipped_imu)?;
        write!(
            f,
            "map: {} keyframes ({} inserted, {} culled), {} points",
            self.keyframes, self.keyframes_inserted, self.keyframes_culled, self.map_points
        )?;
        if self.maps > 1 {
            // The ATE is the largest map's: the others are in worlds of their own.
            write!(f, " in {} maps (ATE over the largest)", self.maps)?;
        }
        writeln!(f)?;
        let (timing, accuracy) = (&self.timing, &self.accuracy);
        if let (Some(median), Some(p99)) = (timing.median_frame_ms, timing.p99_frame_ms) {
            writeln!(
                f,
                "frame time median {median:.2} ms, p99 {p99:.2} ms ({})",
                timing.timed
            )?;
        }
        if let Some(ba) = timing.local_ba_ms {
            writeln!(f, "local BA median {ba:.2} ms per keyframe")?;
        }
        if let Some(loops) = self.loops_closed {
            write!(f, "loops closed: {loops}")?;
            if !self.loop_times_s.is_empty() {
                let times: Vec<String> = self
                    .loop_times_s
                    .iter()
                    .map(|t| format!("{t:.2} s"))
                    .collect();
                write!(f, " (at {})", times.join(", "))?;
            }
            if let Some(merged) = self.maps_merged.filter(|m| *m > 0) {
                write!(f, ", maps merged: {merged}")?;
            }
            write!(f, ", relocalisations: {}", self.relocalisations)?;
            if let Some(ms) = timing.loop_detection_ms {
                write!(f, " (loop detection median {ms:.2} ms per keyframe")?;
                if let Some(ba) = timing.global_ba_ms {
                    write!(f, ", global BA up to {ba:.0} ms")?;
                }
                write!(f, ")")?;
            }
            writeln!(f)?;
        }
        if let Some(t) = self.imu.imu_initialised_s {
            let shown =
                |x: Option<f64>, unit: &str| x.map_or("?".into(), |x| format!("{x:.2e} {unit}"));
            writeln!(
                f,
                "IMU initialised at {t:.2} s: gravity error {}, bias errors {} (gyro), {} (accel)",
                self.imu
                    .gravity_error_deg
                    .map_or("?".into(), |g| format!("{g:.3}°")),
                shown(self.imu.gyro_bias_error, "rad/s"),
                shown(self.imu.accel_bias_error, "m/s²"),
            )?;
        }
        if let Some(error) = self.imu.t_bc_rotation_error_deg {
            let warning = slam_vio::inertial::T_BC_WARNING.to_degrees();
            if error > warning {
                writeln!(
                    f,
                    "warning: the given T_bc's rotation is {error:.2}° from the one the gyro \
                     and the keyframes give (more than {warning}°): check the camera-IMU \
                     calibration"
                )?;
            } else {
                writeln!(f, "T_bc rotation agrees with the gyro to {error:.2}°")?;
            }
        }
        if let Some(ms) = self.imu.time_offset_ms {
            writeln!(
                f,
                "camera-IMU time offset estimated: {ms:+.2} ms (t_imu = t_camera + offset)"
            )?;
        }
        match (accuracy.ate_rmse, accuracy.ate_sim3_rmse) {
            (Some(se3), Some(sim3)) => write!(
                f,
                "ATE RMSE {se3:.4} m (SE3 alignment), {sim3:.4} m (Sim3, scale error {:+.4})",
                accuracy.scale_error.unwrap_or(f64::NAN)
            ),
            _ => write!(f, "no ground truth: no ATE"),
        }
    }
}

/// The count of `skipped` items (`what`) and the first few of them, one a line; nothing
/// when there are none.
fn list_skipped(
    f: &mut std::fmt::Formatter<'_>,
    what: &str,
    skipped: &[impl std::fmt::Display],
) -> std::fmt::Result {
    if skipped.is_empty() {
        return Ok(());
    }
    writeln!(f, "skipped {} {what} (bad input):", skipped.len())?;
    for item in skipped.iter().take(SKIPPED_SHOWN) {
        writeln!(f, "  {item}")?;
    }
    if skipped.len() > SKIPPED_SHOWN {
        writeln!(f, "  and {} more", skipped.len() - SKIPPED_SHOWN)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The examples' `--json` contract: one flat object, `null` where a figure is not known.
    #[test]
    fn json_keys_stay_flat() {
        let frames = vec![3.0, 1.0, 2.0];
        let report = RunReport::new("seq".into(), frames, (3, 0), (2, 40), (None, None), "all");
        let json = serde_json::to_value(&report).unwrap();
        let mut keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        keys.sort_unstable();
        let expected = [
            "accel_bias_error",
            "ate_rmse",
            "ate_sim3_rmse",
            "frames",
            "geo_rmse_m",
            "global_ba_ms",
            "gps_frames",
            "gps_outage_heading_deg",
            "gps_outage_rms_m",
            "gravity_error_deg",
            "gyro_bias_error",
            "imu_initialised_s",
            "imu_only_frames",
            "keyframes",
            "keyframes_culled",
            "keyframes_inserted",
            "local_ba_ms",
            "loop_detection_ms",
            "loop_times_s",
            "loops_closed",
            "lost",
            "map_points",
            "map_resets",
            "maps",
            "maps_merged",
            "median_frame_ms",
            "p99_frame_ms",
            "relocalisations",
            "resumed_after_frames",
            "scale_error",
            "sequence",
            "skipped_frames",
            "skipped_imu_samples",
            "t_bc_rotation_error_deg",
            "time_offset_ms",
            "tracked",
        ];
        assert_eq!(keys, expected);
        assert!(json["ate_rmse"].is_null() && json["local_ba_ms"].is_null());
        assert_eq!(json["skipped_frames"], 0);
        assert!(json["skipped_imu_samples"].is_null());
        assert!(json["imu_initialised_s"].is_null());
        assert!(json["gps_outage_rms_m"].is_null() && json["resumed_after_frames"].is_null());
        assert!(json["geo_rmse_m"].is_null());
        assert!(json["t_bc_rotation_error_deg"].is_null() && json["time_offset_ms"].is_null());
        assert!(json["loops_closed"].is_null() && json["loop_detection_ms"].is_null());
        assert_eq!(
            (json["maps"].clone(), json["map_resets"].clone()),
            (1.into(), 0.into())
        );
        assert_eq!(json["median_frame_ms"], 2.0);
        assert_eq!(json["p99_frame_ms"], 3.0);
    }

    /// A `T_bc` rotation more than 2° from the gyro's is a warning in the summary; one that
    /// agrees is not.
    #[test]
    fn a_t_bc_rotation_off_by_more_than_two_degrees_is_warned_of() {
        let with_error = |deg: f64| {
            let report = RunReport::new(
                "seq".into(),
                vec![1.0],
                (1, 0),
                (2, 40),
                (None, None),
                "all",
            )
            .with_imu(ImuFigures {
                t_bc_rotation_error_deg: Some(deg),
                ..ImuFigures::default()
            });
            let json = serde_json::to_value(&report).unwrap();
            assert_eq!(json["t_bc_rotation_error_deg"], deg);
            report.to_string()
        };
        let off = with_error(2.6);
        assert!(off.contains("warning") && off.contains("2.60°"), "{off}");
        let fine = with_error(0.3);
        assert!(
            !fine.contains("warning") && fine.contains("0.30°"),
            "{fine}"
        );
    }

    /// Skipped frames count in `frames`, not in the timing, and the summary names the first
    /// few with their reasons.
    #[test]
    fn skipped_frames_are_counted_and_named() {
        let skipped: Vec<SkippedFrame> = (0..5)
            .map(|index| SkippedFrame {
                index,
                stamp: index as f64 * 0.05,
                reason: format!("cam0/data/{index}.png: image file not found"),
            })
            .collect();
        let imu_row = SkippedRow {
            path: "imu0/data.csv".into(),
            line: 7,
            reason: "field 2 is not finite: \"nan\"".into(),
        };
        let report = RunReport::new(
            "seq".into(),
            vec![1.0; 10],
            (10, 0),
            (2, 40),
            (None, None),
            "all",
        )
        .with_skipped(skipped, Some(vec![imu_row]));
        assert_eq!((report.frames, report.skipped_frames), (15, 5));
        assert_eq!(report.timing.median_frame_ms, Some(1.0));
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["skipped_frames"], 5);
        assert_eq!(json["skipped_imu_samples"], 1);
        let text = report.to_string();
        assert!(text.contains("skipped 5 frames"), "{text}");
        assert!(
            text.contains("frame 2 at 0.100000 s: cam0/data/2.png"),
            "{text}"
        );
        assert!(
            !text.contains("3.png") && text.contains("and 2 more"),
            "{text}"
        );
    }
}
