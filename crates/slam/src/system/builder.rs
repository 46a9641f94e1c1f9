//! How a [`System`] is put together: the rig and mode, the pipeline's settings (slam-vio's and
//! slam-orb's own types), where local mapping runs, the callbacks.

use std::sync::Arc;

use nalgebra::Vector3;
use slam_orb::OrbConfig;
use slam_orb::bow::Vocabulary;
use slam_preint::PreintegrationParams;
use slam_vio::{
    Atlas, KeyFrameId, LocalMapping, LocalMappingConfig, LoopClosing, LoopClosingConfig, Map,
    MapStore, Tracker, TrackerConfig,
};

use super::events::{
    Event, FramePose, ImuInitialised, KeyFramePose, Listeners, LoopClosed, MapsMerged, StateChange,
};
use super::gps::{GpsInput, GpsSettings};
use super::input::{ImuInput, Stamps};
use super::mapping::{Execution, Mapping};
use super::watch::MapWatch;
use super::{FrontEnd, System};
use crate::config::{Cameras, Rig};
use crate::error::{Error, Result};
use crate::mode::Mode;

/// Builds a [`System`]: [`System::builder`], the settings that differ from the defaults,
/// the callbacks, [`SystemBuilder::build`].
#[derive(Debug)]
pub struct SystemBuilder {
    rig: Rig,
    mode: Mode,
    execution: Execution,
    orb: OrbConfig,
    tracker: TrackerConfig,
    mapping: LocalMappingConfig,
    loop_closing: Option<LoopClosingConfig>,
    vocabulary: Option<Arc<Vocabulary>>,
    atlas: Option<Atlas>,
    estimate_time_offset: bool,
    gravity: Vector3<f64>,
    gps: Option<GpsSettings>,
    listeners: Listeners,
}

impl System {
    /// A builder of a system for `rig` used as `mode` says, with the default settings: local
    /// mapping on its own thread, no loop closing, the built-in vocabulary, an empty map.
    pub fn builder(rig: Rig, mode: Mode) -> SystemBuilder {
        SystemBuilder {
            rig,
            mode,
            execution: Execution::default(),
            orb: OrbConfig::default(),
            tracker: TrackerConfig::default(),
            mapping: LocalMappingConfig::default(),
            loop_closing: None,
            vocabulary: None,
            atlas: None,
            estimate_time_offset: false,
            gravity: PreintegrationParams::GRAVITY,
            gps: None,
            listeners: Listeners::default(),
        }
    }
}

impl SystemBuilder {
    /// Where local mapping and loop closing run.
    pub fn execution(mut self, execution: Execution) -> Self {
        self.execution = execution;
        self
    }

    /// ORB extraction.
    pub fn orb(mut self, orb: OrbConfig) -> Self {
        self.orb = orb;
        self
    }

    /// Tracking (with [`TrackerConfig::localization_only`], the map is never changed).
    pub fn tracker(mut self, tracker: TrackerConfig) -> Self {
        self.tracker = tracker;
        self
    }

    /// Local mapping.
    pub fn mapping(mut self, mapping: LocalMappingConfig) -> Self {
        self.mapping = mapping;
        self
    }

    /// Loop closing with these settings (`None`: no loop closing).
    pub fn loop_closing(mut self, loop_closing: impl Into<Option<LoopClosingConfig>>) -> Self {
        self.loop_closing = loop_closing.into();
        self
    }

    /// The vocabulary of the keyframe database (loop closing, relocalisation); `None`: the
    /// built-in one ([`crate::load_vocabulary`]).
    pub fn vocabulary(mut self, vocabulary: impl Into<Option<Arc<Vocabulary>>>) -> Self {
        self.vocabulary = vocabulary.into();
        self
    }

    /// Starts from `map` (one [`Map::load`] read, made with the same vocabulary): the first
    /// frame is placed in it by relocalisation; `None`: an empty map.
    pub fn map(mut self, map: impl Into<Option<Map>>) -> Self {
        self.atlas = map.into().map(Atlas::from);
        self
    }

