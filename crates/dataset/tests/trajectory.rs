//! Trajectory files: round trips, format guessing, errors naming the line, and repeated stamps
//! (kept, as evo keeps them) against decreasing ones (an error).

use std::path::PathBuf;

use nalgebra::Vector6;
use slam_dataset::{Error, Trajectory, TrajectoryFormat};
use slam_optim::lie::{LieGroup, Se3};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("trajectory");
    std::fs::create_dir_all(&dir).expect("dir");
    dir.join(name)
}

/// A wavy path with turning orientation, `n` poses at 20 Hz.
fn wavy(n: usize) -> Trajectory {
    let stamps: Vec<f64> = (0..n).map(|i| 1000.0 + i as f64 * 0.05).collect();
    let poses = (0..n)
        .map(|i| {
            let t = i as f64 * 0.05;
            Se3::exp(&Vector6::new(
                0.3 * t.sin(),
                0.2 * t,
                0.7 * t,
                2.0 * t.cos(),
                t.sin(),
                0.1 * t,
            ))
        })
        .collect();
    Trajectory::stamped(stamps, poses).expect("increasing stamps")
}

#[test]
fn files_round_trip_and_are_recognised() {
    let traj = wavy(50);
    for (format, name) in [
        (TrajectoryFormat::Tum, "wavy.txt"),
        (TrajectoryFormat::Euroc, "wavy.csv"),
        (TrajectoryFormat::Kitti, "wavy.kitti"),
    ] {
        let path = scratch(name);
        traj.write(&path, format).expect("written");
        assert_eq!(TrajectoryFormat::guess(&path).expect("guessed"), format);
        let back = Trajectory::read(&path, format).expect("read");
        assert_eq!(back.len(), traj.len());
        match (format, &back.stamps, &traj.stamps) {
            (TrajectoryFormat::Kitti, None, _) => {}
            (TrajectoryFormat::Tum, Some(a), Some(b)) => assert_eq!(a, b),
            (TrajectoryFormat::Euroc, Some(a), Some(b)) => {
                assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9));
            }
            other => panic!("unexpected stamps {other:?}"),
        }
        for (a, b) in back.poses.iter().zip(&traj.poses) {
            assert!((a.translation - b.translation).norm() < 1e-12);
            assert!(a.rotation.between(&b.rotation).angle() < 1e-12);
        }
    }
}

#[test]
fn malformed_files_name_the_line() {
    let cases = [
        (
            "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n",
            2,
            "expected 8 fields",
        ),
        (
            "# c\n1.0 0 0 0 0 0 0 1\n2.0 x 0 0 0 0 0 1\n",
            3,
            "not a number",
        ),
        ("1.0 0 0 0 0 0 0 1\n2.0 NaN 0 0 0 0 0 1\n", 2, "not finite"),
        ("1.0 0 0 0 0 0 0 0\n", 1, "zero quaternion"),
    ];
    for (text, want_line, want) in cases {
        let path = scratch("bad.txt");
        std::fs::write(&path, text).expect("written");
        match Trajectory::read(&path, TrajectoryFormat::Tum) {
            Err(Error::Parse { line, message, .. }) => {
                assert_eq!(line, want_line, "{text}");
                assert!(message.contains(want), "{message}");
            }
            other => panic!("{text}: expected a parse error, got {other:?}"),
        }
    }
    let path = scratch("backwards.txt");
    std::fs::write(&path, "2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n").expect("written");
    assert!(matches!(
        Trajectory::read(&path, TrajectoryFormat::Tum),
        Err(Error::NonMonotonic { line: 2, .. })
    ));
    let empty = scratch("empty.txt");
    std::fs::write(&empty, "").expect("written");
    let t = Trajectory::read(&empty, TrajectoryFormat::Tum).expect("empty is fine");
    assert!(t.is_empty());
    assert!(TrajectoryFormat::guess(&empty).is_err());
}

#[test]
fn repeated_stamps_are_kept_and_decreasing_ones_refused() {
    let path = scratch("repeated.txt");
    std::fs::write(
        &path,
        "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n2.0 2 0 0 0 0 0 1\n3.0 3 0 0 0 0 0 1\n",
    )
    .expect("written");
    let t = Trajectory::read(&path, TrajectoryFormat::Tum).expect("a repeated stamp is fine");
    assert_eq!(t.stamps.as_deref(), Some(&[1.0, 2.0, 2.0, 3.0][..]));
    assert_eq!(t.poses[2].translation.x, 2.0);
    let csv = scratch("repeated.csv");
    t.write(&csv, TrajectoryFormat::Euroc).expect("written");
    assert_eq!(
        Trajectory::read(&csv, TrajectoryFormat::Euroc)
            .expect("read back")
            .stamps,
        t.stamps
    );
    std::fs::write(
        &path,
        "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n1.5 0 0 0 0 0 0 1\n",
    )
    .expect("written");
    match Trajectory::read(&path, TrajectoryFormat::Tum) {
        Err(Error::NonMonotonic { line, allowed, .. }) => {
            assert_eq!(line, 3);
            assert_eq!(allowed, "not before");
        }
        other => panic!("expected a decreasing stamp to be an error, got {other:?}"),
    }
    assert!(Trajectory::stamped(vec![0.0, 1.0, 1.0], vec![Se3::identity(); 3]).is_some());
    assert!(Trajectory::stamped(vec![0.0, 1.0, 0.5], vec![Se3::identity(); 3]).is_none());
}

/// Ground truths exported as camera poses write EuRoC's nanosecond stamps with a decimal
/// fraction (`V101_GT_leftcam.txt`): the guess says EuRoC, the stamps read to the nanosecond,
/// and a stamp that is no number is refused with its line and value.
#[test]
fn euroc_stamps_with_a_decimal_fraction_read_to_the_nanosecond() {
    let path = scratch("leftcam.txt");
    let text = "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n\
        1403715274312143104.0000000000,0.86,2.20,0.92,0.4259596512,0.6262011737,-0.5441421096,0.361026079545\n\
        1403715274362142976.6000000000,0.87,2.21,0.93,0.4259403229,0.6261063148,-0.5441748130,0.361164085649\n";
    std::fs::write(&path, text).expect("written");
    assert_eq!(
        TrajectoryFormat::guess(&path).expect("guessed"),
        TrajectoryFormat::Euroc
    );
    let traj = Trajectory::read(&path, TrajectoryFormat::Euroc).expect("read");
    let stamps = traj.stamps.expect("stamped");
    assert_eq!(
        stamps,
        [
            1403715274312143104_i64 as f64 / 1e9,
            1403715274362142977_i64 as f64 / 1e9
        ]
    );
    assert!((traj.poses[0].translation.x - 0.86).abs() < 1e-12);
    let truth = slam_dataset::euroc::GroundTruth::read(&path).expect("read as a ground truth");
    assert_eq!(truth.states[1].stamp_ns, 1403715274362142977);
    assert!(truth.states[0].rotation.is_some() && truth.states[0].gyro_bias.is_none());

    std::fs::write(&path, "1403715274312143104.00x,0,0,0,1,0,0,0\n").expect("written");
    match Trajectory::read(&path, TrajectoryFormat::Euroc) {
        Err(Error::Parse { line, message, .. }) => {
            assert_eq!(line, 1);
            assert!(message.contains("1403715274312143104.00x"), "{message}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
}
