//! What tracking hands over when it wants a keyframe: a [`KeyFrameRequest`] on a channel to
//! [local mapping](crate::local_mapping), whether that side accepts keyframes now (ORB-SLAM2's
//! `AcceptKeyFrames`, an input of the keyframe decision), and the flag by which a request
//! interrupts local mapping's bundle adjustment (ORB-SLAM2's `InterruptBA`).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use nalgebra::Vector3;
use slam_preint::ImuSample;

use crate::frame::Frame;
use crate::map::MapId;

/// A tracked frame to make a keyframe of.
#[derive(Debug, Clone)]
pub struct KeyFrameRequest {
    /// The frame with its pose `t_cw` and the map points it matched.
    pub frame: Frame,
    /// Whether it starts the map: then every keypoint with depth makes a point.
    pub first: bool,
    /// The IMU samples tracking received since the previous request (time order).
    pub imu: Vec<ImuSample>,
    /// The map of the atlas the frame was tracked in: a request still queued when tracking
    /// started a new map is not inserted into that one.
    pub map: MapId,
    /// A monocular map's start: the reference frame becomes the first keyframe, `frame` the
    /// second, and the start's points are seen by both.
    pub monocular_start: Option<Box<MonocularMapStart>>,
}

/// The two views and points a monocular map starts from ([`crate::monocular::initialise`]).
#[derive(Debug, Clone)]
pub struct MonocularMapStart {
    /// The reference frame, with its pose `t_cw`.
    pub reference: Frame,
    /// `(reference keypoint, keypoint of the request's frame, world position)` of each point.
    pub points: Vec<(usize, usize, Vector3<f64>)>,
}

/// Tracking's end of the keyframe channel.
#[derive(Debug)]
pub struct KeyFrameSink {
    requests: Sender<KeyFrameRequest>,
    accepting: Arc<AtomicBool>,
    interrupt: Arc<AtomicBool>,
    /// Requests sent and not yet taken.
    pending: Arc<AtomicUsize>,
}

impl KeyFrameSink {
    /// Whether the other end accepts keyframes now (it is not busy inserting).
    pub fn accepts(&self) -> bool {
        self.accepting.load(Ordering::Acquire)
    }

    /// Waits up to `timeout` for the other end to accept keyframes; whether it does.
    pub fn await_accepting(&self, timeout: Duration) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        while !self.accepts() {
            if std::time::Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        true
    }

    /// Sends a request and asks the other end to cut its bundle adjustment short; `false`
    /// when the other end is gone.
    pub fn send(&self, request: KeyFrameRequest) -> bool {
        self.pending.fetch_add(1, Ordering::AcqRel);
        let sent = self.requests.send(request).is_ok();
        if !sent {
            self.pending.fetch_sub(1, Ordering::AcqRel);
        } else {
            self.interrupt.store(true, Ordering::Release);
        }
        sent
    }
}

/// The inserting end of the keyframe channel.
#[derive(Debug)]
pub struct KeyFrameQueue {
    requests: Receiver<KeyFrameRequest>,
    accepting: Arc<AtomicBool>,
    interrupt: Arc<AtomicBool>,
    /// Requests sent and not yet taken.
    pending: Arc<AtomicUsize>,
}

/// What [`KeyFrameQueue::wait`] found.
#[derive(Debug)]
pub enum Waited {
    /// A request.
    Request(Box<KeyFrameRequest>),
    /// Nothing within the time.
    Timeout,
    /// Tracking is gone and nothing is left.
    Closed,
}

impl KeyFrameQueue {
    /// The next waiting request, if any (never blocks; none once tracking is gone).
    pub fn pop(&self) -> Option<KeyFrameRequest> {
        let request = self.requests.try_recv().ok()?;
        self.pending.fetch_sub(1, Ordering::AcqRel);
        Some(request)
    }

    /// Whether no request waits.
    pub fn is_empty(&self) -> bool {
        self.pending.load(Ordering::Acquire) == 0
    }

    /// Waits up to `timeout` for the next request.
    pub fn wait(&self, timeout: Duration) -> Waited {
        match self.requests.recv_timeout(timeout) {
            Ok(request) => {
                self.pending.fetch_sub(1, Ordering::AcqRel);
                Waited::Request(Box::new(request))
            }
            Err(RecvTimeoutError::Timeout) => Waited::Timeout,
            Err(RecvTimeoutError::Disconnected) => Waited::Closed,
        }
    }

    /// Says whether keyframes are accepted now.
    pub fn set_accepting(&self, accepting: bool) {
        self.accepting.store(accepting, Ordering::Release);
    }

    /// The flag a request raises to interrupt bundle adjustment (lowered by whoever starts
    /// one).
    pub fn interrupt(&self) -> &AtomicBool {
        &self.interrupt
    }
}

/// A keyframe channel, accepting keyframes at first.
pub fn keyframe_channel() -> (KeyFrameSink, KeyFrameQueue) {
    let (sender, receiver) = channel();
    let accepting = Arc::new(AtomicBool::new(true));
    let interrupt = Arc::new(AtomicBool::new(false));
    let pending = Arc::new(AtomicUsize::new(0));
    (
        KeyFrameSink {
            requests: sender,
            accepting: Arc::clone(&accepting),
            interrupt: Arc::clone(&interrupt),
            pending: Arc::clone(&pending),
        },
        KeyFrameQueue {
            requests: receiver,
            accepting,
            interrupt,
            pending,
        },
    )
}