    /// Starts from `atlas` (one [`Atlas::load`] read, made with the same vocabulary): the
    /// first frame is placed in its active map by relocalisation, its other maps kept for
    /// merging; `None`: an empty map.
    pub fn atlas(mut self, atlas: impl Into<Option<Atlas>>) -> Self {
        self.atlas = atlas.into();
        self
    }

    /// Estimates the camera–IMU time offset online (an inertial mode only): a frame then takes
    /// the IMU samples up to the largest offset after its stamp, and the trajectory's stamps
    /// are on the IMU's clock.
    pub fn estimate_time_offset(mut self, estimate: bool) -> Self {
        self.estimate_time_offset = estimate;
        self
    }

    /// Gravity in the world the IMU samples are recorded in (default: 9.81 m/s² down the z
    /// axis, [`PreintegrationParams::GRAVITY`]).
    pub fn gravity(mut self, gravity: Vector3<f64>) -> Self {
        self.gravity = gravity;
        self
    }

    /// Uses GPS fixes ([`System::push_gps`]) with these settings (an inertial mode only: the
    /// fallback propagates with the IMU); `None`: no GPS.
    pub fn gps(mut self, gps: impl Into<Option<GpsSettings>>) -> Self {
        self.gps = gps.into();
        self
    }

    /// Calls `callback` with every event, on the caller's thread.
    pub fn on_event(mut self, callback: impl FnMut(&Event) + Send + 'static) -> Self {
        self.listeners.add(Box::new(callback));
        self
    }

    /// Calls `callback` with the pose of every frame ([`Event::Pose`]).
    pub fn on_pose(self, mut callback: impl FnMut(&FramePose) + Send + 'static) -> Self {
        self.on_event(move |event| {
            if let Event::Pose(pose) = event {
                callback(pose);
            }
        })
    }

    /// Calls `callback` with every keyframe inserted ([`Event::KeyFrameInserted`]).
    pub fn on_keyframe(self, mut callback: impl FnMut(&KeyFramePose) + Send + 'static) -> Self {
        self.on_event(move |event| {
            if let Event::KeyFrameInserted(keyframe) = event {
                callback(keyframe);
            }
        })
    }

    /// Calls `callback` with every loop closed ([`Event::LoopClosed`]).
    pub fn on_loop(self, mut callback: impl FnMut(&LoopClosed) + Send + 'static) -> Self {
        self.on_event(move |event| {
            if let Event::LoopClosed(closed) = event {
                callback(closed);
            }
        })
    }

    /// Calls `callback` with every merge of two maps ([`Event::MapsMerged`]).
    pub fn on_maps_merged(self, mut callback: impl FnMut(&MapsMerged) + Send + 'static) -> Self {
        self.on_event(move |event| {
            if let Event::MapsMerged(merged) = event {
                callback(merged);
            }
        })
    }

    /// Calls `callback` when the IMU is initialised ([`Event::ImuInitialised`]).
    pub fn on_imu_initialised(
        self,
        mut callback: impl FnMut(&ImuInitialised) + Send + 'static,
    ) -> Self {
        self.on_event(move |event| {
            if let Event::ImuInitialised(init) = event {
                callback(init);
            }
        })
    }

    /// Calls `callback` with every change of the tracking state ([`Event::StateChanged`]).
    pub fn on_state(self, mut callback: impl FnMut(&StateChange) + Send + 'static) -> Self {
        self.on_event(move |event| {
            if let Event::StateChanged(change) = event {
                callback(change);
            }
        })
    }

