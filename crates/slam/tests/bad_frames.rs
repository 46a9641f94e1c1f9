//! Bad frames in the middle of a sequence on disk (written by slam-sim): a corrupt PNG, a
//! missing image, a 16-bit image, an image of the wrong size, a depth image without depth, and
//! a bad row of the IMU record (the EuRoC sequence runs stereo-inertial).
//! The run goes on to the end, tracks the other frames as it does on the intact sequence,
//! and counts and names each skipped frame. The same on a copy of the real KITTI clip (ignored
//! without `SLAM_DATA_DIR`).

use std::path::{Path, PathBuf};

use slam::{Cameras, RgbdCalibration, Run, RunSettings, Sequence, run};
use slam_dataset::{Euroc, Kitti, TumRgbd};
use slam_sim::{Scenario, Simulation, writer};

/// A fresh folder with the `preset` scenario written in its dataset layout.
fn written(name: &str, preset: &str, seconds: f64) -> (PathBuf, Simulation) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    let scenario = Scenario::preset(preset, seconds, 1).expect("preset");
    let sim = Simulation::new(&scenario).expect("simulation");
    writer::write(&sim, &dir, &mut |_, _| {}).expect("written");
    (dir, sim)
}

fn run_on(sequence: &Sequence, rgbd: Option<RgbdCalibration>) -> Run {
    let settings = RunSettings {
        deterministic: true,
        rgbd,
        ..RunSettings::default()
    };
    let mut seen = 0;
    let run = run("bad frames".into(), sequence, &settings, |_, _| seen += 1).expect("runs");
    assert_eq!(seen, sequence.len(), "every frame reported to the caller");
    run
}

/// Asserts that `broken` skipped exactly the frames `bad` (with their reasons naming
/// `names`), tracked every other frame the intact run tracked, and kept a pose up to the
/// sequence's end.
fn assert_went_on(intact: &Run, broken: &Run, bad: &[usize], names: &[&str]) {
    let (ok, report) = (&intact.report, &broken.report);
    eprintln!("intact: {ok}\nbroken: {report}");
    assert_eq!(report.frames, ok.frames, "every frame counted");
    assert_eq!(report.skipped_frames, bad.len());
    let skipped: Vec<usize> = report.skipped.iter().map(|s| s.index).collect();
    assert_eq!(skipped, bad);
    for (s, name) in report.skipped.iter().zip(names) {
        assert!(s.reason.contains(name), "{s} does not name {name}");
    }
    assert_eq!(report.lost, 0);
    assert!(
        report.tracked + bad.len() >= ok.tracked,
        "tracked {} of {} frames, intact {}",
        report.tracked,
        report.frames,
        ok.tracked
    );
    let last = |run: &Run| {
        run.trajectory
            .stamps
            .as_ref()
            .and_then(|s| s.last().copied())
    };
    assert_eq!(last(broken), last(intact), "tracked to the end");
    assert_eq!(broken.trajectory.len() + bad.len(), intact.trajectory.len());
}

/// The path of `image` (a file name) of camera `cam` of the EuRoC folder `mav0`.
fn euroc_image(mav0: &Path, cam: &str, index: usize) -> PathBuf {
    let listing = std::fs::read_to_string(mav0.join(cam).join("data.csv")).expect("listing");
    let row = listing
        .lines()
        .filter(|l| !l.starts_with('#'))
        .nth(index)
        .expect("row");
    mav0.join(cam)
        .join("data")
        .join(row.split(',').nth(1).expect("file name").trim())
}

