//! Loop closing, ORB-SLAM2's third stage, for stereo and RGB-D maps (the scale is known, so
//! loops are SE3): each new keyframe gets its bag-of-words vectors and goes into the map's
//! keyframe database; a place it revisits is detected there (`detection`: candidates scoring
//! above its own neighbours, consistent over consecutive keyframes), verified geometrically
//! (`alignment`: BoW matches, RANSAC on the 3-D pairs, search by projection and pose
//! optimisation) and corrected (`correction`: the new side moved onto the old, the duplicated
//! points fused, the essential graph optimised). A keyframe that finds no loop in its own map
//! looks for its place in the atlas's maps set aside (`merging`, ORB-SLAM3's map merging):
//! found and verified the same way, the active map is moved into the old map's world and
//! merged into it, then corrected as a loop between the two sides.
//!
//! Each correction is followed by a global bundle adjustment. In the sequential mode
//! [`LoopClosing::process`] runs inline after local mapping has mapped the keyframe; with local
//! mapping on its own thread ([`LocalMapping::spawn`](crate::LocalMapping::spawn)) loop closing
//! gets a thread of its own, fed by a queue of mapped keyframes, which stops local mapping
//! while it corrects and runs the global BA on a fourth thread (`thread`). Tracking follows
//! the corrected map through [`Map::corrections`](crate::map::Map::corrections).

pub(crate) mod alignment;
mod correction;
pub(crate) mod detection;
mod merging;
mod thread;
mod window;

pub(crate) use thread::LoopClosingThread;

pub use correction::{LoopCorrection, optimise_essential_graph};

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use slam_optim::lie::LieGroup;

use crate::local_mapping::{LocalBaOutcome, local_ba};
use crate::map::{KeyFrameId, Map, MapId, MapStore, MapWriteGuard};
use alignment::Alignment;
use merging::MergeSearch;
use slam_orb::bow::FeatureVector;

/// Settings of loop closing (ORB-SLAM2's values by default).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LoopClosingConfig {
    /// Keyframes the map needs, and that must follow a closed loop, before the next detection
    /// (ORB-SLAM2: 10).
    pub min_keyframes_between: usize,
    /// Consecutive keyframes that must find the same place (ORB-SLAM2: 3).
    pub consistency: usize,
    /// Bag-of-words matches a candidate needs (ORB-SLAM2: 20).
    pub min_bow_matches: usize,
    /// RANSAC inliers a candidate needs (ORB-SLAM2: 20).
    pub min_ransac_inliers: usize,
    /// Inliers of the final pose, after the search by projection (ORB-SLAM2: 40).
    pub min_inliers: usize,
    /// Covisible neighbours of the candidate whose points the search projects (ORB-SLAM2's
    /// connected keyframes; 10).
    pub neighbourhood: usize,
    /// Shared points that make a covisibility edge part of the essential graph (ORB-SLAM2: 100).
    pub essential_min_weight: usize,
    /// Iterations of the global bundle adjustment after a correction, before and after its
    /// outliers go (ORB-SLAM2: 10 in all); `(0, 0)`: none.
    pub global_ba_iterations: (usize, usize),
    /// Merge the active map into a map set aside whose place it revisits (ORB-SLAM3's
    /// Atlas); visual maps only for now (an IMU-initialised map's merge is not built).
    #[cfg_attr(feature = "serde", serde(default = "merge_maps_default"))]
    pub merge_maps: bool,
}

#[cfg(feature = "serde")]
fn merge_maps_default() -> bool {
    true
}

impl LoopClosingConfig {
    /// What the geometric check of a candidate needs.
    fn thresholds(&self) -> alignment::Thresholds {
        alignment::Thresholds {
            min_bow_matches: self.min_bow_matches,
            min_ransac_inliers: self.min_ransac_inliers,
            min_inliers: self.min_inliers,
            neighbourhood: self.neighbourhood,
        }
    }
}

impl Default for LoopClosingConfig {
    fn default() -> Self {
        Self {
            min_keyframes_between: 10,
            consistency: 3,
            min_bow_matches: 20,
            min_ransac_inliers: 20,
            min_inliers: 40,
            neighbourhood: 10,
            essential_min_weight: 100,
            global_ba_iterations: (5, 10),
            merge_maps: true,
        }
    }
}

/// What loop closing has done so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoopStats {
    /// Keyframes it processed.
    pub keyframes: usize,
    /// Candidates that passed the consistency check and were verified geometrically.
    pub verified: usize,
    /// The corrections, in order: loops and merges ([`LoopCorrection::merged_into`]).
    pub corrections: Vec<LoopCorrection>,
    /// Wall-clock milliseconds of each keyframe's detection and verification.
    pub detection_ms: Vec<f64>,
    /// Wall-clock milliseconds of each global bundle adjustment merged into the map.
    pub global_ba_ms: Vec<f64>,
    /// Global bundle adjustments abandoned for a newer loop or the end of the run (the
    /// threaded mode).
    pub global_ba_aborted: usize,
}

/// The loop-closing stage of one map.
#[derive(Debug)]
pub struct LoopClosing {
    map: Arc<MapStore>,
    config: LoopClosingConfig,
    consistency: detection::Consistency,
    /// The search for the active map's places in the maps set aside.
    merges: MergeSearch,
    /// Keyframes processed since the last closed loop (or the start).
    since_loop: usize,
    stats: LoopStats,
}

impl LoopClosing {
    /// Loop closing on `map`, whose keyframe database local mapping fills
    /// ([`LocalMapping::with_vocabulary`](crate::LocalMapping::with_vocabulary)).
    pub fn new(map: Arc<MapStore>, config: LoopClosingConfig) -> Self {
        Self {
            map,
            config,
            consistency: detection::Consistency::default(),
            merges: MergeSearch::default(),
            since_loop: 0,
            stats: LoopStats::default(),
        }
    }

