//! Loop closing through the whole pipeline on simulated sequences that revisit their room:
//! a loop is closed, the trajectory comes out more accurate than without loop closing, the
//! deterministic mode stays bit-identical, and the threaded mode closes the loop too.

use slam::{Mode, Run, RunSettings, Sequence, run};
use slam_sim::{Scenario, Simulation};
use slam_vio::LoopClosingConfig;

fn simulated(name: &str, seconds: f64, seed: u64) -> Sequence {
    let scenario = Scenario::preset(name, seconds, seed).expect("preset");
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
