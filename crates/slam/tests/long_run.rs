//! A long run: 30 minutes of the same room gone round (indoor-loop's 24 s laps) at half
//! resolution and 5 Hz, sequential, with loop closing. A revisited place adds almost nothing,
//! so the map at 30 minutes is at most 1.2 times the map at 5, and the work per frame (the map
//! points it matches) does not grow. Prints the keyframes, points and the process's resident
//! memory at 5 and 30 minutes (docs/BENCHMARKS.md has the figures: 64 → 65 keyframes).
//!
//! `cargo test --release -p slam --test long_run -- --ignored --nocapture`

mod common;

use slam::{Mode, RunSettings, Sequence, run};
use slam_sim::{Scenario, Simulation};
use slam_vio::{LoopClosingConfig, TrackingState};

const MINUTES: f64 = 30.0;
const RATE_HZ: f64 = 5.0;

/// The process's resident memory, kB (`VmRSS` of /proc/self/status; `None` elsewhere).
fn resident_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The map and the process at one moment of the run.
#[derive(Debug, Clone, Copy, Default)]
struct Snapshot {
    keyframes: usize,
    points: usize,
    resident_kb: Option<u64>,
    /// Mean map points matched per tracked frame over the minute before.
    matches_per_frame: f64,
}

#[test]
#[ignore = "long: 30 simulated minutes"]
fn thirty_minutes_of_one_room_keep_the_map_and_the_work_per_frame_bounded() {
    let scenario = Scenario::preset("indoor-loop", MINUTES * 60.0, 0).expect("preset");
    let scenario = common::half_resolution(scenario, RATE_HZ);
    let sequence = Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")));
    let settings = RunSettings {
        deterministic: true,
        mode: Some(Mode::Stereo),
        loop_closing: Some(LoopClosingConfig::default()),
        ..RunSettings::default()
    };
    let frames_per_minute = (60.0 * RATE_HZ) as usize;
    let mut minute_matches = (0usize, 0usize);
    let mut snapshots = Vec::new();
    let run = run("long".into(), &sequence, &settings, |i, result| {
        if let Some(r) = result.filter(|r| r.state == TrackingState::Ok) {
            minute_matches.0 += r.matches;
            minute_matches.1 += 1;
        }
        if (i + 1) % frames_per_minute == 0 {
            let snapshot = Snapshot {
                keyframes: result.map_or(0, |r| r.keyframes),
                points: result.map_or(0, |r| r.points),
                resident_kb: resident_kb(),
                matches_per_frame: minute_matches.0 as f64 / minute_matches.1.max(1) as f64,
            };
            eprintln!("minute {:2}: {snapshot:?}", (i + 1) / frames_per_minute);
            snapshots.push(snapshot);
            minute_matches = (0, 0);
        }
    })
    .expect("runs");
    eprintln!("{}", run.report);
    assert_eq!(snapshots.len(), MINUTES as usize);
    let (at5, at30) = (snapshots[4], snapshots[29]);
    for (minute, s) in [(5, at5), (30, at30)] {
        eprintln!(
            "at {minute} min: {} keyframes, {} points, VmRSS {} kB, {:.0} matches per frame",
            s.keyframes,
            s.points,
            s.resident_kb.map_or("?".into(), |kb| kb.to_string()),
            s.matches_per_frame
        );
    }
    assert!(run.report.lost * 100 < run.report.frames, "{}", run.report);
    assert!(
        at30.keyframes as f64 <= 1.2 * at5.keyframes as f64,
        "keyframes {} at 5 min, {} at 30",
        at5.keyframes,
        at30.keyframes
    );
    assert!(
        at30.points as f64 <= 1.2 * at5.points as f64,
        "points {} at 5 min, {} at 30",
        at5.points,
        at30.points
    );
    assert!(
        at30.matches_per_frame <= 1.2 * at5.matches_per_frame,
        "matches per frame {:.0} at 5 min, {:.0} at 30",
        at5.matches_per_frame,
        at30.matches_per_frame
    );
}
