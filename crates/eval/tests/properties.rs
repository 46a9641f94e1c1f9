//! Evaluation properties that hold whatever evo says: exact copies give zero error, a
//! similarity-transformed copy aligns back, bad input gives errors rather than panics.

use std::path::PathBuf;

use nalgebra::Vector3;
use proptest::prelude::*;
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_eval::{Alignment, DeltaUnit, EvalSettings, RpeSettings, evaluate};
use slam_optim::lie::{LieGroup, Se3, So3};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trajectory");
    std::fs::create_dir_all(&dir).expect("dir");
    dir.join(name)
}

/// A climbing helix of radius 2 m facing along it, `n` poses at 20 Hz from t = 1000 s.
fn helix(n: usize) -> Trajectory {
    let (stamps, poses) = (0..n)
        .map(|i| {
            let a = i as f64 * 0.05;
            let position = Vector3::new(2.0 * a.cos(), 2.0 * a.sin(), 0.1 * a);
            let heading = So3::exp(&Vector3::new(0.0, 0.0, a + std::f64::consts::FRAC_PI_2));
            let roll = So3::exp(&Vector3::new(0.3 * a.sin(), 0.0, 0.0));
            (1000.0 + a, Se3::new(heading.compose(&roll), position))
        })
        .unzip();
    Trajectory::stamped(stamps, poses).expect("increasing stamps")
}

#[test]
fn empty_trajectories_give_an_error() {
    let empty = Trajectory::default();
    assert!(evaluate(&empty, &empty, &EvalSettings::default()).is_err());
}

#[test]
fn evaluation_errors_instead_of_panics() {
    let gt = helix(30);
    let settings = EvalSettings::default();
    // nothing associates
    let mut late = gt.clone();
    late.stamps = late.stamps.map(|s| s.iter().map(|t| t + 100.0).collect());
    assert!(matches!(
        evaluate(&gt, &late, &settings),
        Err(slam_eval::Error::Invalid(_))
    ));
    // KITTI-style trajectories of different lengths
    let a = Trajectory {
        stamps: None,
        poses: gt.poses.clone(),
    };
    let b = Trajectory {
        stamps: None,
        poses: gt.poses[..20].to_vec(),
    };
    assert!(evaluate(&a, &b, &settings).is_err());
    assert!(evaluate(&a, &a, &settings).is_ok());
    // delta longer than the trajectory, fractional frames, NaN stamps
    for delta in [100.0, 1.5] {
        let rpe = RpeSettings {
            delta,
            ..RpeSettings::default()
        };
        let settings = EvalSettings { rpe, ..settings };
        assert!(evaluate(&gt, &gt, &settings).is_err(), "delta {delta}");
    }
    let mut nan = gt.clone();
    if let Some(s) = nan.stamps.as_mut() {
        s[3] = f64::NAN;
    }
    assert!(evaluate(&gt, &nan, &settings).is_err());
    // a single pose cannot be aligned
    let one = Trajectory::stamped(vec![1000.0], vec![gt.poses[0]]).expect("one pose");
    assert!(evaluate(&gt, &one, &settings).is_err());
    let none = EvalSettings {
        align: Alignment::None,
        ..settings
    };
    assert!(evaluate(&gt, &one, &none).is_err(), "no RPE pair");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// An estimate that is an exact similarity copy of the truth (with a clock offset) aligns
    /// back with zero APE and RPE and the inverse scale.
    #[test]
    fn similarity_copies_align_back(
        w in prop::array::uniform3(-2.0f64..2.0),
        t in prop::array::uniform3(-5.0f64..5.0),
        scale in 0.2f64..5.0,
        offset in -3.0f64..3.0,
    ) {
        let gt = helix(120);
        let r = So3::exp(&Vector3::from(w));
        let est = Trajectory::stamped(
            gt.stamps.as_ref().expect("stamps").iter().map(|s| s - offset).collect(),
            gt.poses.iter().map(|p| Se3::new(r.compose(&p.rotation), r.act(&p.translation) * scale + Vector3::from(t))).collect(),
        ).expect("stamps");
        let settings = EvalSettings { align: Alignment::Sim3, offset, ..EvalSettings::default() };
        let ev = evaluate(&gt, &est, &settings).expect("evaluated");
        prop_assert_eq!(ev.pairs, 120);
        prop_assert!((ev.scale() * scale - 1.0).abs() < 1e-9);
        prop_assert!(ev.ape.max < 1e-9 * (1.0 + t.iter().map(|x| x.abs()).sum::<f64>()));
        prop_assert!(ev.ape_rotation_deg.max < 1e-6);
        prop_assert!(ev.rpe.translation.max < 1e-9);
        let metres = EvalSettings { rpe: RpeSettings { delta: 1.0, unit: DeltaUnit::Metres, all_pairs: true, ..RpeSettings::default() }, ..settings };
        let ev = evaluate(&gt, &est, &metres).expect("evaluated");
        prop_assert!(ev.rpe.pairs > 50);
        prop_assert!(ev.rpe.translation.max < 1e-9);
    }
}

