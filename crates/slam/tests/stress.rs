//! The threads under stress: random delays of up to 15 ms in local mapping (between its steps),
//! loop closing (local mapping held, before the correction) and the global BA's thread
//! (`slam_vio::stress`, feature `stress`) over indoor-loop's laps, stereo-inertial (a keyframe
//! request every 0.25 s), threaded, loop closing on. No deadlock: each run ends (a watchdog
//! fails the test after a generous timeout instead of hanging). A clean shutdown at any moment:
//! the pipeline dropped (the caller's callback panics and unwinds through [`slam::run`]) just
//! after a loop correction started and just after a global BA started joins its threads
//! without a panic of theirs.
//!
//! One process for the delays: they are global, so these tests live in their own file.

mod common;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use slam::{RunSettings, Sequence, run};
use slam_sim::{Scenario, Simulation};
use slam_vio::LoopClosingConfig;
use slam_vio::stress::{Point, reached, set_max_delay};

/// Two laps and a bit: a loop to close, a global BA after it.
const SECONDS: f64 = 52.0;

/// Longer than any of these runs takes on a loaded 2-core machine, by far.
const WATCHDOG: Duration = Duration::from_secs(600);

fn sequence() -> Sequence {
    let scenario = Scenario::preset("indoor-loop", SECONDS, 0).expect("preset");
    let scenario = common::half_resolution(scenario, 20.0);
    Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")))
}

fn settings() -> RunSettings {
    RunSettings {
        loop_closing: Some(LoopClosingConfig::default()),
        ..RunSettings::default()
    }
}

/// Runs `work` on a thread of its own; fails if it has not returned within [`WATCHDOG`] (a
/// deadlock) and gives its result (a panic of `work` fails the test).
fn watched<T: Send + 'static>(work: impl FnOnce() -> T + Send + 'static) -> T {
    let (done, finished) = mpsc::channel();
    let worker = std::thread::spawn(move || {
        let _ = done.send(work());
    });
    match finished.recv_timeout(WATCHDOG) {
        Ok(result) => {
            worker.join().expect("joined");
            result
        }
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("no end after {WATCHDOG:?}: a deadlock"),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            std::panic::resume_unwind(worker.join().expect_err("the worker panicked"))
        }
    }
}

/// Panics of the pipeline's own threads (their handles swallow them when dropped).
static THREAD_PANICS: AtomicUsize = AtomicUsize::new(0);

/// Counts the panics of the threads `slam_vio` names, then reports them as usual (but the
/// test's own [`Abandoned`]).
fn count_thread_panics() {
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if info.payload().is::<Abandoned>() {
            return;
        }
        let name = std::thread::current().name().map(str::to_string);
        if matches!(
            name.as_deref(),
            Some("local-mapping" | "loop-closing" | "global-ba")
        ) {
            THREAD_PANICS.fetch_add(1, Ordering::AcqRel);
        }
        report(info);
    }));
}

/// The caller gives up: unwinds out of the run, dropping the pipeline.
struct Abandoned;

/// Runs the sequence and drops the pipeline at the first frame after `point` was reached
/// once more; whether it was.
fn dropped_after(point: Point) -> bool {
    let sequence = sequence();
    let before = reached(point);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        run("stress".into(), &sequence, &settings(), |_, _| {
            if reached(point) > before {
                std::panic::panic_any(Abandoned);
            }
        })
    }));
    match outcome {
        Err(payload) if payload.is::<Abandoned>() => true,
        Err(payload) => std::panic::resume_unwind(payload),
        Ok(run) => {
            let run = run.expect("runs");
            eprintln!("{point:?} never reached: {}", run.report);
            false
        }
    }
}

#[test]
fn random_delays_neither_deadlock_nor_break_a_shutdown() {
    count_thread_panics();
    set_max_delay(Duration::from_millis(15));
    let report = watched(|| {
        run("stress".into(), &sequence(), &settings(), |_, _| {})
            .expect("runs")
            .report
    });
    eprintln!("{report}");
    let requests = reached(Point::LocalMapping);
    eprintln!(
        "local mapping reached {requests} times, loop corrections {}, global BAs {}",
        reached(Point::LoopCorrection),
        reached(Point::GlobalBa)
    );
    assert!(report.keyframes >= 50, "{report}");
    assert!(report.loops_closed.is_some_and(|n| n >= 1), "{report}");
    assert!(reached(Point::GlobalBa) >= 1);
    assert!(report.lost * 20 < report.frames, "{report}");
    // Dropped mid loop closure and mid global BA: the threads join, none panics.
    for point in [Point::LoopCorrection, Point::GlobalBa] {
        assert!(watched(move || dropped_after(point)), "{point:?} reached");
    }
    assert_eq!(
        THREAD_PANICS.load(Ordering::Acquire),
        0,
        "panics of the threads"
    );
}
