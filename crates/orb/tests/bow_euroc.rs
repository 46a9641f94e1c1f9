//! Place recognition on the 95 real EuRoC V1_01 stereo frames with a vocabulary trained on
//! slam-sim renders only (`crates/slam/assets/sim_k10_l4.bin`, made by
//! `tools/fixtures/bow/make_sim_vocabulary.sh`): every image of both cameras is queried
//! against all 189 others. Prints the rank of the same-instant frame of the other camera
//! and the score distribution.

use std::path::{Path, PathBuf};

use slam_orb::bow::{Database, Vocabulary};
use slam_orb::{OrbConfig, OrbExtractor};

fn frames(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    v.sort();
    v
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn sim_trained_vocabulary_recognises_real_euroc_frames() {
    let data = std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR");
    let mav = Path::new(&data).join("euroc/V1_01_easy_head/mav0");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../slam/assets/sim_k10_l4.bin");
    let voc = Vocabulary::load_binary(&fixture).expect("the committed vocabulary");
    let cam0 = frames(&mav.join("cam0/data"));
    let cam1 = frames(&mav.join("cam1/data"));
    assert_eq!((cam0.len(), cam1.len()), (95, 95));
    let n = cam0.len();

    let extractor = OrbExtractor::new(OrbConfig::default()).unwrap();
    let mut db = Database::new(voc.scoring());
    let mut bows = Vec::new();
    // entry i < 95: cam0 frame i; entry 95 + i: cam1 frame i
    for p in cam0.iter().chain(&cam1) {
        let img = image::open(p).unwrap().to_luma8();
        let (bow, fv) = voc.transform(&extractor.extract(&img).descriptors, 4);
        db.add(bow.clone(), fv);
        bows.push(bow);
    }
    let frame_of = |e: u32| e as usize % n;

    let mut near = 0;
    let mut ranks = Vec::new();
    let (mut best, mut others) = (Vec::new(), Vec::new());
    for (i, bow) in bows.iter().enumerate().take(n) {
        let results = db.query_filtered(bow, 0, |e| e as usize != i);
        let top = results[0];
        if frame_of(top.entry).abs_diff(i) <= 10 {
            near += 1;
        }
        let rank = results
            .iter()
            .position(|r| r.entry as usize == n + i)
            .map_or(results.len() + 1, |p| p + 1);
        ranks.push(rank as f64);
        best.push(top.score);
        others.extend(results[1..].iter().map(|r| r.score));
    }
    best.sort_by(f64::total_cmp);
    others.sort_by(f64::total_cmp);
    let mean_rank = ranks.iter().sum::<f64>() / n as f64;
    println!(
        "{} words; best match within ±10 frames for {near}/{n} cam0 frames ({:.1} %)",
        voc.word_count(),
        100.0 * near as f64 / n as f64
    );
    println!(
        "same-instant cam1 frame: mean rank {mean_rank:.1} of {}",
        2 * n - 1
    );
    println!(
        "best-match score min/median/max {:.3}/{:.3}/{:.3}; other scores median {:.3}, 90 % {:.3}",
        best[0],
        quantile(&best, 0.5),
        best[n - 1],
        quantile(&others, 0.5),
        quantile(&others, 0.9)
    );
    assert!(near * 10 >= n * 9, "{near} of {n} within ±10 frames");
}
