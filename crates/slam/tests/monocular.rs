//! Monocular SLAM on the simulated default sequence (indoor-easy, seed 0, the left camera
//! alone): the two-view start within a second, every frame after it tracked, and the
//! trajectory within the 2 cm of the truth once its unknown scale is aligned (Sim3).

use slam::{Mode, RunSettings, Sequence, run};
use slam_sim::{Scenario, Simulation};

#[test]
fn the_left_camera_alone_starts_within_a_second_and_tracks_to_two_centimetres() {
    let scenario = Scenario::preset("indoor-easy", 10.0, 0).expect("preset");
    let sequence = Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")));
    let settings = RunSettings {
        deterministic: true,
        mode: Some(Mode::Mono),
        ..RunSettings::default()
    };
    let outcome = run("mono".into(), &sequence, &settings, |_, _| {}).expect("run");
    let report = &outcome.report;
    let stamps: Vec<f64> = outcome
        .trajectory
        .stamps
        .iter()
        .flatten()
        .copied()
        .collect();
    let first_stamp = sequence.stamp_ns(0).expect("a first frame") as f64 * 1e-9;
    let started_after = stamps.first().expect("a start") - first_stamp;
    eprintln!(
        "started after {started_after:.2} s; {} of {} frames tracked, {} lost; Sim3 ATE {:?}, scale error {:?}",
        report.tracked,
        report.frames,
        report.lost,
        report.accuracy.ate_sim3_rmse,
        report.accuracy.scale_error
    );
    assert!(started_after <= 1.0, "started after {started_after} s");
    assert_eq!(report.lost, 0);
    assert_eq!(
        report.tracked,
        stamps.len(),
        "every frame after the start has a pose"
    );
    let frames_after_start = (0..sequence.len())
        .filter(|&i| {
            sequence
                .stamp_ns(i)
                .is_some_and(|ns| ns as f64 * 1e-9 >= stamps[0])
        })
        .count();
    assert_eq!(report.tracked, frames_after_start);
    let ate = report.accuracy.ate_sim3_rmse.expect("a ground truth");
    assert!(ate <= 0.02, "Sim3 ATE {ate} m");
}
