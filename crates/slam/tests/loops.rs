//! Loop closing and relocalisation through the whole pipeline on simulated sequences that
//! revisit their room: a loop is closed, the trajectory comes out more accurate than without
//! loop closing, the deterministic mode stays bit-identical, the threaded mode closes the loop
//! too, and a frame lost after a black outage is placed again by place recognition.

use slam::{Mode, Run, RunSettings, Sequence, run};
use slam_sim::{Outage, OutageKind, Scenario, Simulation};
use slam_vio::{LoopClosingConfig, TrackingState};

fn simulated(name: &str, seconds: f64, seed: u64) -> Sequence {
    with_outages(name, seconds, seed, &[])
}

/// The preset with its images black over each `(start, end)`, seconds.
fn with_outages(name: &str, seconds: f64, seed: u64, black: &[(f64, f64)]) -> Sequence {
    let scenario = black.iter().fold(
        Scenario::preset(name, seconds, seed).expect("preset"),
        |scenario, &(start, end)| {
            scenario.with_outage(Outage {
                start,
                end,
                kind: OutageKind::Black,
            })
        },
    );
    Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")))
}

fn run_with(sequence: &Sequence, mode: Mode, loops: bool, deterministic: bool) -> Run {
    let settings = RunSettings {
        deterministic,
        mode: Some(mode),
        loop_closing: loops.then(LoopClosingConfig::default),
        ..RunSettings::default()
    };
    run("sim".into(), sequence, &settings, |_, _| {}).expect("run")
}

fn ate(run: &Run) -> f64 {
    run.report.accuracy.ate_rmse.expect("ground truth")
}

/// indoor-easy seed 3 (30 s), visual only: the camera comes back to the start's view after
/// about 20 s with 6 mm of drift; closing the loop takes it to 4 mm (measured 6.35 → 3.79
/// mm with the IMU initialised, 5.4 mm visual only).
#[test]
fn stereo_loop_is_closed_and_reduces_the_error() {
    let sequence = simulated("indoor-easy", 30.0, 3);
    let without = run_with(&sequence, Mode::Stereo, false, true);
    let with = run_with(&sequence, Mode::Stereo, true, true);
    eprintln!(
        "ATE without loop closing {:.4} m, with {:.4} m, loops {:?}",
        ate(&without),
        ate(&with),
        with.report.loops_closed
    );
    assert_eq!(without.report.loops_closed, None);
    assert!(with.report.loops_closed.is_some_and(|n| n >= 1));
    assert_eq!(with.report.lost, 0);
    assert!(ate(&with) < 0.9 * ate(&without));
    let again = run_with(&sequence, Mode::Stereo, true, true);
    assert_eq!(with.trajectory, again.trajectory, "bit-identical");
}

#[test]
fn threaded_mode_closes_the_loop() {
    let sequence = simulated("indoor-easy", 30.0, 3);
    let threaded = run_with(&sequence, Mode::Stereo, true, false);
    eprintln!(
        "threaded: ATE {:.4} m, loops {:?}",
        ate(&threaded),
        threaded.report.loops_closed
    );
    assert!(threaded.report.loops_closed.is_some_and(|n| n >= 1));
    assert_eq!(threaded.report.lost, 0);
    assert!(ate(&threaded) < 0.01);
}

/// indoor-easy seed 0 with the images black from 12 s to 14 s (the camera moves on meanwhile,
/// about 0.5 m and 0.5 rad): tracking finds the frames after the outage again within five
/// frames (the reference keyframe by descriptor, then relocalisation by the keyframe database
/// if that fails; here the first suffices).
#[test]
fn a_black_outage_is_recovered_by_relocalisation() {
    let sequence = with_outages("indoor-easy", 20.0, 0, &[(12.0, 14.0)]);
    let settings = RunSettings {
        deterministic: true,
        mode: Some(Mode::Stereo),
        loop_closing: Some(LoopClosingConfig::default()),
        ..RunSettings::default()
    };
    let mut states = Vec::new();
    let run = run("sim".into(), &sequence, &settings, |i, r| {
        states.push((i, r.map(|r| r.state)));
    })
    .expect("run");
    // Frames at 20 Hz: the images return at frame 280.
    let first_back = states
        .iter()
        .filter(|(i, _)| *i >= 280)
        .find(|(_, s)| *s == Some(TrackingState::Ok))
        .map(|(i, _)| *i)
        .expect("tracked again");
    eprintln!(
        "tracked again at frame {first_back}; relocalisations {}, ATE {:?}",
        run.report.relocalisations, run.report.accuracy.ate_rmse
    );
    assert!(
        first_back < 285,
        "relocalised within 5 frames of the images returning"
    );
    assert!(run.report.relocalisations >= 1);
    assert!(ate(&run) < 0.015);
}

/// indoor-loop seed 0 (laps of 24 s) with the images black from 8 s to 12 s: the rig goes on
/// to where it has not mapped, relocalisation finds nothing, and a second map starts when the
/// images return (the atlas, after 3 s lost). On the second lap the new map sees the first
/// map's places again and is merged into it: one map at the end, every pose in its world, the
/// whole trajectory as accurate as an unbroken run's. Sequential and threaded.
#[test]
fn a_map_started_after_an_outage_merges_with_the_old_one() {
    let sequence = with_outages("indoor-loop", 40.0, 0, &[(8.0, 12.0)]);
    for deterministic in [true, false] {
        let settings = RunSettings {
            deterministic,
            mode: Some(Mode::Stereo),
            loop_closing: Some(LoopClosingConfig::default()),
            ..RunSettings::default()
        };
        let mut maps = Vec::new();
        let run = run("sim".into(), &sequence, &settings, |i, r| {
            if let Some(r) = r.filter(|r| r.state == TrackingState::Ok) {
                maps.push((i, r.map));
            }
        })
        .expect("run");
        // Where tracking went from one map to another (at 20 Hz: frame 240 is 12 s).
        let changes: Vec<_> = maps.windows(2).filter(|w| w[0].1 != w[1].1).collect();
        eprintln!(
            "deterministic {deterministic}: {}; tracked in maps {changes:?}",
            run.report
        );
        assert!(
            changes.first().is_some_and(|w| w[1].0 >= 240),
            "a new map after the outage"
        );
        assert_eq!(run.report.maps_merged, Some(1));
        assert_eq!(run.report.maps, 1, "merged into one");
        assert!(
            run.trajectory_maps.windows(2).all(|w| w[0] == w[1]),
            "every pose in one world"
        );
        assert_eq!(run.trajectory.poses.len(), run.report.tracked);
        // Measured: 3.1 mm over 60 s sequential.
        assert!(ate(&run) < 0.01, "{}", run.report);
    }
}