#[test]
fn a_corrupt_and_a_missing_image_are_skipped_and_the_run_goes_on() {
    let (dir, _) = written("bad_frames_euroc", "indoor-easy", 4.0);
    let open = || Sequence::Euroc(Box::new(Euroc::open(&dir).expect("opens")));
    let intact = run_on(&open(), None);
    assert!(intact.report.tracked > 70, "{}", intact.report);

    let mav0 = dir.join("mav0");
    let corrupt = euroc_image(&mav0, "cam0", 30);
    let bytes = std::fs::read(&corrupt).expect("png");
    std::fs::write(&corrupt, &bytes[..bytes.len() / 3]).expect("truncated");
    let missing = euroc_image(&mav0, "cam1", 50);
    std::fs::remove_file(&missing).expect("removed");
    // And a row of the IMU record with a value that is not a number.
    let imu = mav0.join("imu0/data.csv");
    let record = std::fs::read_to_string(&imu).expect("imu csv");
    let mut rows: Vec<String> = record.lines().map(str::to_string).collect();
    let stamp = rows[300].split(',').next().expect("stamp").to_string();
    rows[300] = format!("{stamp},0.1,0.2,#,0,0,9.8");
    std::fs::write(&imu, rows.join("\n") + "\n").expect("written");
    let broken = run_on(&open(), None);
    let names = [corrupt.display().to_string(), missing.display().to_string()];
    assert_went_on(&intact, &broken, &[30, 50], &[&names[0], &names[1]]);
    assert_eq!(intact.report.skipped_imu_samples, Some(0));
    assert_eq!(broken.report.skipped_imu_samples, Some(1));
    let summary = broken.report.to_string();
    assert!(summary.contains("skipped 2 frames"), "{summary}");
    let row = format!(
        "skipped 1 IMU samples (bad input):\n  {}:301:",
        imu.display()
    );
    assert!(
        summary.contains(&row) && summary.contains("\"#\""),
        "{summary}"
    );
}

#[test]
fn rgbd_frames_of_the_wrong_size_depth_or_sample_depth_are_skipped() {
    let (dir, sim) = written("bad_frames_tum", "rgbd-easy", 3.0);
    let Cameras::Rgbd { camera, .. } = Sequence::Simulated(Box::new(sim))
        .rig(None)
        .expect("rig")
        .cameras
    else {
        panic!("an RGB-D scenario")
    };
    let calibration = Some(RgbdCalibration {
        camera: camera.camera,
        bf: 40.0,
        depth: Default::default(),
    });
    let open = || Sequence::tum(TumRgbd::open(&dir).expect("opens"));
    let intact = run_on(&open(), calibration);
    assert!(intact.report.tracked > 50, "{}", intact.report);

    let seq = TumRgbd::open(&dir).expect("opens");
    let (w, h) = camera.resolution;
    // Frame 20: depth all zero. Frame 35: a colour image of half the size. Frame 60: a
    // 16-bit colour image where 8-bit is expected.
    image::ImageBuffer::<image::Luma<u16>, _>::new(w, h)
        .save(&seq.depth[20].path)
        .expect("png");
    image::RgbImage::new(w / 2, h / 2)
        .save(&seq.rgb[35].path)
        .expect("png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_pixel(w, h, image::Luma([30_000]))
        .save(&seq.rgb[60].path)
        .expect("png");
    let broken = run_on(&open(), calibration);
    let depth = seq.depth[20].path.display().to_string();
    let small = format!("{}x{}", w / 2, h / 2);
    assert_went_on(&intact, &broken, &[20, 35, 60], &[&depth, &small, "L16"]);
}

/// Copies the files of `from` (and of its folders, one level down) into `to`.
fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("dir");
    for entry in std::fs::read_dir(from).expect("readable") {
        let path = entry.expect("entry").path();
        let target = to.join(path.file_name().expect("name"));
        if path.is_dir() {
            copy_folder(&path, &target);
        } else {
            std::fs::copy(&path, &target).expect("copied");
        }
    }
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn real_kitti_clip_with_a_corrupt_and_a_missing_image_runs_to_the_end() {
    let real = PathBuf::from(std::env::var("SLAM_DATA_DIR").expect("SLAM_DATA_DIR"))
        .join("kitti/stereo_clip_a");
    let intact = run_on(
        &Sequence::Kitti(Box::new(Kitti::open(&real).expect("opens"))),
        None,
    );
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bad_frames_kitti");
    let _ = std::fs::remove_dir_all(&dir);
    copy_folder(&real, &dir);
    let copy = Kitti::open(&dir).expect("opens");
    let (corrupt, missing) = (&copy.stereo[20].left, &copy.stereo[35].right);
    let bytes = std::fs::read(corrupt).expect("png");
    std::fs::write(corrupt, &bytes[..bytes.len() / 2]).expect("truncated");
    std::fs::remove_file(missing).expect("removed");
    let broken = run_on(&Sequence::Kitti(Box::new(copy.clone())), None);
    let names = [corrupt.display().to_string(), missing.display().to_string()];
    assert_went_on(&intact, &broken, &[20, 35], &[&names[0], &names[1]]);
}
