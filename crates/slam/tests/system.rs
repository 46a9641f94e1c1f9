//! The `System` facade fed frame by frame: one pose event per frame, in order; keyframe events
//! that add up to the map's keyframes; nothing after `finish`; the sequential mode
//! byte-identical between runs; a drop after 1000 frames joins the pipeline's threads; stamps
//! out of order or repeated refused. Simulated sequences at half EuRoC's resolution (cheap).

mod common;

use std::collections::BTreeSet;
use std::sync::mpsc::TryRecvError;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use slam::{
    Error, Event, Execution, Images, KeyFrameId, Mode, Sequence, System, SystemBuilder,
    TrackingState,
};
use slam_dataset::TrajectoryFormat;
use slam_orb::OrbConfig;
use slam_sim::{Scenario, Simulation};
use slam_vio::LoopClosingConfig;

/// The tests that start the pipeline's threads, one at a time: the drop test looks for the
/// threads of the process by name.
static THREADS: Mutex<()> = Mutex::new(());

/// The names slam-vio gives the pipeline's threads.
const PIPELINE_THREADS: [&str; 3] = ["local-mapping", "loop-closing", "global-ba"];

fn simulated(preset: &str, seconds: f64, rate_hz: f64) -> Sequence {
    let scenario = Scenario::preset(preset, seconds, 0).expect("preset");
    let scenario = common::half_resolution(scenario, rate_hz);
    Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")))
}

fn builder(sequence: &Sequence, mode: Mode, execution: Execution) -> SystemBuilder {
    let rig = sequence.rig(None).expect("rig");
    let (_, gravity) = sequence.imu();
    System::builder(rig, mode)
        .execution(execution)
        .gravity(gravity)
}

/// Feeds the first `frames` frames of `sequence` as a live rig delivers them: each frame after
/// the IMU samples up to its stamp.
fn feed(system: &mut System, sequence: &Sequence, frames: usize) {
    let (samples, _) = sequence.imu();
    let mut samples = samples.into_iter().peekable();
    for i in 0..frames {
        let (stamp_ns, images) = sequence.images(i).expect("rendered");
        let t = stamp_ns as f64 * 1e-9;
        if system.mode().inertial() {
            while let Some(sample) = samples.next_if(|s| s.t <= t) {
                system.push_imu(sample).expect("in order");
            }
        }
        let Images::Stereo(left, right) = images else {
            panic!("a stereo sequence")
        };
        system.track_stereo(t, &left, &right).expect("tracked");
    }
}

/// The names of the process's threads (Linux).
fn thread_names() -> Vec<String> {
    std::fs::read_dir("/proc/self/task")
        .expect("/proc/self/task")
        .filter_map(|task| std::fs::read_to_string(task.ok()?.path().join("comm")).ok())
        .map(|name| name.trim().to_string())
        .collect()
}

