//! Loop closing on its own thread (ORB-SLAM2's third thread) and the global BA on a fourth.
//! Local mapping queues each keyframe it has mapped; detection and verification read the map
//! while local mapping goes on; a correction first abandons a global BA still running (its
//! result would be of the map before this loop), then stops local mapping
//! ([`MappingPause`]), corrects under one write guard and lets local mapping go on; the global
//! BA then optimises a copy of the map on its thread and merges the result into the map that
//! kept growing meanwhile, local mapping stopped again for the merge
//! ([`GlobalBa::merge`](crate::local_mapping::local_ba::GlobalBa::merge)).
//!
//! Shutting down: [`LoopClosingThread::finish`] closes the queue, closes the loops still queued
//! and waits for the global BA's merge; dropping the handle instead abandons the work left
//! (and a global BA in flight). Either joins both threads; neither waits for a local mapping
//! that has ended ([`MappingPause::finish`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::LoopClosing;
use crate::local_mapping::pause::MappingPause;
use crate::local_mapping::{LocalBaOutcome, local_ba};
use crate::map::{KeyFrameId, MapStore};

/// How long the thread waits for a keyframe before it looks at the stop flag again.
const POLL: Duration = Duration::from_millis(20);

/// Loop closing running on its own thread; dropping it stops and joins the thread.
#[derive(Debug)]
pub(crate) struct LoopClosingThread {
    keyframes: Option<Sender<KeyFrameId>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<LoopClosing>>,
}

/// A global BA on its own thread.
#[derive(Debug)]
struct GlobalBaThread {
    abort: Arc<AtomicBool>,
    handle: JoinHandle<(LocalBaOutcome, Duration)>,
}

impl LoopClosing {
    /// Starts loop closing on its own thread, stopping local mapping through `pause` to
    /// correct. It takes the keyframes [`LoopClosingThread::send`] queues, in order.
    pub(crate) fn spawn(mut self, pause: Arc<MappingPause>) -> std::io::Result<LoopClosingThread> {
        let (sender, receiver) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = Arc::clone(&stop);
        let handle = std::thread::Builder::new()
            .name("loop-closing".into())
            .spawn(move || {
                let mut global_ba = None;
                while !stopped.load(Ordering::Acquire) {
                    match receiver.recv_timeout(POLL) {
                        Ok(kf) => self.close_threaded(kf, &mut global_ba, &pause, &stopped),
                        Err(RecvTimeoutError::Timeout) => {}
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                    if global_ba.as_ref().is_some_and(GlobalBaThread::is_finished) {
                        self.join_global_ba(global_ba.take());
                    }
                }
                if stopped.load(Ordering::Acquire) {
                    global_ba.as_ref().map(GlobalBaThread::abort);
                }
                self.join_global_ba(global_ba);
                self
            })?;
        Ok(LoopClosingThread {
            keyframes: Some(sender),
            stop,
            handle: Some(handle),
        })
    }

    /// [`LoopClosing::process`] on loop closing's thread: local mapping stopped around the
    /// correction (given up when `stop` is raised), the global BA started on its own thread.
    fn close_threaded(
        &mut self,
        kf: KeyFrameId,
        global_ba: &mut Option<GlobalBaThread>,
        pause: &Arc<MappingPause>,
        stop: &AtomicBool,
    ) {
        let Some(revisit) = self.detect(kf) else {
            return;
        };
        if let Some(running) = global_ba.take() {
            running.abort();
            self.join_global_ba(Some(running));
        }
        let corrected = {
            let Some(_held) = pause.hold(stop) else {
                return;
            };
            crate::stress::delay(crate::stress::Point::LoopCorrection);
            revisit.correct(&mut self.map.write(), kf, &self.config)
        };
        let Some(corrected) = corrected else { return };
        self.closed(corrected);
        if self.config.global_ba_iterations == (0, 0) {
            return;
        }
        let (map, iterations) = (Arc::clone(&self.map), self.config.global_ba_iterations);
        match GlobalBaThread::spawn(map, iterations, Arc::clone(pause)) {
            Ok(thread) => *global_ba = Some(thread),
            // No thread to be had: the global BA inline, local mapping stopped for its merge.
            Err(_) => {
                let start = Instant::now();
                let outcome = local_ba::run_global(&self.map, iterations, stop, Some(pause));
                self.record_global_ba(outcome, start.elapsed());
            }
        }
    }

    /// Waits for `global_ba`, if any, and counts how it ended.
    fn join_global_ba(&mut self, global_ba: Option<GlobalBaThread>) {
        if let Some((outcome, took)) = global_ba.and_then(GlobalBaThread::join) {
            self.record_global_ba(outcome, took);
        }
    }
}

impl LoopClosingThread {
    /// Queues keyframe `kf`, mapped, for loop closing.
    pub(crate) fn send(&self, kf: KeyFrameId) {
        if let Some(keyframes) = &self.keyframes {
            // A thread that has ended (it panicked) takes no more keyframes; mapping goes on.
            let _ = keyframes.send(kf);
        }
    }

