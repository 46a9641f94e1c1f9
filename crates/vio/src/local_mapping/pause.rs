//! Stopping local mapping while loop closing changes the whole map (ORB-SLAM2's
//! `RequestStop`, `isStopped` and `Release`): a loop correction and the merge of a global BA
//! move keyframes and points that local mapping would otherwise refine at the same time from
//! values the change makes stale. Local mapping on its own thread calls
//! [`MappingPause::stop_point`] between keyframes and while idle; a requester holds it stopped
//! with the guard [`MappingPause::hold`] returns.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

/// How long a requester waits before it looks at its give-up flag again.
const POLL: Duration = Duration::from_millis(20);

/// The stop handshake between local mapping and those that stop it.
#[derive(Debug, Default)]
pub(crate) struct MappingPause {
    state: Mutex<PauseState>,
    changed: Condvar,
}

#[derive(Debug, Default)]
struct PauseState {
    /// Holds alive: local mapping stays stopped while there is one.
    holds: usize,
    /// Local mapping waits at a stop point.
    stopped: bool,
    /// Local mapping has ended and changes the map no more (as good as stopped).
    finished: bool,
}

/// Local mapping held stopped until this is dropped.
#[derive(Debug)]
pub(crate) struct Hold<'a> {
    pause: &'a MappingPause,
}

impl MappingPause {
    fn state(&self) -> MutexGuard<'_, PauseState> {
        // The state is three plain fields; a panicked holder leaves them usable.
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Local mapping's side: while someone holds it, waits stopped; returns at once otherwise.
    pub(crate) fn stop_point(&self) {
        let mut state = self.state();
        if state.holds == 0 {
            return;
        }
        state.stopped = true;
        self.changed.notify_all();
        while state.holds > 0 {
            state = self
                .changed
                .wait(state)
                .unwrap_or_else(PoisonError::into_inner);
        }
        state.stopped = false;
    }

    /// Local mapping's side: it has ended (requesters stop waiting for it).
    pub(crate) fn finish(&self) {
        self.state().finished = true;
        self.changed.notify_all();
    }

    /// Asks local mapping to stop and waits until it has (or has ended); it stays stopped
    /// until the guard drops. `None`, and no stop, when `give_up` is raised first.
    pub(crate) fn hold(&self, give_up: &AtomicBool) -> Option<Hold<'_>> {
        let mut state = self.state();
        state.holds += 1;
        while !state.stopped && !state.finished {
            if give_up.load(Ordering::Acquire) {
                drop(state);
                drop(Hold { pause: self });
                return None;
            }
            state = self
                .changed
                .wait_timeout(state, POLL)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
        Some(Hold { pause: self })
    }
}

impl Drop for Hold<'_> {
    fn drop(&mut self) {
        self.pause.state().holds -= 1;
        self.pause.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A holder returns only once local mapping waits at its stop point, and local mapping
    /// goes on only once every holder has let go.
    #[test]
    fn local_mapping_stays_stopped_while_held() {
        let pause = Arc::new(MappingPause::default());
        let progress = Arc::new(Mutex::new(Vec::new()));
        let mapping = {
            let (pause, progress) = (Arc::clone(&pause), Arc::clone(&progress));
            std::thread::spawn(move || {
                loop {
                    pause.stop_point();
                    let mut p = progress.lock().unwrap();
                    p.push("mapped");
                    if p.contains(&"released") {
                        break;
                    }
                }
            })
        };
        let never = AtomicBool::new(false);
        let first = pause.hold(&never).expect("stops");
        let second = pause.hold(&never).expect("already stopped");
        progress.lock().unwrap().clear();
        drop(first);
        std::thread::sleep(Duration::from_millis(50));
        assert!(
            progress.lock().unwrap().is_empty(),
            "stopped while one hold remains"
        );
        progress.lock().unwrap().push("released");
        drop(second);
        mapping.join().expect("local mapping ends");
        assert_eq!(progress.lock().unwrap().last(), Some(&"mapped"));
    }

    /// A requester gives up when its flag is raised, and does not wait for a local mapping
    /// that has ended.
    #[test]
    fn a_requester_gives_up_or_finds_local_mapping_ended() {
        let pause = MappingPause::default();
        let raised = AtomicBool::new(true);
        assert!(pause.hold(&raised).is_none());
        assert_eq!(pause.state().holds, 0);
        pause.finish();
        let never = AtomicBool::new(false);
        assert!(pause.hold(&never).is_some());
    }
}
