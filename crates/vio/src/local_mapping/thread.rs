//! Local mapping on its own thread (ORB-SLAM2's threaded mode): it waits for keyframe requests
//! and maps each as the sequential mode does; tracking goes on meanwhile and reads the map
//! between local mapping's write guards. Loop closing, if any, gets its own thread too
//! (`loop_closing::thread`), fed with each mapped keyframe and stopping local mapping to
//! correct (between keyframes and while idle: [`MappingPause::stop_point`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use super::pause::MappingPause;
use super::{LocalMapping, LoopCloser};
use crate::tracking::Waited;

/// How long the thread waits for a request before it looks at the stop flag again.
const POLL: Duration = Duration::from_millis(20);

/// Local mapping running on its own thread; dropping it stops and joins the thread.
#[derive(Debug)]
pub struct LocalMappingThread {
    stop: Arc<AtomicBool>,
    drain: Arc<AtomicBool>,
    handle: Option<JoinHandle<LocalMapping>>,
}

impl LocalMapping {
    /// Starts local mapping on its own thread, and loop closing (if any) on another. It maps
    /// each request as it comes, until stopped, finished with nothing left to map, or tracking
    /// (the other end of the queue) is gone.
    pub fn spawn(mut self) -> std::io::Result<LocalMappingThread> {
        let pause = Arc::new(MappingPause::default());
        self.loop_closing = match self.loop_closing.take() {
            Some(LoopCloser::Inline(loop_closing)) => Some(LoopCloser::Threaded(
                loop_closing.spawn(Arc::clone(&pause))?,
            )),
            other => other,
        };
        self.pause = Some(Arc::clone(&pause));
        let stop = Arc::new(AtomicBool::new(false));
        let drain = Arc::new(AtomicBool::new(false));
        let (stopped, drained) = (Arc::clone(&stop), Arc::clone(&drain));
        let handle = std::thread::Builder::new()
            .name("local-mapping".into())
            .spawn(move || {
                while !stopped.load(Ordering::Acquire) {
                    pause.stop_point();
                    if drained.load(Ordering::Acquire) && self.requests.is_empty() {
                        break;
                    }
                    match self.requests.wait(POLL) {
                        Waited::Request(request) => {
                            self.requests.set_accepting(false);
                            self.process(&request);
                            self.requests.set_accepting(true);
                        }
                        Waited::Timeout => {}
                        Waited::Closed => break,
                    }
                }
                pause.finish();
                self.pause = None;
                // Finished: loop closing closes what is queued; stopped: it is dropped, which
                // abandons its work.
                self.loop_closing = match self.loop_closing.take() {
                    Some(LoopCloser::Threaded(thread)) if !stopped.load(Ordering::Acquire) => {
                        thread.finish().map(LoopCloser::Inline)
                    }
                    Some(LoopCloser::Threaded(_)) => None,
                    other => other,
                };
                self
            })?;
        Ok(LocalMappingThread {
            stop,
            drain,
            handle: Some(handle),
        })
    }
}

impl LocalMappingThread {
    /// Waits until every request sent so far is mapped and loop closing has closed its loops
    /// and merged its global BA, then returns the local mapping with its statistics (and loop
    /// closing's, [`LocalMapping::loop_closing`]). `None` if the thread panicked.
    pub fn finish(mut self) -> Option<LocalMapping> {
        self.drain.store(true, Ordering::Release);
        self.handle.take()?.join().ok()
    }
}

impl Drop for LocalMappingThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(handle) = self.handle.take() {
            // A panic of the thread was its own; the map stays usable (plain data).
            let _ = handle.join();
        }
    }
}
