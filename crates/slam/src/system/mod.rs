//! The SLAM system: one object a program feeds frames and IMU samples as they come and that
//! tells it what happened (callbacks, event streams), what the map holds and where the camera
//! has been. It composes slam-vio's stages: the front end of the rig, tracking on the
//! caller's thread, local mapping and loop closing inline or on their own threads.

mod builder;
mod events;
mod fusion;
mod gps;
mod input;
mod mapping;
mod trajectory;
mod watch;

use std::sync::Arc;
use std::sync::mpsc::Receiver;

use image::GrayImage;
use slam_dataset::Trajectory;
use slam_gnss::GnssFix;
use slam_optim::lie::{LieGroup, Se3};
use slam_preint::ImuSample;
use slam_vio::{
    Frame, KeyFrameId, LoopStats, MapId, MapStore, MappingStats, MonocularFrontEnd, RgbdFrontEnd,
    StereoFrontEnd, Tracker, TrackingResult, TrackingState,
};

pub use builder::SystemBuilder;
pub use events::{
    Event, FramePose, ImuInitialised, KeyFramePose, LoopClosed, MapsMerged, StateChange,
};
pub use fusion::{GeoKeyFrame, Georeferenced};
pub use gps::GpsSettings;
pub use mapping::Execution;
pub(crate) use trajectory::largest_map_frames;

use events::Listeners;
use gps::GpsInput;
use input::{ImuInput, Stamps};
use mapping::Mapping;
use trajectory::TrackedFrame;
use watch::MapWatch;

use crate::error::{Error, Result};
use crate::mode::Mode;

/// The SLAM system (see the crate's documentation for a program that uses it).
///
/// Built by [`System::builder`]. Frames go in with [`System::track_stereo`] or
/// [`System::track_rgbd`], IMU samples with [`System::push_imu`], GPS fixes with
/// [`System::push_gps`] (a system built with [`SystemBuilder::gps`]), each stream in strictly
/// increasing time (a stamp out of order or repeated is refused with
/// [`Error::OutOfOrder`] and changes nothing). Each frame taken gives one [`Event::Pose`],
/// then the events of what local mapping and loop closing did since the frame before
/// (keyframes, loops, the IMU initialisation), all on the caller's thread.
/// [`System::finish`] waits for local mapping and loop closing and returns the final
/// trajectory and the map; dropping the system instead stops and joins their threads,
/// abandoning their work.
#[derive(Debug)]
pub struct System {
    mode: Mode,
    front_end: FrontEnd,
    /// The tracked camera (the rectified left or the colour camera) in the body frame.
    t_bc: Se3,
    mapping: Mapping,
    tracker: Tracker,
    imu: Option<ImuInput>,
    /// The GPS fixes and the fallback, when built with GPS.
    gps: Option<GpsInput>,
    frame_stamps: Stamps,
    /// The frames taken so far.
    frame_count: u64,
    /// The frames with a pose.
    frames: Vec<TrackedFrame>,
    state: TrackingState,
    watch: MapWatch,
    listeners: Listeners,
    /// The first keyframe of this system's own (those before came with a loaded map).
    first_keyframe: KeyFrameId,
}

/// What makes a frame of the images.
#[derive(Debug)]
enum FrontEnd {
    Stereo(Box<StereoFrontEnd>),
    Rgbd(Box<RgbdFrontEnd>),
    Mono(Box<MonocularFrontEnd>),
}

/// A depth image registered to the colour image: metres, 0 where unknown, row major.
#[derive(Debug, Clone, Copy)]
pub struct Depth<'a> {
    /// The depths.
    pub metres: &'a [f32],
    /// Seconds from the colour image's stamp to the depth image's (TUM RGB-D's Kinect takes
    /// them apart; tracking moves the depths to the colour instant).
    pub lag: f64,
}

impl<'a> From<&'a [f32]> for Depth<'a> {
    /// Depths taken with the colour image.
    fn from(metres: &'a [f32]) -> Self {
        Self { metres, lag: 0.0 }
    }
}

/// What [`System::finish`] returns.
#[derive(Debug)]
pub struct Finished {
    /// The camera trajectory `T_wc` (the rectified left or the colour camera; world = the
    /// first camera frame), each frame on its keyframe's pose after the last BA
    /// ([`System::trajectory`]).
    pub trajectory: Trajectory,
    /// The map of the atlas each pose of `trajectory` is in (each map has its own world).
    pub trajectory_maps: Vec<MapId>,
    /// The map (the atlas: the active map and those set aside).
    pub map: Arc<MapStore>,
    /// What local mapping did.
    pub mapping: MappingStats,
    /// What loop closing did, when it ran.
    pub loops: Option<LoopStats>,
    /// The first keyframe of the system's own (those before came with the map it started
    /// from).
    pub first_keyframe: KeyFrameId,
    /// The keyframes' body poses in ENU from the global GPS fusion, when the system was given
    /// GPS and enough fixes came while vision tracked ([`Georeferenced`]).
    pub georeferenced: Option<Georeferenced>,
}

