//! What a system accepts of its input streams: stamps strictly increasing on each stream
//! (out of order or repeated is refused with an error, never reordered), finite samples, and
//! the IMU samples held until the frame they come before.

use std::collections::VecDeque;

use slam_preint::ImuSample;

use crate::error::{Error, Result};

/// The last stamp accepted on one stream.
#[derive(Debug)]
pub(crate) struct Stamps {
    input: &'static str,
    last: Option<f64>,
}

impl Stamps {
    /// The stamps of `input` ("frame", "IMU sample"), none yet.
    pub(crate) fn new(input: &'static str) -> Self {
        Self { input, last: None }
    }

    /// Whether `t` (s) may come next: finite and after the last one accepted.
    pub(crate) fn check(&self, t: f64) -> Result<()> {
        if !t.is_finite() {
            return Err(Error::Input(format!("{} stamp {t} s", self.input)));
        }
        match self.last {
            Some(previous) if t <= previous => Err(Error::OutOfOrder {
                input: self.input,
                t,
                previous,
            }),
            _ => Ok(()),
        }
    }

    /// Takes `t`, [`Self::check`]ed.
    pub(crate) fn accept(&mut self, t: f64) {
        self.last = Some(t);
    }
}

/// The IMU samples given and not yet handed to tracking.
#[derive(Debug)]
pub(crate) struct ImuInput {
    stamps: Stamps,
    pending: VecDeque<ImuSample>,
    /// How far after a frame's stamp its samples go, s (the largest camera–IMU time offset
    /// when it is estimated, else 0).
    ahead: f64,
}

impl ImuInput {
    /// No samples yet; a frame at `t` takes those up to `t + ahead`.
    pub(crate) fn new(ahead: f64) -> Self {
        Self {
            stamps: Stamps::new("IMU sample"),
            pending: VecDeque::new(),
            ahead,
        }
    }

    /// Takes `sample` if its stamp comes after the last one and its values are finite.
    pub(crate) fn push(&mut self, sample: ImuSample) -> Result<()> {
        self.stamps.check(sample.t)?;
        let values = [sample.gyro, sample.accel];
        if values.iter().any(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(Error::Input(format!(
                "IMU sample at {} s: gyro {:?}, accel {:?} not finite",
                sample.t,
                sample.gyro.as_slice(),
                sample.accel.as_slice()
            )));
        }
        self.stamps.accept(sample.t);
        self.pending.push_back(sample);
        Ok(())
    }

    /// Hands `to` the samples a frame at `t` (s) comes after, in time order.
    pub(crate) fn hand_over(&mut self, t: f64, mut to: impl FnMut(ImuSample)) {
        let until = t + self.ahead;
        while let Some(sample) = self.pending.front().copied().filter(|s| s.t <= until) {
            self.pending.pop_front();
            to(sample);
        }
    }
}
