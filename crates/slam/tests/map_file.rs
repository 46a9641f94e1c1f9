//! Maps that persist through the whole pipeline: a simulated sequence is mapped and its map
//! saved, then the same sequence is tracked against the loaded map in localisation-only mode:
//! every frame is placed, within a millimetre of the mapping run, and the map is unchanged.

use nalgebra::Vector3;
use slam::{Mode, Run, RunSettings, Sequence, run};
use slam_sim::{Scenario, Simulation};
use slam_vio::Map;

fn run_with(sequence: &Sequence, settings: RunSettings) -> Run {
    let settings = RunSettings {
        deterministic: true,
        mode: Some(Mode::Stereo),
        ..settings
    };
    run("sim".into(), sequence, &settings, |_, _| {}).expect("run")
}

#[test]
fn a_saved_map_tracks_its_sequence_again_in_localisation_only_mode() {
    let scenario = Scenario::preset("indoor-easy", 6.0, 0).expect("preset");
    let sequence = Sequence::Simulated(Box::new(Simulation::new(&scenario).expect("simulation")));
    let dir = std::env::temp_dir().join(format!("slam-map-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let file = dir.join("map.bin");
    let mapping = run_with(
        &sequence,
        RunSettings {
            save_map: Some(file.clone()),
            ..RunSettings::default()
        },
    );
    let keyframes = Map::load(&file, None).expect("loads").keyframe_count();
    assert_eq!(keyframes, mapping.report.keyframes);
    let localising = run_with(
        &sequence,
        RunSettings {
            load_map: Some(file.clone()),
            save_map: Some(dir.join("after.bin")),
            localization_only: true,
            ..RunSettings::default()
        },
    );
    assert_eq!(
        localising.report.tracked, localising.report.frames,
        "every frame tracked"
    );
    assert_eq!(localising.report.keyframes, mapping.report.keyframes);
    assert_eq!(localising.report.map_points, mapping.report.map_points);
    assert_eq!(mapping.trajectory.stamps, localising.trajectory.stamps);
    // The mapping run's frames sit on their reference keyframes as tracked against the map
    // of the time, the localising run's are tracked against the final map: they differ by
    // what local BA moved since (measured: RMS 0.8 mm, largest 2.7 mm, both ATEs ~1 mm).
    let differences: Vec<f64> = mapping
        .trajectory
        .poses
        .iter()
        .zip(&localising.trajectory.poses)
        .map(|(a, b)| (a.act(&Vector3::zeros()) - b.act(&Vector3::zeros())).norm())
        .collect();
    let rms = (differences.iter().map(|d| d * d).sum::<f64>() / differences.len() as f64).sqrt();
    let largest = differences.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{} frames, {} keyframes: position difference RMS {:.3} mm, largest {:.3} mm; ATE mapping {:?}, localising {:?}",
        localising.report.frames,
        keyframes,
        rms * 1e3,
        largest * 1e3,
        mapping.report.accuracy.ate_rmse,
        localising.report.accuracy.ate_rmse,
    );
    assert!(
        rms < 1e-3 && largest < 5e-3,
        "RMS {rms} m, largest {largest} m"
    );
    // Localisation moved nothing: the map saved after it has the loaded one's keyframes and
    // points where they were (tracking only counts the points' visible / found statistics).
    let before = Map::load(&file, None).expect("loads");
    let after = Map::load(&dir.join("after.bin"), None).expect("loads");
    let poses = |m: &Map| {
        m.keyframes()
            .map(|k| (k.id(), *k.t_cw()))
            .collect::<Vec<_>>()
    };
    let points = |m: &Map| {
        m.points()
            .map(|p| (p.id(), *p.position()))
            .collect::<Vec<_>>()
    };
    assert_eq!(poses(&after), poses(&before));
    assert_eq!(points(&after), points(&before));
    let _ = std::fs::remove_dir_all(&dir);
}
