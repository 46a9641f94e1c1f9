//! KITTI odometry folders: both layouts and both `calib.txt` spellings on folders the test
//! writes, broken copies of them, and (ignored without `SLAM_DATA_DIR`) the shared real clip.

use std::path::{Path, PathBuf};

use slam_camera::CameraModel;
use slam_dataset::{Error, Kitti};

const P0: &str =
    "7.188560e+02 0.0 6.071928e+02 0.0 0.0 7.188560e+02 1.852157e+02 0.0 0.0 0.0 1.0 0.0";
const P1: &str =
    "7.188560e+02 0.0 6.071928e+02 -3.861448e+02 0.0 7.188560e+02 1.852157e+02 0.0 0.0 0.0 1.0 0.0";

mod common;

use common::real_data;

fn scratch(name: &str) -> PathBuf {
    common::scratch(Path::new("kitti").join(name))
}

/// Asserts that opening `dir` fails on a file with `found` rows for `frames` frames.
fn assert_frame_count(dir: &Path, found: usize, frames: usize) {
    let result = Kitti::open(dir);
    assert!(
        matches!(result, Err(Error::FrameCount { found: f, frames: n, .. }) if f == found && n == frames),
        "{result:?}"
    );
}

/// A sequence of `n` 64x32 pairs in `image_0`/`image_1` (or `image_l`/`image_r`).
fn write_sequence(dir: &Path, n: usize, folders: (&str, &str), labelled: bool) {
    for folder in [folders.0, folders.1] {
        std::fs::create_dir_all(dir.join(folder)).expect("dir");
        for i in 0..n {
            let image = image::GrayImage::from_fn(64, 32, |x, y| {
                image::Luma([(x * 3 + y + i as u32) as u8])
            });
            image
                .save(dir.join(folder).join(format!("{i:06}.png")))
                .expect("png");
        }
    }
    let calib = if labelled {
        format!("P0: {P0}\nP1: {P1}\nP2: {P0}\nP3: {P1}\nTr: {P0}\n")
    } else {
        format!("{P0}\n{P1}\n")
    };
    std::fs::write(dir.join("calib.txt"), calib).expect("calib");
}

#[test]
fn reads_both_layouts_with_and_without_times_and_poses() {
    let dir = scratch("standard");
    write_sequence(&dir, 4, ("image_0", "image_1"), true);
    std::fs::write(
        dir.join("times.txt"),
        "0.0\n1.036e-01\n2.072e-01\n3.108e-01\n",
    )
    .expect("times");
    let pose = |x: f64| format!("1 0 0 {x} 0 1 0 0 0 0 1 {}\n", 2.0 * x);
    let poses: String = (0..4).map(|i| pose(i as f64)).collect();
    std::fs::write(dir.join("poses.txt"), poses).expect("poses");
    let seq = Kitti::open(&dir).expect("opens");
    assert_eq!(seq.stereo.len(), 4);
    assert_eq!(seq.stereo[1].stamp_ns, 103_600_000);
    assert!(seq.stereo[3].right.ends_with("image_1/000003.png"));
    let k = seq.calibration.left.camera.pinhole();
    assert_eq!(
        [k.fx, k.fy, k.cx, k.cy],
        [718.856, 718.856, 607.1928, 185.2157]
    );
    assert_eq!(seq.calibration.left.resolution, (64, 32));
    assert!((seq.calibration.baseline - 386.1448 / 718.856).abs() < 1e-15);
    assert!((seq.calibration.bf() - 386.1448).abs() < 1e-9);
    // no distortion: a pixel unprojects to the ideal pinhole ray
    let ray = seq
        .calibration
        .left
        .camera
        .unproject(&nalgebra::Vector2::new(607.1928 + 71.8856, 185.2157))
        .expect("ray");
    assert!((ray - nalgebra::Vector3::new(0.1, 0.0, 1.0)).norm() < 1e-12);
    let gt = seq.ground_truth.as_ref().expect("poses.txt");
    let stamps = gt.stamps.as_deref().expect("stamped");
    for (t, want) in stamps.iter().zip([0.0, 0.1036, 0.2072, 0.3108]) {
        assert!((t - want).abs() < 1e-12, "{t} {want}");
    }
    assert_eq!(
        gt.poses[3].translation,
        nalgebra::Vector3::new(3.0, 0.0, 6.0)
    );
    let (left, right) = seq.stereo[2].load().expect("pair");
    assert_eq!(left.dimensions(), (64, 32));
    assert_eq!(right.get_pixel(1, 0).0[0], 5);

    let dir = scratch("clip");
    write_sequence(&dir, 3, ("image_l", "image_r"), false);
    let seq = Kitti::open(&dir).expect("opens");
    let stamps: Vec<i64> = seq.stereo.iter().map(|f| f.stamp_ns).collect();
    assert_eq!(
        stamps,
        vec![0, 100_000_000, 200_000_000],
        "10 Hz without times.txt"
    );
    assert!(seq.ground_truth.is_none());
    assert_eq!(seq.calibration.left.rate_hz, 10.0);
}