    /// Closes the loops of the keyframes queued so far, waits for the global BA to be merged,
    /// and returns loop closing with its statistics. `None` if the thread panicked.
    pub(crate) fn finish(mut self) -> Option<LoopClosing> {
        self.keyframes = None;
        self.handle.take()?.join().ok()
    }
}

impl Drop for LoopClosingThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        self.keyframes = None;
        if let Some(handle) = self.handle.take() {
            // A panic of the thread was its own; the map stays usable (plain data).
            let _ = handle.join();
        }
    }
}

impl GlobalBaThread {
    /// Starts a global BA of `iterations` on `map`, merged with local mapping stopped through
    /// `pause`.
    fn spawn(
        map: Arc<MapStore>,
        iterations: (usize, usize),
        pause: Arc<MappingPause>,
    ) -> std::io::Result<Self> {
        let abort = Arc::new(AtomicBool::new(false));
        let aborted = Arc::clone(&abort);
        let handle = std::thread::Builder::new()
            .name("global-ba".into())
            .spawn(move || {
                crate::stress::delay(crate::stress::Point::GlobalBa);
                let start = Instant::now();
                let outcome = local_ba::run_global(&map, iterations, &aborted, Some(&pause));
                (outcome, start.elapsed())
            })?;
        Ok(Self { abort, handle })
    }

    fn is_finished(&self) -> bool {
        self.handle.is_finished()
    }

    /// Stops the solver at its next iteration and the merge before it starts.
    fn abort(&self) {
        self.abort.store(true, Ordering::Release);
    }

    /// How it ended; `None` if it panicked.
    fn join(self) -> Option<(LocalBaOutcome, Duration)> {
        self.handle.join().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use slam_optim::lie::{LieGroup, Se3};

    use crate::map::Map;
    use crate::test_scene;

    /// Two keyframes seeing a wall of points with depth, the second 1 cm off where its
    /// observations put it (a pixel: a global BA has work to do, within its gates); its `T_cw`.
    fn drifted_map() -> (Arc<MapStore>, KeyFrameId, Se3) {
        let camera = test_scene::CAMERA;
        let points: Vec<Vector3<f64>> = (0..64)
            .map(|k| {
                Vector3::new(
                    -1.0 + 0.25 * (k % 8) as f64,
                    -0.7 + 0.2 * (k / 8) as f64,
                    4.0,
                )
            })
            .collect();
        let mut map = Map::new();
        let k0 = test_scene::observe(0, camera, &Se3::identity(), &points, true);
        let k0 = map.add_keyframe(&k0).expect("posed");
        let ids: Vec<_> = (0..points.len())
            .map(|i| map.add_point(points[i], k0, i))
            .collect();
        let t_cw = Se3::from_translation(Vector3::new(-0.3, 0.0, 0.0));
        let mut k1 = test_scene::observe(1, camera, &t_cw, &points, true);
        k1.map_points.copy_from_slice(&ids);
        let k1 = map.add_keyframe(&k1).expect("posed");
        let drifted = Se3::from_translation(Vector3::new(-0.31, 0.0, 0.0));
        map.set_keyframe_pose(k1, drifted);
        (Arc::new(MapStore::from(map)), k1, drifted)
    }

    /// The run ends while a global BA runs and local mapping is busy (it never reaches a stop
    /// point): aborting it returns, and the map is left as it was.
    #[test]
    fn a_global_ba_in_flight_is_abandoned_at_shutdown() {
        let (map, k1, drifted) = drifted_map();
        let pause = Arc::new(MappingPause::default());
        let thread = GlobalBaThread::spawn(Arc::clone(&map), (1000, 1000), pause).expect("thread");
        thread.abort();
        let (outcome, _) = thread.join().expect("no panic");
        assert_eq!(outcome, LocalBaOutcome::Interrupted);
        assert_eq!(map.read().keyframe_pose(k1), Some(drifted));
    }

    /// With local mapping ended, a global BA is merged without waiting for it.
    #[test]
    fn a_global_ba_merges_once_local_mapping_has_ended() {
        let (map, k1, drifted) = drifted_map();
        let pause = Arc::new(MappingPause::default());
        pause.finish();
        let thread = GlobalBaThread::spawn(Arc::clone(&map), (5, 10), pause).expect("thread");
        let (outcome, _) = thread.join().expect("no panic");
        assert_eq!(outcome, LocalBaOutcome::Done);
        let moved = map.read().keyframe_pose(k1).expect("kept");
        let origin = Vector3::zeros();
        let shift = (moved.inverse_act(&origin) - drifted.inverse_act(&origin)).norm();
        assert!(shift > 0.005, "the drifted keyframe moved {shift} m");
        assert_eq!(map.read().corrections(), 1, "tracking is told");
    }

    /// Loop closing on its own thread with nothing to close: finishing joins it with every
    /// queued keyframe counted; dropping it instead also returns.
    #[test]
    fn the_loop_closing_thread_finishes_or_stops() {
        let (map, k1, _) = drifted_map();
        let pause = Arc::new(MappingPause::default());
        let config = super::super::LoopClosingConfig::default();
        let thread = LoopClosing::new(Arc::clone(&map), config.clone())
            .spawn(Arc::clone(&pause))
            .expect("thread");
        thread.send(k1);
        let finished = thread.finish().expect("no panic");
        assert_eq!(finished.stats().keyframes, 1);
        let thread = LoopClosing::new(map, config).spawn(pause).expect("thread");
        thread.send(k1);
        drop(thread);
    }
}