impl System {
    /// Tracks a stereo pair taken at `t` (seconds; the raw images of the rig's cameras, or the
    /// rectified ones of a rectified rig). An error for a stamp not after the last frame's, an
    /// image of the wrong size, or an RGB-D system; the frame is then not taken.
    pub fn track_stereo(
        &mut self,
        t: f64,
        left: &GrayImage,
        right: &GrayImage,
    ) -> Result<TrackingResult> {
        self.frame_stamps.check(t)?;
        let FrontEnd::Stereo(front_end) = &self.front_end else {
            return Err(self.wrong_images("a stereo pair"));
        };
        let frame = front_end.frame(self.frame_count, t, left, right)?;
        self.track(frame)
    }

    /// Tracks a gray image and its registered depth taken at `t` (seconds; `depth`: a
    /// `&[f32]` or a [`Depth`] with its lag). An error for a stamp not after the last
    /// frame's, images of the wrong size, a depth image without depth, or a stereo system;
    /// the frame is then not taken.
    pub fn track_rgbd<'a>(
        &mut self,
        t: f64,
        image: &GrayImage,
        depth: impl Into<Depth<'a>>,
    ) -> Result<TrackingResult> {
        self.frame_stamps.check(t)?;
        let FrontEnd::Rgbd(front_end) = &self.front_end else {
            return Err(self.wrong_images("an RGB-D image"));
        };
        let depth = depth.into();
        let mut frame = front_end.frame(self.frame_count, t, image, depth.metres)?;
        frame.depth_lag = depth.lag;
        self.track(frame)
    }

    /// Tracks one camera's image taken at `t` (seconds; the raw image of the rig's first
    /// camera). An error for a stamp not after the last frame's, an image of the wrong size,
    /// or a system of another mode; the frame is then not taken.
    pub fn track_mono(&mut self, t: f64, image: &GrayImage) -> Result<TrackingResult> {
        self.frame_stamps.check(t)?;
        let FrontEnd::Mono(front_end) = &self.front_end else {
            return Err(self.wrong_images("one camera's image"));
        };
        let frame = front_end.frame(self.frame_count, t, image)?;
        self.track(frame)
    }

    /// Takes an IMU sample (its stamp on the frames' clock): held until the first frame
    /// after it. An error for a stamp not after the last sample's, a value that is not
    /// finite, or a mode without the IMU.
    pub fn push_imu(&mut self, sample: ImuSample) -> Result<()> {
        match self.imu.as_mut() {
            Some(imu) => imu.push(sample),
            None => Err(Error::Input(format!(
                "an IMU sample given to a system of mode {}",
                self.mode.name()
            ))),
        }
    }

    /// Takes a GPS fix (its stamp `fix.t` on the frames' clock): held until the first frame
    /// after it, then paired with the tracked pose to align the map with ENU while vision
    /// tracks, or used by the GPS/IMU filter that carries the frames vision loses. An error
    /// for a stamp not after the last fix's ([`Error::OutOfOrder`]), a position that is not
    /// finite, or a system built without GPS; the fix is then not taken.
    pub fn push_gps(&mut self, fix: GnssFix) -> Result<()> {
        match self.gps.as_mut() {
            Some(gps) => gps.push(fix),
            None => Err(Error::Input(format!(
                "a GPS fix at {} s given to a system built without GPS",
                fix.t
            ))),
        }
    }

    /// A new event stream: every event from now on, until [`System::finish`] or the drop
    /// closes it.
    pub fn subscribe(&mut self) -> Receiver<Event> {
        self.listeners.stream()
    }

    /// The sensors it uses.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The tracking state after the last frame.
    pub fn state(&self) -> TrackingState {
        self.state
    }

    /// The tracked camera (the rectified left or the colour camera) in the body frame,
    /// `T_bc`: what the trajectory is of.
    pub fn t_bc(&self) -> Se3 {
        self.t_bc
    }

    /// The frames taken so far.
    pub fn frame_count(&self) -> u64 {
        self.frame_count
    }

    /// The map, shared with local mapping and loop closing (read it under
    /// [`MapStore::read`]: keyframes, points, covisibility).
    pub fn map(&self) -> &Arc<MapStore> {
        self.tracker.map()
    }

    /// The keyframes in the atlas's maps now.
    pub fn keyframe_count(&self) -> usize {
        self.map().read().atlas().keyframe_count()
    }

    /// The map points in the atlas's maps now.
    pub fn point_count(&self) -> usize {
        self.map().read().atlas().point_count()
    }

    /// The keyframes in the map and their poses now, by id.
    pub fn keyframe_poses(&self) -> Vec<KeyFramePose> {
        self.map()
            .read()
            .keyframes()
            .map(|k| KeyFramePose {
                id: k.id(),
                frame: k.frame_id(),
                t: k.stamp(),
                t_wc: k.t_cw().inverse(),
            })
            .collect()
    }

    /// The camera trajectory `T_wc` of the frames so far on the map as it is now: a frame
    /// that became a keyframe on the keyframe's pose, any other on its reference keyframe's
    /// (so local BA's and loop closing's corrections reach every frame); each in the world of
    /// the atlas's map it was tracked in.
    pub fn trajectory(&self) -> Result<Trajectory> {
        let map = self.map().read();
        trajectory::trajectory(map.atlas(), &self.frames, self.first_keyframe).map(|(t, _)| t)
    }

    /// Waits for local mapping and loop closing to finish what they were given (the global BA
    /// after a loop too), emits what they did since the last frame, closes the event streams
    /// and returns the final trajectory and the map; with GPS, the keyframes georeferenced by
    /// the global fusion over the active map. An error if a thread of theirs
    /// panicked.
    pub fn finish(self) -> Result<Finished> {
        let Self {
            mapping,
            tracker,
            frames,
            mut watch,
            mut listeners,
            first_keyframe,
            gps,
            t_bc,
            ..
        } = self;
        let (mapping, loops) = mapping.finish()?;
        let map = Arc::clone(tracker.map());
        drop(tracker);
        let changes = watch.changes(map.read().atlas());
        changes.into_iter().for_each(|e| listeners.emit(e));
        drop(listeners);
        let (trajectory, trajectory_maps) =
            trajectory::trajectory(map.read().atlas(), &frames, first_keyframe)?;
        let georeferenced = gps.and_then(|gps| {
            let guard = map.read();
            let active = guard.atlas().active();
            let input = gps.into_fusion_input(active)?;
            // The trajectory has a pose for every posed frame, in order.
            let posed: Vec<(&TrackedFrame, Se3)> = frames
                .iter()
                .zip(&trajectory.poses)
                .zip(&trajectory_maps)
                .filter(|(_, m)| **m == active.id())
                .map(|((f, t_wc), _)| (f, *t_wc))
                .collect();
            fusion::fuse(
                active,
                &posed,
                &t_bc,
                &input.lever_arm,
                &input.fixes,
                input.frame,
                (input.r_wg, &input.alignment),
            )
        });
        Ok(Finished {
            trajectory,
            trajectory_maps,
            map,
            mapping,
            loops,
            first_keyframe,
            georeferenced,
        })
    }

    /// Tracks `frame` (its stamp checked), maps inline in the sequential mode, emits the
    /// events. With GPS, a frame vision does not track takes the fallback's pose
    /// ([`TrackingState::Gps`]), which is the tracker's prior for it too. An error when the
    /// GPS fallback refuses its input (the frame is taken).
    fn track(&mut self, frame: Frame) -> Result<TrackingResult> {
        let (id, t, keypoints) = (frame.id, frame.stamp, frame.len());
        self.frame_stamps.accept(t);
        self.frame_count += 1;
        if let Some(imu) = self.imu.as_mut() {
            let (tracker, gps) = (&mut self.tracker, &mut self.gps);
            imu.hand_over(t, |sample| {
                tracker.push_imu(sample);
                if let Some(gps) = gps.as_mut() {
                    gps.push_imu(sample);
                }
            });
        }
        if let Some(t_cw) = self
            .gps
            .as_mut()
            .map(|g| g.predict(t))
            .transpose()?
            .flatten()
        {
            self.tracker.set_pose_prior(t_cw);
        }
        let mut result = self.tracker.track(frame);
        self.mapping.after_frame();
        let mut covariance = None;
        if let Some(gps) = self.gps.as_mut() {
            let vision = result.t_cw.filter(|_| result.state == TrackingState::Ok);
            let map = Arc::clone(self.tracker.map());
            if let Some(pose) = gps.after_frame(t, vision, &map.read())? {
                result.state = TrackingState::Gps;
                result.t_cw = Some(pose.t_cw);
                result.reference = None;
                covariance = Some(pose.covariance);
            }
        }
        self.listeners.emit(Event::Pose(FramePose {
            frame: id,
            t,
            state: result.state,
            t_wc: result.t_cw.map(|t_cw| t_cw.inverse()),
            covariance,
            keypoints,
        }));
        if result.state != self.state {
            self.listeners.emit(Event::StateChanged(StateChange {
                frame: id,
                from: self.state,
                to: result.state,
            }));
            self.state = result.state;
        }
        // Read under the guard, emitted after it: a callback never holds up local mapping.
        let changes = self.watch.changes(self.tracker.map().read().atlas());
        changes.into_iter().for_each(|e| self.listeners.emit(e));
        if result.t_cw.is_some() {
            self.frames.push((t, id, result.clone()));
        }
        Ok(result)
    }

    /// The error for images of another sensor setup than the system's.
    fn wrong_images(&self, what: &str) -> Error {
        Error::Input(format!(
            "{what} given to a system of mode {}",
            self.mode.name()
        ))
    }
}
