//! Local mapping, ORB-SLAM2's second thread: it owns keyframe insertion and keeps the map
//! around the newest keyframe good. For each keyframe tracking requests it
//! 1. inserts it: the tracked points become its observations and its keypoints with depth make
//!    new points (`insertion`);
//! 2. culls the recent points that later frames do not find (`culling`);
//! 3. triangulates new points against its best covisible keyframes (`triangulation`);
//! 4. fuses duplicated points with its two-hop neighbourhood (`fusion`);
//! 5. refines its covisible window by local bundle adjustment (`local_ba`), and
//! 6. culls the neighbours whose points the others see (`culling`);
//! 7. with an IMU ([`LocalMapping::with_imu`]), attempts the IMU initialisation on the map's
//!    keyframes until one is accepted (`inertial::ImuInitialiser`).
//!
//! A waiting request is inserted before the keyframes before it are triangulated, steps 4–6
//! wait while more requests are queued (tracking needs the keyframes first), and a new request
//! interrupts the bundle adjustment. The steps hold the map's write lock only to change it
//! (searches and checks read it), so tracking reads the map between them. The same [`LocalMapping`] runs inline after
//! each frame ([`LocalMapping::run`], the sequential mode: the same input gives the same map)
//! or on its own thread ([`LocalMapping::spawn`]). Each mapped keyframe then goes to loop
//! closing ([`LocalMapping::with_loop_closing`]): inline in the sequential mode, queued to loop
//! closing's own thread in the threaded one, which stops local mapping while it corrects a loop
//! (`pause`).

mod culling;
pub(crate) mod fusion;
mod inertial;
mod insertion;
pub(crate) mod local_ba;
pub(crate) mod pause;
#[cfg(test)]
mod tests;
mod thread;
pub(crate) mod triangulation;

pub use local_ba::LocalBaOutcome;
pub use thread::LocalMappingThread;

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use crate::inertial::ImuInitialiser;
use crate::loop_closing::{LoopClosing, LoopClosingThread};
use crate::map::{KeyFrameId, MapPointId, MapStore, image_vectors};
use crate::tracking::{KeyFrameQueue, KeyFrameRequest, Tracker, TrackerConfig, keyframe_channel};
use pause::MappingPause;
use slam_orb::bow::Vocabulary;

/// Longest time between consecutive keyframes that keyframe culling leaves with an IMU,
/// seconds (ORB-SLAM3's 0.5 before its visual-inertial refinements).
const MAX_IMU_GAP: f64 = 0.5;

/// A tracker and local mapping on a new map, joined by a keyframe channel. Sequential mode:
/// call [`LocalMapping::run`] after each [`Tracker::track`]; threaded: [`LocalMapping::spawn`].
pub fn pipeline(tracker: TrackerConfig, mapping: LocalMappingConfig) -> (Tracker, LocalMapping) {
    let map = Arc::new(MapStore::new());
    let (sink, queue) = keyframe_channel();
    let local_mapping = LocalMapping::new(Arc::clone(&map), queue, &tracker, mapping);
    (Tracker::new(tracker, map, sink), local_mapping)
}

/// How many times the neighbours a monocular keyframe triangulates against and fuses with
/// (ORB-SLAM2's 20 against 10): its points all come from triangulation, none from depth.
pub const MONOCULAR_NEIGHBOURS: usize = 2;