    /// What it has done so far.
    pub fn stats(&self) -> &LoopStats {
        &self.stats
    }

    /// Closes the loop keyframe `kf` (in the keyframe database) detects, if any, then runs
    /// the global BA; all inline (the sequential mode, or loop closing on local mapping's
    /// thread).
    pub fn process(&mut self, kf: KeyFrameId) -> Option<LoopCorrection> {
        let revisit = self.detect(kf)?;
        let corrected = revisit.correct(&mut self.map.write(), kf, &self.config)?;
        if self.config.global_ba_iterations != (0, 0) {
            let start = Instant::now();
            let never = AtomicBool::new(false);
            let outcome =
                local_ba::run_global(&self.map, self.config.global_ba_iterations, &never, None);
            self.record_global_ba(outcome, start.elapsed());
        }
        Some(self.closed(corrected))
    }

    /// Detection and verification of a loop at `kf` without correcting it: the old keyframe
    /// it closes the loop with, if any (for measurements; [`LoopClosing::process`] corrects).
    pub fn find_loop(&mut self, kf: KeyFrameId) -> Option<KeyFrameId> {
        self.detect(kf).map(|r| r.alignment.keyframe)
    }

    /// Detection and verification of a loop at `kf` (under one read guard; local mapping may
    /// go on meanwhile), else of its place in a map set aside: the alignment of `kf` with the
    /// old side, if one is found.
    fn detect(&mut self, kf: KeyFrameId) -> Option<Revisit> {
        let start = Instant::now();
        self.stats.keyframes += 1;
        self.since_loop += 1;
        let map = self.map.read();
        let database = map.database()?;
        let (bow, features) = (database.bow(kf)?, database.features(kf)?);
        let accepted = if self.since_loop <= self.config.min_keyframes_between {
            Vec::new()
        } else {
            let candidates = detection::candidates(&map, kf, bow);
            if candidates.is_empty() {
                self.consistency.clear();
            }
            self.consistency
                .update(&map, &candidates, self.config.consistency)
        };
        let alignment = accepted.iter().find_map(|&candidate| {
            self.stats.verified += 1;
            verify(&map, &map, kf, features, candidate, &self.config)
        });
        let revisit = match alignment {
            Some(alignment) => Some(Revisit {
                alignment,
                merge: None,
            }),
            None if self.config.merge_maps => {
                let found = self.merges.search(map.atlas(), kf, &self.config);
                self.stats.verified += found.verified;
                found.revisit
            }
            None => None,
        };
        self.stats
            .detection_ms
            .push(start.elapsed().as_secs_f64() * 1e3);
        revisit
    }

    /// Counts a global BA that ended as `outcome` after `took`.
    fn record_global_ba(&mut self, outcome: LocalBaOutcome, took: Duration) {
        match outcome {
            LocalBaOutcome::Done => self.stats.global_ba_ms.push(took.as_secs_f64() * 1e3),
            LocalBaOutcome::Interrupted => self.stats.global_ba_aborted += 1,
            LocalBaOutcome::Skipped => {}
        }
    }

    /// Books a closed loop: the next detection needs new keyframes and new consistency.
    fn closed(&mut self, corrected: LoopCorrection) -> LoopCorrection {
        self.consistency.clear();
        self.merges.clear();
        self.since_loop = 0;
        self.stats.corrections.push(corrected.clone());
        corrected
    }
}

/// A place a keyframe revisits, verified: in its own map (a loop) or in a map set aside (a
/// merge).
#[derive(Debug, Clone)]
pub(crate) struct Revisit {
    /// The keyframe's pose in the old side's world and its matches there.
    alignment: Alignment,
    /// The map set aside the place is in; `None` for a loop in the active map.
    merge: Option<MapId>,
}

impl Revisit {
    /// Corrects it at keyframe `kf` of the active map: a merge first moves the active map
    /// into the old map's world (where the alignment puts `kf`) and merges the two
    /// ([`Atlas::merge_active_into`](crate::map::Atlas::merge_active_into)); then the loop
    /// between the two sides is corrected, which for a merge has no pose to move and fuses the
    /// places mapped twice. `None` when the correction fails (a merge stays done).
    fn correct(
        &self,
        map: &mut MapWriteGuard<'_>,
        kf: KeyFrameId,
        config: &LoopClosingConfig,
    ) -> Option<LoopCorrection> {
        if let Some(old) = self.merge {
            let t_old_active = self
                .alignment
                .t_cw
                .inverse()
                .compose(map.keyframe(kf)?.t_cw());
            let link = (kf, self.alignment.keyframe);
            if !map.atlas_mut().merge_active_into(old, &t_old_active, link) {
                return None;
            }
        }
        let mut corrected = correction::correct(map, kf, &self.alignment, config)?;
        corrected.merged_into = self.merge;
        Some(corrected)
    }
}

/// The geometric check of `candidate` (a keyframe of `old`: the active map for a loop, a map
/// set aside for a merge) for keyframe `kf` of `current` (bag-of-words features `features`):
/// the RANSAC alignment against the candidate's points, seeded by the two ids so that it
/// repeats, refined over `kf`'s window.
fn verify(
    current: &Map,
    old: &Map,
    kf: KeyFrameId,
    features: &FeatureVector,
    candidate: KeyFrameId,
    config: &LoopClosingConfig,
) -> Option<Alignment> {
    let seed = kf.0 ^ candidate.0.rotate_left(32);
    let frame = current.keyframe(kf)?.frame();
    let aligned = alignment::align(old, frame, features, candidate, &config.thresholds(), seed)?;
    window::refine(current, old, kf, &aligned, config)
}