#[test]
fn one_pose_event_per_frame_in_order_keyframe_events_add_up_and_none_after_finish() {
    let _threads = THREADS.lock().unwrap_or_else(|e| e.into_inner());
    let sequence = simulated("indoor-easy", 8.0, 20.0);
    let seen = Arc::new(Mutex::new(Vec::new()));
    let poses = Arc::clone(&seen);
    let mut system = builder(&sequence, Mode::StereoInertial, Execution::Threaded)
        .on_pose(move |pose| poses.lock().unwrap().push(pose.frame))
        .build()
        .expect("system");
    let stream = system.subscribe();
    feed(&mut system, &sequence, sequence.len());
    let finished = system.finish().expect("finished");
    let events: Vec<Event> = stream.try_iter().collect();
    // The system is gone with its listeners: the stream is closed, the callback dropped.
    assert_eq!(stream.try_recv(), Err(TryRecvError::Disconnected));
    assert_eq!(Arc::strong_count(&seen), 1, "the callback was dropped");

    let frames: Vec<(u64, f64)> = events
        .iter()
        .filter_map(|e| match e {
            Event::Pose(p) => Some((p.frame, p.t)),
            _ => None,
        })
        .collect();
    let ids: Vec<u64> = frames.iter().map(|f| f.0).collect();
    assert_eq!(ids, (0..sequence.len() as u64).collect::<Vec<_>>());
    assert!(
        frames.windows(2).all(|w| w[0].1 < w[1].1),
        "stamps in order"
    );
    assert_eq!(*seen.lock().unwrap(), ids, "the callback saw the same");

    let map = finished.map.read();
    let mut keyframes = BTreeSet::new();
    for event in &events {
        match event {
            Event::KeyFrameInserted(k) => assert!(keyframes.insert(k.id), "{:?} twice", k.id),
            Event::KeyFrameErased(id) => assert!(keyframes.remove(id), "{id:?} not inserted"),
            _ => {}
        }
    }
    let in_map: BTreeSet<KeyFrameId> = map.keyframes().map(|k| k.id()).collect();
    assert!(
        map.keyframe_count() > 5,
        "{} keyframes",
        map.keyframe_count()
    );
    assert_eq!(keyframes, in_map, "keyframe events against the map");
    let initialised = events
        .iter()
        .filter(|e| matches!(e, Event::ImuInitialised(_)))
        .count();
    assert_eq!(initialised, usize::from(map.imu_initialisation().is_some()));
    let first_change = events.iter().find_map(|e| match e {
        Event::StateChanged(c) => Some(*c),
        _ => None,
    });
    assert_eq!(
        first_change.map(|c| (c.frame, c.from, c.to)),
        Some((0, TrackingState::NotInitialized, TrackingState::Ok))
    );
}

/// The trajectory file and the events of a sequential run.
fn sequential_run(sequence: &Sequence, file: &std::path::Path) -> (Vec<u8>, Vec<Event>) {
    let mut system = builder(sequence, Mode::StereoInertial, Execution::Sequential)
        .build()
        .expect("system");
    let stream = system.subscribe();
    feed(&mut system, sequence, sequence.len());
    let finished = system.finish().expect("finished");
    assert!(finished.map.read().keyframe_count() > 5);
    finished
        .trajectory
        .write(file, TrajectoryFormat::Tum)
        .expect("written");
    let bytes = std::fs::read(file).expect("read back");
    (bytes, stream.try_iter().collect())
}

#[test]
fn sequential_mode_twice_gives_byte_identical_trajectory_files() {
    let sequence = simulated("indoor-easy", 6.0, 20.0);
    let folder = std::env::temp_dir().join(format!("slam-system-{}", std::process::id()));
    std::fs::create_dir_all(&folder).expect("temporary folder");
    let (a, events_a) = sequential_run(&sequence, &folder.join("a.txt"));
    let (b, events_b) = sequential_run(&sequence, &folder.join("b.txt"));
    std::fs::remove_dir_all(&folder).expect("cleaned up");
    let lines = a.iter().filter(|&&c| c == b'\n').count();
    assert!(
        lines + 5 > sequence.len(),
        "{lines} poses of {}",
        sequence.len()
    );
    assert!(a == b, "the trajectory files differ");
    assert_eq!(events_a, events_b);
}

#[test]
fn a_drop_after_a_thousand_frames_joins_the_threads() {
    let _threads = THREADS.lock().unwrap_or_else(|e| e.into_inner());
    const FRAMES: usize = 1000;
    // Rendering costs more than tracking: 10 s of indoor-loop at 20 Hz, gone through
    // forwards and back (the rig retracing its path), five times.
    let sequence = simulated("indoor-loop", 10.0, 20.0);
    let pairs: Vec<_> = (0..sequence.len())
        .map(|i| match sequence.images(i).expect("rendered") {
            (_, Images::Stereo(left, right)) => (left, right),
            _ => panic!("a stereo sequence"),
        })
        .collect();
    let period = 1.0 / 20.0;
    let back_and_forth = |i: usize| {
        let (n, k) = (pairs.len() - 1, i % (2 * (pairs.len() - 1)));
        if k <= n { k } else { 2 * n - k }
    };
    // Half the features over half the levels (enough to start: 500): cheaper.
    let orb = OrbConfig {
        n_features: 600,
        n_levels: 4,
        ..OrbConfig::default()
    };
    let mut system = builder(&sequence, Mode::Stereo, Execution::Threaded)
        .orb(orb)
        .loop_closing(LoopClosingConfig::default())
        .build()
        .expect("system");
    for i in 0..FRAMES {
        let (left, right) = &pairs[back_and_forth(i)];
        system
            .track_stereo(i as f64 * period, left, right)
            .expect("tracked");
    }
    assert_eq!(system.frame_count(), FRAMES as u64);
    assert_eq!(system.state(), TrackingState::Ok);
    assert!(
        system.keyframe_count() > 10,
        "{} keyframes",
        system.keyframe_count()
    );
    let running = |names: &[String]| {
        PIPELINE_THREADS
            .iter()
            .filter(|t| names.iter().any(|n| n == *t))
            .count()
    };
    let names = thread_names();
    assert!(
        running(&names) >= 2,
        "local mapping and loop closing: {names:?}"
    );
    let start = Instant::now();
    drop(system);
    let took = start.elapsed();
    let left = thread_names();
    eprintln!("dropped after {FRAMES} frames: joined in {took:?}");
    assert_eq!(running(&left), 0, "threads left: {left:?}");
}