/// Settings of local mapping (ORB-SLAM2's values by default).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LocalMappingConfig {
    /// Best covisible keyframes a new keyframe triangulates against (ORB-SLAM2: 10 for
    /// stereo / RGB-D; a monocular keyframe takes [`MONOCULAR_NEIGHBOURS`] times as many, 20).
    pub triangulation_neighbours: usize,
    /// First-hop neighbours searched for duplicates (ORB-SLAM2: 10; monocular: times
    /// [`MONOCULAR_NEIGHBOURS`]), each with this many of its own (`fusion_second_hop`, 5).
    pub fusion_neighbours: usize,
    /// See `fusion_neighbours`.
    pub fusion_second_hop: usize,
    /// Whether to run local bundle adjustment.
    pub local_ba: bool,
    /// Iterations of local BA before the outliers are removed (ORB-SLAM2: 5) and after (10).
    pub ba_iterations: (usize, usize),
    /// Whether to cull redundant keyframes.
    pub keyframe_culling: bool,
    /// Whether local BA, once the IMU is initialised, also refines the newest keyframes'
    /// velocities and biases with the IMU between them (ORB-SLAM3's `LocalInertialBA`). Off:
    /// measured on the simulated indoor-easy seeds 0, 3, 7 (sequential, stereo-inertial), it
    /// gives 5.3 / 7.2 / 9.3 mm against 4.0 / 6.4 / 5.9 mm without (3.7 / 5.4 / 8.7 mm visual
    /// only). The gravity direction stays at the
    /// initialisation's (0.11–0.12° off there), 0.02 m/s² that the IMU factors over 0.25 s
    /// cannot explain (4σ of their position noise): it needs the refinements that estimate
    /// gravity with the poses (ORB-SLAM3's full inertial BA), not built yet.
    pub inertial_ba: bool,
    /// A keyframe goes when more than this fraction of its points are seen by at least three
    /// other keyframes at the same or a finer scale (ORB-SLAM2: 0.9).
    pub redundancy: f64,
}

impl Default for LocalMappingConfig {
    fn default() -> Self {
        Self {
            triangulation_neighbours: 10,
            fusion_neighbours: 10,
            fusion_second_hop: 5,
            local_ba: true,
            ba_iterations: (5, 10),
            keyframe_culling: true,
            inertial_ba: false,
            redundancy: 0.9,
        }
    }
}

/// What local mapping has done so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MappingStats {
    /// Keyframes inserted (a monocular start's two included).
    pub keyframes: usize,
    /// Points made from depth at insertion.
    pub points_from_depth: usize,
    /// Points triangulated between keyframes.
    pub triangulated: usize,
    /// Recent points culled.
    pub culled_points: usize,
    /// Points fused into another.
    pub fused: usize,
    /// Keyframes culled.
    pub culled_keyframes: usize,
    /// Wall-clock milliseconds of each local BA.
    pub local_ba_ms: Vec<f64>,
    /// Local BAs that a keyframe request interrupted.
    pub interrupted: usize,
    /// IMU initialisation attempts.
    pub imu_attempts: usize,
    /// IMU samples dropped as repeated, out of order or not finite.
    pub dropped_imu_samples: usize,
}

/// The local-mapping stage: takes tracking's keyframe requests from its queue and maps them.
#[derive(Debug)]
pub struct LocalMapping {
    map: Arc<MapStore>,
    requests: KeyFrameQueue,
    config: LocalMappingConfig,
    /// Points closer than this many baselines are "close" (`TrackerConfig::close_depth_baselines`).
    close_depth_baselines: f64,
    /// `TrackerConfig::far_points`.
    far_points: bool,
    /// Points made by the last keyframes, on probation until culling accepts them.
    recent: Vec<MapPointId>,
    /// The IMU initialisation, for a rig with an IMU.
    imu: Option<ImuInitialiser>,
    /// The vocabulary whose vectors of each keyframe go into the map's keyframe database.
    vocabulary: Option<Arc<Vocabulary>>,
    /// Loop closing, which takes each keyframe once it is mapped.
    loop_closing: Option<LoopCloser>,
    /// With local mapping on its own thread: where loop closing stops it.
    pause: Option<Arc<MappingPause>>,
    stats: MappingStats,
}

/// Loop closing inline after each mapped keyframe, or on its own thread.
#[derive(Debug)]
enum LoopCloser {
    Inline(LoopClosing),
    Threaded(LoopClosingThread),
}

impl LocalMapping {
    /// Local mapping of `map` for the requests from `requests`, making points from depth as
    /// `tracker` says.
    pub fn new(
        map: Arc<MapStore>,
        requests: KeyFrameQueue,
        tracker: &TrackerConfig,
        config: LocalMappingConfig,
    ) -> Self {
        Self {
            map,
            requests,
            config,
            close_depth_baselines: tracker.close_depth_baselines,
            far_points: tracker.far_points,
            recent: Vec::new(),
            imu: None,
            vocabulary: None,
            loop_closing: None,
            pause: None,
            stats: MappingStats::default(),
        }
    }