#[test]
fn pictures_are_written() {
    let gt = helix(200);
    let est = Trajectory::stamped(
        gt.stamps.clone().expect("stamps"),
        gt.poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Se3::new(
                    p.rotation,
                    p.translation + Vector3::new(0.0, 0.01 * (i as f64).sin(), 0.0),
                )
            })
            .collect(),
    )
    .expect("stamps");
    let ev = evaluate(&gt, &est, &EvalSettings::default()).expect("evaluated");
    let png = scratch("evaluation.png");
    slam_eval::plot::write_plot(&ev, &png).expect("png");
    let img = image::open(&png).expect("decodes");
    assert_eq!((img.width(), img.height()), (1600, 720));
    let svg = scratch("evaluation.svg");
    slam_eval::plot::write_plot(&ev, &svg).expect("svg");
    assert!(
        std::fs::read_to_string(&svg)
            .expect("text")
            .contains("<svg")
    );
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn real_euroc_ground_truth_aligns_onto_itself() {
    let csv = PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR"))
        .join("euroc/V1_02_medium_imu_gt/mav0/gt0/data.csv");
    let format = TrajectoryFormat::guess(&csv).expect("guessed");
    assert_eq!(format, TrajectoryFormat::Euroc);
    let gt = Trajectory::read(&csv, format).expect("read");
    assert_eq!(gt.len(), 3340);
    // A monocular-like copy: rotated, shifted, scaled by 0.5, clock 2 s late, every 3rd pose,
    // written as TUM and read back.
    let r = So3::exp(&Vector3::new(0.2, -0.1, 1.0));
    let stamps = gt.stamps.as_ref().expect("stamps");
    let (s, p): (Vec<f64>, Vec<Se3>) = stamps
        .iter()
        .zip(&gt.poses)
        .step_by(3)
        .map(|(t, x)| {
            let pose = Se3::new(
                r.compose(&x.rotation),
                r.act(&x.translation) * 0.5 + Vector3::new(1.0, 2.0, 3.0),
            );
            (t + 2.0, pose)
        })
        .unzip();
    let path = scratch("v1_02_copy.txt");
    Trajectory::stamped(s, p)
        .expect("stamps")
        .write(&path, TrajectoryFormat::Tum)
        .expect("written");
    let est = Trajectory::read(&path, TrajectoryFormat::Tum).expect("read");
    let settings = EvalSettings {
        align: Alignment::Sim3,
        offset: -2.0,
        ..EvalSettings::default()
    };
    let ev = evaluate(&gt, &est, &settings).expect("evaluated");
    assert_eq!(ev.pairs, est.len());
    assert!((ev.scale() - 2.0).abs() < 1e-9, "{}", ev.scale());
    assert!(
        ev.ape.max < 1e-6 && ev.rpe.translation.max < 1e-6,
        "{:?}",
        ev.ape
    );
}

#[test]
fn files_evaluate_as_their_trajectories_do() {
    let reference = helix(80);
    let mut estimate = reference.clone();
    estimate.poses.iter_mut().enumerate().for_each(|(i, p)| {
        let offset = Vector3::new(0.01 * (i % 3) as f64, 0.0, 0.0);
        *p = p.compose(&Se3::new(So3::identity(), offset));
    });
    let (est_path, gt_path) = (scratch("files_est.txt"), scratch("files_gt.csv"));
    estimate
        .write(&est_path, TrajectoryFormat::Tum)
        .expect("writes");
    reference
        .write(&gt_path, TrajectoryFormat::Euroc)
        .expect("writes");
    let settings = EvalSettings::default();
    // the estimate's format guessed, the reference's given
    let report = slam_eval::evaluate_files(
        (&est_path, None),
        (&gt_path, Some(TrajectoryFormat::Euroc)),
        &settings,
    )
    .expect("evaluates");
    let direct = evaluate(
        &Trajectory::read(&gt_path, TrajectoryFormat::Euroc).expect("reads"),
        &Trajectory::read(&est_path, TrajectoryFormat::Tum).expect("reads"),
        &settings,
    )
    .expect("evaluates");
    assert_eq!(report.evaluation, direct);
    assert_eq!((report.estimate_poses, report.reference_poses), (80, 80));
    let text = report.to_string();
    assert!(text.starts_with("80 of 80 estimated poses associated with 80 reference poses"));
    #[cfg(feature = "serde")]
    {
        let json = serde_json::to_value(&report).expect("serializes");
        assert_eq!(json["pairs"], 80);
        assert_eq!(json["ape"]["rmse"], direct.ape.rmse);
        assert_eq!(json["rpe_pairs"], direct.rpe.pairs);
        assert!(json["timing_ms"]["read"].is_number() && json["timing_ms"]["evaluate"].is_number());
    }
    let missing =
        slam_eval::evaluate_files((&scratch("none.txt"), None), (&gt_path, None), &settings);
    assert!(matches!(missing, Err(slam_eval::Error::Dataset(_))));
}

#[test]
fn delta_units_parse_as_evo_names_them() {
    assert_eq!("frames".parse::<DeltaUnit>(), Ok(DeltaUnit::Frames));
    assert_eq!("f".parse::<DeltaUnit>(), Ok(DeltaUnit::Frames));
    for metres in ["m", "metres", "meters"] {
        assert_eq!(metres.parse::<DeltaUnit>(), Ok(DeltaUnit::Metres));
    }
    assert!("seconds".parse::<DeltaUnit>().is_err());
}