#[test]
fn broken_sequences_are_errors_naming_the_file() {
    let dir = scratch("broken");
    write_sequence(&dir, 3, ("image_0", "image_1"), true);
    std::fs::remove_file(dir.join("image_1/000002.png")).expect("removed");
    let seq = Kitti::open(&dir).expect("opens without one right image");
    assert!(
        matches!(seq.stereo[2].load(), Err(Error::Missing { path, .. }) if path.ends_with("image_1/000002.png"))
    );

    let dir = scratch("times");
    write_sequence(&dir, 3, ("image_0", "image_1"), true);
    std::fs::write(dir.join("times.txt"), "0.0\n0.1\n").expect("times");
    assert_frame_count(&dir, 2, 3);
    std::fs::write(dir.join("times.txt"), "0.0\n0.2\n0.1\n").expect("times");
    assert!(matches!(
        Kitti::open(&dir),
        Err(Error::NonMonotonic { line: 3, .. })
    ));
    std::fs::remove_file(dir.join("times.txt")).expect("removed");
    std::fs::write(dir.join("poses.txt"), "1 0 0 0 0 1 0 0 0 0 1 0\n").expect("poses");
    assert_frame_count(&dir, 1, 3);
    std::fs::remove_file(dir.join("poses.txt")).expect("removed");

    std::fs::write(dir.join("calib.txt"), format!("P0: {P0}\n")).expect("calib");
    assert!(
        matches!(Kitti::open(&dir), Err(Error::Parse { message, .. }) if message.contains("P1"))
    );
    std::fs::write(dir.join("calib.txt"), format!("P0: {P0}\nP1: {P0}\n")).expect("calib");
    assert!(
        matches!(Kitti::open(&dir), Err(Error::Parse { line: 2, message, .. }) if message.contains("baseline"))
    );
    std::fs::write(dir.join("calib.txt"), format!("P0: {P0}\nP1: 1 2 3\n")).expect("calib");
    assert!(matches!(
        Kitti::open(&dir),
        Err(Error::Parse { line: 2, .. })
    ));
    std::fs::write(
        dir.join("calib.txt"),
        format!("P0: NaN {}\nP1: {P1}\n", &P0[13..]),
    )
    .expect("calib");
    assert!(matches!(
        Kitti::open(&dir),
        Err(Error::Parse { line: 1, .. })
    ));

    let empty = scratch("empty");
    assert!(matches!(Kitti::open(&empty), Err(Error::Missing { .. })));
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn reads_the_real_clip() {
    let dir = real_data("kitti/stereo_clip_a");
    let seq = Kitti::open(dir).expect("opens");
    assert_eq!(seq.stereo.len(), 51);
    assert_eq!(seq.calibration.left.resolution, (1241, 376));
    assert!((seq.calibration.baseline - 0.5372).abs() < 1e-4);
    let gt = seq.ground_truth.as_ref().expect("poses.txt");
    assert_eq!(gt.len(), 51);
    // about 52 m of driving, mostly forward (+z of the first camera)
    let end = gt.poses[50].translation;
    let length: f64 = gt
        .poses
        .windows(2)
        .map(|w| (w[1].translation - w[0].translation).norm())
        .sum();
    assert!((50.0..54.0).contains(&length), "{length}");
    assert!(end.z > 15.0, "{end}");
    let (left, right) = seq.stereo[50].load().expect("last pair");
    assert_eq!(left.dimensions(), (1241, 376));
    assert_eq!(right.dimensions(), (1241, 376));
}