    /// The same, initialising the IMU of the rig from the samples the keyframe requests carry:
    /// after each mapped keyframe (when no request waits) until an attempt is accepted.
    pub fn with_imu(mut self, initialiser: ImuInitialiser) -> Self {
        self.imu = Some(initialiser);
        self
    }

    /// The same, adding each keyframe's bag-of-words vectors to the map's keyframe database
    /// (for loop closing and relocalisation).
    pub fn with_vocabulary(mut self, vocabulary: Arc<Vocabulary>) -> Self {
        self.vocabulary = Some(vocabulary);
        self
    }

    /// The same, handing each mapped keyframe to `loop_closing` (on the same map; it needs
    /// [`LocalMapping::with_vocabulary`] for the keyframe database).
    pub fn with_loop_closing(mut self, loop_closing: LoopClosing) -> Self {
        self.loop_closing = Some(LoopCloser::Inline(loop_closing));
        self
    }

    /// Loop closing, if it runs inline (on its own thread it comes back when
    /// [`LocalMappingThread::finish`] has joined it).
    pub fn loop_closing(&self) -> Option<&LoopClosing> {
        match &self.loop_closing {
            Some(LoopCloser::Inline(loop_closing)) => Some(loop_closing),
            _ => None,
        }
    }

    /// The map.
    pub fn map(&self) -> &Arc<MapStore> {
        &self.map
    }

    /// What it has done so far.
    pub fn stats(&self) -> &MappingStats {
        &self.stats
    }

    /// Maps every waiting request (not accepting new ones meanwhile); the keyframes inserted.
    pub fn run(&mut self) -> Vec<KeyFrameId> {
        self.requests.set_accepting(false);
        let inserted = self.map_requests(None);
        self.requests.set_accepting(true);
        inserted
    }

    /// Maps `request` and every request waiting behind it; the keyframes inserted (none for a
    /// frame without a pose).
    pub fn process(&mut self, request: &KeyFrameRequest) -> Vec<KeyFrameId> {
        self.map_requests(Some(request))
    }

    /// Maps `first` and every request waiting, in order; the keyframes inserted. A request is
    /// inserted (steps 1–2) as soon as it is seen, before the triangulation of the keyframes
    /// before it (step 3): tracking needs a keyframe's points from depth for the next frames,
    /// and triangulation can wait (ORB-SLAM2 checks for new keyframes between its steps too).
    /// Steps 4–6 follow for the last keyframe when no request is left. One request at a time
    /// (the sequential mode) goes through the six steps in order.
    fn map_requests(&mut self, first: Option<&KeyFrameRequest>) -> Vec<KeyFrameId> {
        let mut inserted = Vec::new();
        let mut untriangulated = VecDeque::new();
        if let Some(kf) = first.and_then(|r| self.insert(r)) {
            inserted.push(kf);
            untriangulated.push_back(kf);
        }
        loop {
            if let Some(pause) = &self.pause {
                pause.stop_point();
            }
            crate::stress::delay(crate::stress::Point::LocalMapping);
            while let Some(request) = self.requests.pop() {
                if let Some(kf) = self.insert(&request) {
                    inserted.push(kf);
                    untriangulated.push_back(kf);
                }
            }
            let Some(kf) = untriangulated.pop_front() else {
                break;
            };
            let new = triangulation::triangulate(&self.map, kf, &self.config);
            self.stats.triangulated += new.len();
            self.recent.extend(new);
            if untriangulated.is_empty() && self.requests.is_empty() {
                self.stats.fused += fusion::fuse_neighbours(&self.map, kf, &self.config);
            }
            if untriangulated.is_empty() && self.requests.is_empty() {
                self.refine(kf);
                self.initialise_imu();
            }
            match self.loop_closing.as_mut() {
                Some(LoopCloser::Inline(loop_closing)) => {
                    loop_closing.process(kf);
                }
                Some(LoopCloser::Threaded(thread)) => thread.send(kf),
                None => {}
            }
        }
        inserted
    }

