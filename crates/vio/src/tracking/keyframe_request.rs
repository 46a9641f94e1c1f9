//! What tracking hands over when it wants a keyframe: a [`KeyFrameRequest`] on a channel to
//! whoever inserts keyframes (today the [`KeyFrameInserter`](crate::KeyFrameInserter); local
//! mapping later), and whether that side accepts keyframes now (ORB-SLAM2's
//! `AcceptKeyFrames`), an input of the keyframe decision.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use crate::frame::Frame;

/// A tracked frame to make a keyframe of.
#[derive(Debug, Clone)]
pub struct KeyFrameRequest {
    /// The frame with its pose `t_cw` and the map points it matched.
    pub frame: Frame,
    /// Whether it starts the map: then every keypoint with depth makes a point.
    pub first: bool,
}

/// Tracking's end of the keyframe channel.
#[derive(Debug)]
pub struct KeyFrameSink {
    requests: Sender<KeyFrameRequest>,
    accepting: Arc<AtomicBool>,
}

impl KeyFrameSink {
    /// Whether the other end accepts keyframes now (it is not busy inserting).
    pub fn accepts(&self) -> bool {
        self.accepting.load(Ordering::Acquire)
    }

    /// Sends a request; `false` when the other end is gone.
    pub fn send(&self, request: KeyFrameRequest) -> bool {
        self.requests.send(request).is_ok()
    }
}

/// The inserting end of the keyframe channel.
#[derive(Debug)]
pub struct KeyFrameQueue {
    requests: Receiver<KeyFrameRequest>,
    accepting: Arc<AtomicBool>,
}

impl KeyFrameQueue {
    /// The next waiting request, if any (never blocks; none once tracking is gone).
    pub fn pop(&self) -> Option<KeyFrameRequest> {
        self.requests.try_recv().ok()
    }

    /// Says whether keyframes are accepted now.
    pub fn set_accepting(&self, accepting: bool) {
        self.accepting.store(accepting, Ordering::Release);
    }
}

/// A keyframe channel, accepting keyframes at first.
pub fn keyframe_channel() -> (KeyFrameSink, KeyFrameQueue) {
    let (sender, receiver) = channel();
    let accepting = Arc::new(AtomicBool::new(true));
    (
        KeyFrameSink {
            requests: sender,
            accepting: Arc::clone(&accepting),
        },
        KeyFrameQueue {
            requests: receiver,
            accepting,
        },
    )
}
