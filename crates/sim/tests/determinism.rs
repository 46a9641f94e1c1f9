//! The same scenario and seed give the same files, byte for byte.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use slam_sim::{Scenario, Simulation, writer};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slam-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Every file under `dir` (relative path -> bytes).
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

fn write(name: &str, seconds: f64, seed: u64, tag: &str) -> BTreeMap<PathBuf, Vec<u8>> {
    let dir = scratch(&format!("{name}-{seed}-{tag}"));
    let sim = Simulation::new(&Scenario::preset(name, seconds, seed).unwrap()).unwrap();
    let mut calls = 0;
    let summary = writer::write(&sim, &dir, &mut |done, total| {
        calls += 1;
        assert!(done <= total);
    })
    .unwrap();
    assert_eq!(calls, summary.frames);
    let f = files(&dir);
    assert_eq!(
        f.values().map(|b| b.len() as u64).sum::<u64>(),
        summary.bytes
    );
    std::fs::remove_dir_all(&dir).unwrap();
    f
}

#[test]
fn euroc_output_is_identical_per_seed() {
    let a = write("outdoor-gps", 0.5, 7, "a");
    let b = write("outdoor-gps", 0.5, 7, "b");
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    assert!(a == b, "same seed, different bytes");
    for expected in [
        "mav0/cam0/data.csv",
        "mav0/cam1/sensor.yaml",
        "mav0/imu0/data.csv",
        "mav0/state_groundtruth_estimate0/data.csv",
        "mav0/gnss0/data.csv",
    ] {
        assert!(a.contains_key(Path::new(expected)), "{expected} missing");
    }
    let pngs = a
        .keys()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .count();
    assert_eq!(pngs, 2 * 10);
    let imu = String::from_utf8(a[Path::new("mav0/imu0/data.csv")].clone()).unwrap();
    assert_eq!(imu.lines().count(), 1 + 100);
    let c = write("outdoor-gps", 0.5, 8, "c");
    let first = |m: &BTreeMap<PathBuf, Vec<u8>>| {
        m.iter()
            .find(|(p, _)| p.starts_with("mav0/cam0/data/"))
            .map(|(_, b)| b.clone())
    };
    assert_ne!(first(&a), first(&c), "another seed, another world");
}

#[test]
fn tum_output_is_identical_per_seed_and_depth_reads_back() {
    let a = write("rgbd-easy", 0.2, 3, "a");
    let b = write("rgbd-easy", 0.2, 3, "b");
    assert!(a == b, "same seed, different bytes");
    assert_eq!(a.keys().filter(|p| p.starts_with("depth")).count(), 6);
    // The 16-bit depth PNG decodes to round(z · 5000) of the simulation's depth.
    let sim = Simulation::new(&Scenario::preset("rgbd-easy", 0.2, 3).unwrap()).unwrap();
    let frame = sim.frame(0).unwrap();
    let name = a.keys().filter(|p| p.starts_with("depth")).min().unwrap();
    let img = image::load_from_memory(&a[name]).unwrap().into_luma16();
    assert_eq!((img.width(), img.height()), (640, 480));
    for (px, &z) in img.pixels().zip(&frame.depths[0]) {
        assert_eq!(px.0[0], (z as f64 * writer::DEPTH_SCALE).round() as u16);
    }
    let gt = String::from_utf8(a[Path::new("groundtruth.txt")].clone()).unwrap();
    assert_eq!(gt.lines().filter(|l| !l.starts_with('#')).count(), 40);
}

#[test]
fn frames_do_not_depend_on_the_number_of_threads() {
    // Motion blur, exposure change and noise included.
    let sim = Simulation::new(&Scenario::preset("indoor-difficult", 1.0, 5).unwrap()).unwrap();
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let one = pool(1).install(|| sim.frame(7).unwrap());
    let three = pool(3).install(|| sim.frame(7).unwrap());
    assert!(one == three, "1 thread vs 3 threads");
}

#[test]
fn write_preset_writes_what_the_writer_writes_and_reports_it() {
    let by_writer = write("rgbd-easy", 0.3, 2, "writer");
    let dir = scratch("rgbd-easy-2-preset");
    let report = writer::write_preset("rgbd-easy", 0.3, 2, &dir, &mut |_, _| {}).unwrap();
    assert!(files(&dir) == by_writer, "write_preset wrote other bytes");
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(
        (report.scenario.as_str(), report.seconds, report.seed),
        ("rgbd-easy", 0.3, 2)
    );
    assert_eq!(
        report.summary.bytes,
        by_writer.values().map(|b| b.len() as u64).sum::<u64>()
    );
    assert!(report.setup_seconds <= report.total_seconds);
    assert!(
        report
            .to_string()
            .starts_with("rgbd-easy: 0.3 s, seed 2 -> ")
    );
    assert!(writer::write_preset("no-such-preset", 1.0, 0, &dir, &mut |_, _| {}).is_err());
}

#[test]
fn presets_list_every_scenario_once() {
    let text = writer::Presets.to_string();
    let names: Vec<&str> = text
        .lines()
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    assert_eq!(names, Scenario::names());
}