    /// An IMU initialisation attempt on the map's keyframes, until one is accepted (the map
    /// keeps it); afterwards the IMU record is cut to what the chain of local BA reaches.
    fn initialise_imu(&mut self) {
        let Some(imu) = self.imu.as_mut() else { return };
        if self.map.read().imu_initialisation().is_some() {
            // The read guard must be gone before the write.
            let refined = imu.refine_time_offset(&self.map.read());
            if let Some(estimate) = refined {
                self.map.write().set_time_offset(estimate);
            }
            let map = self.map.read();
            let keep = [
                inertial::chain_start(&map),
                imu.time_offset_window_start(&map),
            ];
            if let Some(t) = keep.into_iter().flatten().reduce(f64::min) {
                imu.forget_before(t);
            }
            return;
        }
        let accepted = imu.attempt(&self.map.read());
        self.stats.imu_attempts = imu.attempts();
        if let Some(initialisation) = accepted {
            let mut map = self.map.write();
            inertial::set_initial_states(&mut map, &initialisation);
            map.set_imu_initialisation(initialisation);
        }
    }

    /// Steps 1–2: inserts the request's keyframe and culls the recent points; the keyframe,
    /// `None` when the frame has no pose.
    fn insert(&mut self, request: &KeyFrameRequest) -> Option<KeyFrameId> {
        let settings = insertion::Settings {
            close_depth_baselines: self.close_depth_baselines,
            far_points: self.far_points,
        };
        if let Some(imu) = self.imu.as_mut() {
            self.stats.dropped_imu_samples += imu.extend(&request.imu);
        }
        let inserted = insertion::insert(&mut self.map.write(), request, &settings)?;
        let (kf, made) = (inserted.keyframe, inserted.made);
        // A monocular start inserts its reference keyframe too.
        self.stats.keyframes += 1 + usize::from(inserted.monocular_reference.is_some());
        if let Some(vocabulary) = &self.vocabulary {
            let reference = inserted
                .monocular_reference
                .zip(request.monocular_start.as_ref().map(|s| &s.reference));
            let frames = reference.into_iter().chain([(kf, &request.frame)]);
            for (id, frame) in frames {
                let (bow, features) = image_vectors(vocabulary, &frame.descriptors);
                let scoring = vocabulary.scoring();
                self.map.write().add_to_database(id, bow, features, scoring);
            }
        }
        if let Some(imu) = self.imu.as_ref() {
            inertial::predict_state(&mut self.map.write(), imu, kf);
        }
        self.stats.points_from_depth += made.len();
        self.recent.extend(made);
        let culled = culling::cull_recent_points(&mut self.map.write(), kf, &mut self.recent);
        self.stats.culled_points += culled;
        Some(kf)
    }

    /// Local BA around `kf` and keyframe culling, unless a request interrupts.
    fn refine(&mut self, kf: KeyFrameId) {
        let interrupt = self.requests.interrupt();
        interrupt.store(false, Ordering::Release);
        if self.config.local_ba && self.map.read().keyframe_count() > 2 {
            let start = Instant::now();
            let imu = self.imu.as_ref().filter(|_| self.config.inertial_ba);
            let outcome = local_ba::run(&self.map, kf, &self.config, interrupt, imu);
            if outcome == LocalBaOutcome::Interrupted {
                self.stats.interrupted += 1;
            }
            if outcome != LocalBaOutcome::Skipped {
                self.stats
                    .local_ba_ms
                    .push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
        if self.config.keyframe_culling && !interrupt.load(Ordering::Acquire) {
            let close = self.close_depth_baselines;
            let gap = self.imu.as_ref().map(|_| MAX_IMU_GAP);
            let culled = culling::cull_keyframes(&self.map, kf, close, gap, &self.config);
            self.stats.culled_keyframes += culled;
        }
    }
}
