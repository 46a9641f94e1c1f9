//! What a [`System`](super::System) tells its user: one [`Event`] per thing that happened,
//! handed to every listener in order: the callbacks registered on the builder and the event
//! streams (channels) of [`System::subscribe`](super::System::subscribe). Every event is
//! emitted on the caller's thread, inside `track_*` or `finish`, so none comes after
//! `finish` (or a drop).

use std::sync::mpsc::{Receiver, channel};

use slam_gnss::eskf::Covariance6;
use slam_optim::lie::{Se3, So3};
use slam_preint::ImuBias;
use slam_vio::{KeyFrameId, MapId, TrackingState};

/// Something that happened in the system.
// The pose (with its covariance) is the event of every frame: boxing it would allocate per
// frame to save a few hundred bytes of the rarer events.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A frame was tracked (or not): one per frame the system took, in order.
    Pose(FramePose),
    /// The tracking state changed with a frame.
    StateChanged(StateChange),
    /// Local mapping inserted a keyframe.
    KeyFrameInserted(KeyFramePose),
    /// Local mapping culled a keyframe (redundant with its neighbours): the map's keyframes are
    /// those inserted and not erased.
    KeyFrameErased(KeyFrameId),
    /// Loop closing corrected a loop.
    LoopClosed(LoopClosed),
    /// Loop closing found the active map's place in a map set aside and merged the two: the
    /// keyframes and frames of `from` are in `into`'s world from now on.
    MapsMerged(MapsMerged),
    /// Local mapping initialised the IMU (gravity direction, biases, velocities).
    ImuInitialised(ImuInitialised),
}

/// The pose of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FramePose {
    /// The frame's id: its index among the frames the system took, from 0.
    pub frame: u64,
    /// Its stamp, seconds.
    pub t: f64,
    /// The tracking state after it.
    pub state: TrackingState,
    /// The camera in the world, `T_wc`, when tracked (the rectified left or the colour
    /// camera; world = the first camera frame). Local mapping and loop closing refine it
    /// later: [`System::trajectory`](super::System::trajectory) has the refined one.
    pub t_wc: Option<Se3>,
    /// The body pose's `[δθ, δp]` covariance (rad², m²; right perturbation of the rotation)
    /// when the pose is the GPS fallback's ([`TrackingState::Gps`]).
    pub covariance: Option<Covariance6>,
    /// The keypoints the frame's images gave: a frame of a vision outage (black or blurred
    /// images) has few.
    pub keypoints: usize,
}

/// A change of the tracking state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateChange {
    /// The frame it came with.
    pub frame: u64,
    /// The state before.
    pub from: TrackingState,
    /// The state after.
    pub to: TrackingState,
}

impl StateChange {
    /// Whether vision found its place again after losing it (lost, or carried by the IMU
    /// alone or the GPS fallback): a relocalisation.
    pub fn relocalised(&self) -> bool {
        matches!(
            self.from,
            TrackingState::Lost | TrackingState::ImuOnly | TrackingState::Gps
        ) && self.to == TrackingState::Ok
    }
}

/// A keyframe and its pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyFramePose {
    /// The keyframe.
    pub id: KeyFrameId,
    /// The frame it was made of ([`FramePose::frame`]).
    pub frame: u64,
    /// Its stamp, seconds.
    pub t: f64,
    /// The camera in the world, `T_wc`, when it was seen.
    pub t_wc: Se3,
}

/// A closed loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopClosed {
    /// The new keyframe that closed it.
    pub keyframe: KeyFrameId,
    /// The old keyframe it closed the loop with.
    pub loop_keyframe: KeyFrameId,
}

/// Two maps merged into one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapsMerged {
    /// The map that went (the active one then).
    pub from: MapId,
    /// The map it went into, now the active one.
    pub into: MapId,
    /// The keyframe of `from` that found `into`'s place.
    pub keyframe: KeyFrameId,
    /// The keyframe of `into` it found.
    pub old_keyframe: KeyFrameId,
}

/// The IMU's initialisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuInitialised {
    /// The newest keyframe's stamp when it was accepted, seconds.
    pub t: f64,
    /// `R_wg`: gravity in the world is `r_wg · (0, 0, −g)`.
    pub r_wg: So3,
    /// The gyroscope and accelerometer biases.
    pub bias: ImuBias,
}

/// A listener: a callback, or the sending end of an event stream.
pub(crate) type Listener = Box<dyn FnMut(&Event) + Send>;

/// The listeners of a system, in the order they were registered.
#[derive(Default)]
pub(crate) struct Listeners(Vec<Listener>);

impl Listeners {
    /// Adds `listener`.
    pub(crate) fn add(&mut self, listener: Listener) {
        self.0.push(listener);
    }

    /// A new event stream: every event from now on. A stream whose receiver is gone costs
    /// one failed send per event.
    pub(crate) fn stream(&mut self) -> Receiver<Event> {
        let (events, stream) = channel();
        self.add(Box::new(move |event: &Event| {
            let _ = events.send(event.clone());
        }));
        stream
    }

    /// Hands `event` to every listener.
    pub(crate) fn emit(&mut self, event: Event) {
        for listener in &mut self.0 {
            listener(&event);
        }
    }
}

impl std::fmt::Debug for Listeners {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} listeners", self.0.len())
    }
}