#[test]
fn stamps_out_of_order_or_repeated_are_refused_and_change_nothing() {
    fn send<T: Send>(_: &T) {}
    let sequence = simulated("indoor-easy", 1.0, 20.0);
    let mut system = builder(&sequence, Mode::StereoInertial, Execution::Sequential)
        .build()
        .expect("system");
    send(&system);
    let stream = system.subscribe();
    let (samples, _) = sequence.imu();
    let image = |i: usize| match sequence.images(i).expect("rendered") {
        (ns, Images::Stereo(l, r)) => (ns as f64 * 1e-9, l, r),
        _ => panic!("a stereo sequence"),
    };
    let (t0, l0, r0) = image(0);
    let (t1, l1, r1) = image(1);
    for sample in samples.iter().filter(|s| s.t <= t0) {
        system.push_imu(*sample).expect("in order");
    }
    let last = *samples
        .iter()
        .rfind(|s| s.t <= t0)
        .expect("samples before the frame");
    for refused in [
        last,
        slam_preint::ImuSample {
            t: last.t - 0.001,
            ..last
        },
    ] {
        match system.push_imu(refused) {
            Err(Error::OutOfOrder { t, previous, .. }) => {
                assert_eq!((t, previous), (refused.t, last.t))
            }
            other => panic!("{other:?}"),
        }
    }
    let mut broken = samples[samples.iter().position(|s| s.t > t0).expect("more samples")];
    broken.gyro.x = f64::NAN;
    assert!(matches!(system.push_imu(broken), Err(Error::Input(_))));

    system.track_stereo(t0, &l0, &r0).expect("the first frame");
    for t in [t0, t0 - 0.05] {
        match system.track_stereo(t, &l1, &r1) {
            Err(Error::OutOfOrder {
                t: refused,
                previous,
                ..
            }) => {
                assert_eq!((refused, previous), (t, t0))
            }
            other => panic!("{other:?}"),
        }
    }
    assert!(matches!(
        system.track_stereo(f64::NAN, &l1, &r1),
        Err(Error::Input(_))
    ));
    assert!(matches!(system.track_mono(t1, &l1), Err(Error::Input(_))));
    assert!(matches!(
        system.track_rgbd(t1, &l1, &[1.0_f32][..]),
        Err(Error::Input(_))
    ));
    assert_eq!(system.frame_count(), 1, "refused frames are not taken");
    system.track_stereo(t1, &l1, &r1).expect("the next frame");
    let finished = system.finish().expect("finished");
    let poses: Vec<u64> = stream
        .try_iter()
        .filter_map(|e| match e {
            Event::Pose(p) => Some(p.frame),
            _ => None,
        })
        .collect();
    assert_eq!(poses, [0, 1]);
    assert_eq!(finished.trajectory.poses.len(), 2);

    let visual = builder(&sequence, Mode::Stereo, Execution::Sequential).build();
    let mut visual = visual.expect("system");
    assert!(matches!(visual.push_imu(samples[0]), Err(Error::Input(_))));
}
