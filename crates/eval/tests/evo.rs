//! Agreement with evo 1.38 on the trajectories of `tools/fixtures/slam` (written and evaluated
//! by `make_fixtures.py`): the same number of associated poses, the same alignment scale, and
//! APE / RPE statistics equal to 1e-6 (metres, degrees).

use std::path::PathBuf;

use serde_json::Value;
use slam_dataset::{Trajectory, TrajectoryFormat};
use slam_eval::{Alignment, DeltaUnit, EvalSettings, RpeSettings, Statistics, evaluate};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/fixtures/slam")
}

fn read(case: &Value, which: &str) -> Trajectory {
    let name = case[which].as_str().expect("file name");
    let format: TrajectoryFormat = case[format!("{which}_format")]
        .as_str()
        .expect("format")
        .parse()
        .expect("known format");
    let path = fixtures().join(name);
    assert_eq!(
        TrajectoryFormat::guess(&path).expect("guessable"),
        format,
        "{name}"
    );
    Trajectory::read(&path, format).expect("readable fixture")
}

/// Asserts agreement to 1e-6 and returns the largest difference.
fn assert_stats(ours: &Statistics, evo: &Value, what: &str) -> f64 {
    let mut worst = 0.0f64;
    for (key, value) in [
        ("rmse", ours.rmse),
        ("mean", ours.mean),
        ("median", ours.median),
        ("std", ours.std),
        ("min", ours.min),
        ("max", ours.max),
    ] {
        let want = evo[key].as_f64().expect("number");
        assert!(
            (value - want).abs() <= 1e-6,
            "{what} {key}: ours {value}, evo {want}"
        );
        worst = worst.max((value - want).abs());
    }
    worst
}

#[test]
fn numbers_match_evo() {
    let text = std::fs::read_to_string(fixtures().join("evo.json")).expect("evo.json");
    let doc: Value = serde_json::from_str(&text).expect("json");
    let cases = doc["cases"].as_array().expect("cases");
    assert!(cases.len() >= 10);
    let mut worst = 0.0f64;
    for case in cases {
        let name = case["name"].as_str().expect("name");
        let gt = read(case, "gt");
        let est = read(case, "est");
        let align: Alignment = case["align"]
            .as_str()
            .expect("align")
            .parse()
            .expect("alignment");
        let base = EvalSettings {
            max_diff: case["max_diff"].as_f64().unwrap_or(0.01),
            offset: case["offset"].as_f64().unwrap_or(0.0),
            align,
            align_first: case["align_first"].as_u64().map(|n| n as usize),
            rpe: RpeSettings::default(),
        };
        for rpe in case["rpe"].as_array().expect("rpe") {
            let settings = EvalSettings {
                rpe: RpeSettings {
                    delta: rpe["delta"].as_f64().expect("delta"),
                    unit: if rpe["unit"] == "m" {
                        DeltaUnit::Metres
                    } else {
                        DeltaUnit::Frames
                    },
                    all_pairs: rpe["all_pairs"].as_bool().expect("all_pairs"),
                    ..RpeSettings::default()
                },
                ..base
            };
            let what = format!("{name} rpe {}", rpe);
            let ev = evaluate(&gt, &est, &settings).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(
                ev.pairs as u64,
                case["pairs"].as_u64().expect("pairs"),
                "{name}"
            );
            if let Some(first) = case["gt_stamps"].as_array() {
                for (ours, evo) in ev.stamps.iter().zip(first) {
                    assert_eq!(*ours, evo.as_f64().expect("stamp"), "{name}");
                }
            }
            let scale = case["scale"].as_f64().expect("scale");
            assert!(
                (ev.scale() - scale).abs() < 1e-9,
                "{name}: scale {} vs {scale}",
                ev.scale()
            );
            let ape = assert_stats(&ev.ape, &case["ape"], &format!("{name} APE"));
            let rot = assert_stats(
                &ev.ape_rotation_deg,
                &case["ape_rotation_deg"],
                &format!("{name} APE rot"),
            );
            assert_eq!(
                ev.rpe.pairs as u64,
                rpe["pairs"].as_u64().expect("pairs"),
                "{what}"
            );
            let rpe_t = assert_stats(&ev.rpe.translation, &rpe["translation"], &what);
            let rpe_r = assert_stats(&ev.rpe.rotation_deg, &rpe["rotation_deg"], &what);
            worst = worst.max(ape).max(rot).max(rpe_t).max(rpe_r);
        }
    }
    println!("largest difference to evo: {worst:e}");
}

/// Trajectories that repeat a stamp (`make_repeated_stamps.py`): read, associated to the same
/// index pairs as evo's `matching_time_indices`, and evaluated to evo's APE.
#[test]
fn repeated_stamps_match_evo() {
    let text = std::fs::read_to_string(fixtures().join("repeated.json")).expect("repeated.json");
    let doc: Value = serde_json::from_str(&text).expect("json");
    let cases = doc["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 4);
    let indices = |case: &Value, key: &str| -> Vec<usize> {
        case[key]
            .as_array()
            .expect("indices")
            .iter()
            .map(|i| i.as_u64().expect("index") as usize)
            .collect()
    };
    for case in cases {
        let open = |which: &str| {
            let path = fixtures().join(case[which].as_str().expect("file name"));
            Trajectory::read(&path, TrajectoryFormat::Tum).expect("repeated stamps are read")
        };
        let (gt, est) = (open("gt"), open("est"));
        let stamps = |t: &Trajectory| t.stamps.clone().expect("stamped");
        let (gt_stamps, est_stamps) = (stamps(&gt), stamps(&est));
        assert!(
            gt_stamps.windows(2).any(|w| w[0] == w[1])
                && est_stamps.windows(2).any(|w| w[0] == w[1]),
            "the fixture repeats stamps in both files"
        );
        let pairs = slam_eval::associate(&gt_stamps, &est_stamps, 0.01, 0.0);
        assert_eq!(pairs.reference, indices(case, "reference_indices"));
        assert_eq!(pairs.estimate, indices(case, "estimate_indices"));
        let align = match case["align"].as_str().expect("align") {
            "se3" => Alignment::Se3,
            _ => Alignment::Sim3,
        };
        let settings = EvalSettings {
            align,
            ..EvalSettings::default()
        };
        let ev = evaluate(&gt, &est, &settings).expect("evaluated");
        assert_eq!(ev.pairs, pairs.reference.len());
        let scale = case["scale"].as_f64().expect("scale");
        assert!((ev.scale() - scale).abs() < 1e-9, "{} {scale}", ev.scale());
        assert_stats(&ev.ape, &case["ape"], "repeated-stamp APE");
    }
}