    /// The system, its threads started. An error names what the rig cannot give the mode
    /// asked (or what the pipeline does not have yet), or the part of the rig that failed.
    pub fn build(self) -> Result<System> {
        let Self {
            rig,
            mode,
            execution,
            orb,
            mut tracker,
            mapping,
            loop_closing,
            vocabulary,
            atlas,
            estimate_time_offset,
            gravity,
            gps,
            listeners,
        } = self;
        let rgbd = matches!(rig.cameras, Cameras::Rgbd { .. });
        mode.check("the rig", rgbd, rig.imu.is_some())?;
        if estimate_time_offset && !mode.inertial() {
            return Err(Error::Rig(format!(
                "the time offset is the camera's to the IMU: mode {mode:?} has none"
            )));
        }
        let gps = match (gps, &rig.imu) {
            (Some(gps), Some(imu)) if mode.inertial() => Some((gps, imu.noise)),
            (Some(_), _) => {
                return Err(Error::Rig(format!(
                    "the GPS fallback propagates with the IMU: mode {mode:?} has none"
                )));
            }
            (None, _) => None,
        };
        if mode.inertial() {
            tracker
                .imu_keyframe_interval
                .get_or_insert(crate::imu::KEYFRAME_INTERVAL);
        }
        let (front_end, t_bc) = match rig.cameras {
            _ if mode == Mode::Mono => {
                let (front_end, t_bc) = rig.mono_front_end(&orb)?;
                (FrontEnd::Mono(Box::new(front_end)), t_bc)
            }
            Cameras::Rgbd { camera, .. } => (
                FrontEnd::Rgbd(Box::new(rig.rgbd_front_end(&orb)?)),
                camera.t_bc,
            ),
            _ => {
                let setup = rig.stereo_front_end(&orb)?;
                (FrontEnd::Stereo(Box::new(setup.front_end)), setup.t_bc)
            }
        };
        let vocabulary = match vocabulary {
            Some(v) => v,
            None => crate::load_vocabulary(None)?,
        };
        let atlas = atlas.unwrap_or_default();
        // The frames of this run that became keyframes take the keyframes' final poses; those
        // of a loaded atlas came from another run.
        let latest = atlas
            .maps()
            .filter_map(Map::latest_keyframe)
            .map(|k| k.id().0)
            .max();
        let first_keyframe = KeyFrameId(latest.map_or(0, |id| id + 1));
        let store = Arc::new(MapStore::from(atlas));
        let watch = MapWatch::new(store.read().atlas());
        let (sink, queue) = slam_vio::tracking::keyframe_channel();
        let mut local_mapping = LocalMapping::new(Arc::clone(&store), queue, &tracker, mapping);
        let mut tracker = Tracker::new(tracker, store, sink);
        let imu = if mode.inertial() {
            let mut initialiser = crate::imu::initialiser(&rig, &t_bc, gravity)?;
            tracker = tracker.with_imu(*initialiser.params(), *initialiser.t_bc());
            if estimate_time_offset {
                initialiser = initialiser.with_time_offset_estimation();
            }
            local_mapping = local_mapping.with_imu(initialiser);
            // With the offset estimated, a frame's IMU interval may end after its stamp.
            Some(ImuInput::new(if estimate_time_offset {
                slam_vio::inertial::MAX_TIME_OFFSET
            } else {
                0.0
            }))
        } else {
            None
        };
        tracker = tracker.with_vocabulary(Arc::clone(&vocabulary));
        local_mapping = local_mapping.with_vocabulary(vocabulary);
        // Loop closing corrects by SE3: a monocular map's scale drift needs Sim3, not built
        // yet.
        if let Some(config) = loop_closing.filter(|_| mode != Mode::Mono) {
            let map = Arc::clone(local_mapping.map());
            local_mapping = local_mapping.with_loop_closing(LoopClosing::new(map, config));
        }
        let state = tracker.state();
        Ok(System {
            mode,
            front_end,
            t_bc,
            mapping: Mapping::start(local_mapping, execution)?,
            tracker,
            imu,
            gps: gps.map(|(settings, noise)| GpsInput::new(settings, t_bc, noise, gravity.norm())),
            frame_stamps: Stamps::new("frame"),
            frame_count: 0,
            frames: Vec::new(),
            state,
            watch,
            listeners,
            first_keyframe,
        })
    }
}
