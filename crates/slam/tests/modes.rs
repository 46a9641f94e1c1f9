//! The two ways of running local mapping on the simulated default sequence (indoor-easy, 30 s,
//! seed 0, what `euroc` runs without a folder): inline after each frame gives the same
//! trajectory on every run, and on its own thread a trajectory within 1 cm of it.

use slam::{Run, RunSettings, Sequence, run};
use slam_sim::{Scenario, Simulation};

fn simulated(seconds: f64) -> Sequence {
    let scenario = Scenario::preset("indoor-easy", seconds, 0).expect("preset");
    Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")))
}

fn run_with(sequence: &Sequence, deterministic: bool) -> Run {
    let settings = RunSettings {
        deterministic,
        ..RunSettings::default()
    };
    run("sim".into(), sequence, &settings, |_, _| {}).expect("run")
}

/// The largest distance between the camera positions of two trajectories at the same stamps.
fn largest_gap(a: &Run, b: &Run) -> f64 {
    assert_eq!(
        a.trajectory.stamps, b.trajectory.stamps,
        "same frames tracked"
    );
    a.trajectory
        .poses
        .iter()
        .zip(&b.trajectory.poses)
        .map(|(x, y)| (x.translation - y.translation).norm())
        .fold(0.0, f64::max)
}

#[test]
fn sequential_runs_are_bit_identical() {
    let sequence = simulated(8.0);
    let (a, b) = (run_with(&sequence, true), run_with(&sequence, true));
    assert!(a.report.keyframes > 5);
    assert_eq!(a.trajectory, b.trajectory);
    assert_eq!(
        (a.report.keyframes, a.report.map_points, a.report.ate_rmse),
        (b.report.keyframes, b.report.map_points, b.report.ate_rmse)
    );
}

#[test]
fn threaded_mapping_stays_within_a_centimetre_of_sequential() {
    let sequence = simulated(30.0);
    let sequential = run_with(&sequence, true);
    let threaded = run_with(&sequence, false);
    assert_eq!(threaded.report.lost, 0);
    let gap = largest_gap(&sequential, &threaded);
    eprintln!(
        "largest gap {gap:.4} m; ATE sequential {:?}, threaded {:?}",
        sequential.report.ate_rmse, threaded.report.ate_rmse
    );
    assert!(
        gap < 0.01,
        "threaded trajectory {gap} m from the sequential one"
    );
}
