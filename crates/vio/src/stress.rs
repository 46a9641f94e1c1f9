//! Random delays at chosen points of the pipeline's threads, for stress tests (feature
//! `stress`): a delay there lets the other threads run into states that are rare at full speed
//! (a loop corrected while local mapping has just started a keyframe, a global BA still running
//! when the pipeline is dropped). Without the feature the points are an empty inline function.

/// Where a thread may wait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Point {
    /// Local mapping, between two steps of a keyframe.
    LocalMapping,
    /// Loop closing, local mapping held stopped, before the correction.
    LoopCorrection,
    /// The global BA's thread, before it starts.
    GlobalBa,
}

#[cfg(feature = "stress")]
mod delays {
    use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
    use std::time::Duration;

    use super::Point;

    /// The longest delay, microseconds; 0: none.
    static MAX_US: AtomicU64 = AtomicU64::new(0);
    /// Delays drawn so far: the random stream's position.
    static DRAWN: AtomicU64 = AtomicU64::new(0);
    /// Times each point was reached.
    static REACHED: [AtomicUsize; 3] = [const { AtomicUsize::new(0) }; 3];

    /// Makes every point wait a random time in `[0, max]` (zero: no wait), for the whole
    /// process.
    pub fn set_max_delay(max: Duration) {
        MAX_US.store(max.as_micros() as u64, Ordering::Release);
    }

    /// Times `point` was reached since the process started.
    pub fn reached(point: Point) -> usize {
        REACHED[point as usize].load(Ordering::Acquire)
    }

    pub(crate) fn delay(point: Point) {
        REACHED[point as usize].fetch_add(1, Ordering::AcqRel);
        let max = MAX_US.load(Ordering::Acquire);
        if max == 0 {
            return;
        }
        // splitmix64 of the draw's index: a different wait at each point reached.
        let mut z = DRAWN
            .fetch_add(1, Ordering::AcqRel)
            .wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        std::thread::sleep(Duration::from_micros((z ^ (z >> 31)) % (max + 1)));
    }
}

#[cfg(feature = "stress")]
pub use delays::{reached, set_max_delay};

#[cfg(feature = "stress")]
pub(crate) use delays::delay;

/// Without the feature: nothing.
#[cfg(not(feature = "stress"))]
#[inline(always)]
pub(crate) fn delay(_point: Point) {}
