//! Hostile text files for every reader of outside data: empty and truncated files, NaN and
//! infinite numbers, wrong column counts, bytes that are not UTF-8, duplicate and decreasing
//! stamps. Each is either an error that names the file, the line and the offending value, or
//! the documented handling (a bad row of an IMU record is dropped and listed; an empty listing
//! is an empty sequence; an image that is missing, corrupt or of the wrong sample depth is an
//! error of that frame's load, naming the image, which a runner skips). None panics.

use std::path::{Path, PathBuf};

use slam_dataset::{Error, Euroc, Kitti, Trajectory, TrajectoryFormat, TumRgbd, gnss, imu};

/// A fresh, empty directory for one test, below the target's temporary directory.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("bad_input")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn write(path: &Path, bytes: impl AsRef<[u8]>) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).expect("dir");
    }
    std::fs::write(path, bytes).expect("written");
}

/// Asserts that `result` is an error naming `path`, `line` and `value`.
#[track_caller]
fn assert_names<T: std::fmt::Debug>(
    result: Result<T, Error>,
    path: &Path,
    line: usize,
    value: &str,
) {
    let message = match result {
        Err(e) => e.to_string(),
        Ok(v) => panic!(
            "{}:{line} with {value:?} was accepted: {v:?}",
            path.display()
        ),
    };
    let place = format!("{}:{line}:", path.display());
    assert!(
        message.contains(&place),
        "{message:?} does not name {place}"
    );
    assert!(
        message.contains(value),
        "{message:?} does not name {value:?}"
    );
}

/// A small gray PNG.
fn png(path: &Path) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).expect("dir");
    }
    image::GrayImage::from_fn(8, 6, |x, y| image::Luma([(x * 20 + y) as u8]))
        .save(path)
        .expect("png");
}

/// A small 16-bit PNG of one value.
fn png16(path: &Path, value: u16) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).expect("dir");
    }
    image::ImageBuffer::<image::Luma<u16>, _>::from_pixel(8, 6, image::Luma([value]))
        .save(path)
        .expect("png");
}

const CAM_HEADER: &str = "#timestamp [ns],filename\n";
const IMU_HEADER: &str = "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";

/// A EuRoC folder of three stereo frames (stamps 100, 200, 300 ns) and four IMU rows.
fn euroc(name: &str) -> PathBuf {
    let mav0 = scratch(name).join("mav0");
    for cam in ["cam0", "cam1"] {
        let mut csv = CAM_HEADER.to_string();
        for stamp in [100, 200, 300] {
            png(&mav0.join(cam).join("data").join(format!("{stamp}.png")));
            csv += &format!("{stamp},{stamp}.png\n");
        }
        write(&mav0.join(cam).join("data.csv"), csv);
    }
    let mut imu = IMU_HEADER.to_string();
    for stamp in [50, 100, 150, 200] {
        imu += &format!("{stamp},0.1,0.2,0.3,0.0,0.0,9.81\n");
    }
    write(&mav0.join("imu0/data.csv"), imu);
    mav0
}

#[test]
fn euroc_camera_listing_is_refused_naming_line_and_value() {
    let mav0 = euroc("euroc_cam");
    let csv = mav0.join("cam0/data.csv");
    let good = "100,100.png\n200,200.png\n";
    for (row, value) in [
        ("30", "found 1"),                // a row cut short (truncated file)
        ("nan,300.png", "\"nan\""),       // not an integer stamp
        ("inf,300.png", "\"inf\""),       // not an integer stamp
        ("300,300.png,extra", "found 3"), // a column too many
        ("200,300.png", "200"),           // a duplicate stamp
        ("150,300.png", "150"),           // a decreasing stamp
    ] {
        write(&csv, format!("{CAM_HEADER}{good}{row}\n"));
        assert_names(Euroc::open(&mav0), &csv, 4, value);
    }
    let mut bytes = format!("{CAM_HEADER}{good}").into_bytes();
    bytes.extend_from_slice(b"300,3\xff0.png\n");
    write(&csv, bytes);
    assert_names(Euroc::open(&mav0), &csv, 4, "0xff");
    // An empty listing is a camera without images: no stereo frames, every cam1 row unpaired.
    write(&csv, "");
    let seq = Euroc::open(&mav0).expect("opens");
    assert!(seq.stereo.is_empty());
    assert_eq!(seq.unpaired.len(), 3);
}

#[test]
fn euroc_imu_rows_that_do_not_parse_are_dropped_and_listed() {
    let mav0 = euroc("euroc_imu");
    let csv = mav0.join("imu0/data.csv");
    let good = "50,0.1,0.2,0.3,0.0,0.0,9.81\n100,0.1,0.2,0.3,0.0,0.0,9.81\n";
    let last = "200,0.1,0.2,0.3,0.0,0.0,9.81\n";
    for (row, value) in [
        ("150,NaN,0.2,0.3,0.0,0.0,9.81", "\"NaN\""),
        ("150,0.1,0.2,0.3,0.0,inf,9.81", "\"inf\""),
        ("150,0.1,0.2,0.3", "found 4"),
        ("150,0.1,0.2,0.3,0.0,0.0,9.81,7", "found 8"),
        ("15x,0.1,0.2,0.3,0.0,0.0,9.81", "\"15x\""),
    ] {
        write(&csv, format!("{IMU_HEADER}{good}{row}\n{last}"));
        let imu = Euroc::open(&mav0).expect("opens").imu.expect("imu0");
        let stamps: Vec<i64> = imu.rows.iter().map(|r| r.stamp_ns).collect();
        assert_eq!(stamps, [50, 100, 200], "{row}");
        assert_eq!(imu.skipped.len(), 1, "{row}");
        let skipped = imu.skipped[0].to_string();
        assert!(
            skipped.contains(&format!("{}:4:", csv.display())) && skipped.contains(value),
            "{skipped}"
        );
    }
    // A row cut short at the end of the file (a truncated write).
    write(&csv, format!("{IMU_HEADER}{good}150,0.1,0."));
    let imu = Euroc::open(&mav0).expect("opens").imu.expect("imu0");
    assert_eq!((imu.rows.len(), imu.skipped.len()), (2, 1));
    // Stamps out of order refuse the record: the time base itself is broken.
    for (row, value) in [("100", "100"), ("70", "70")] {
        write(
            &csv,
            format!("{IMU_HEADER}{good}{row},0.1,0.2,0.3,0.0,0.0,9.81\n"),
        );
        assert_names(Euroc::open(&mav0), &csv, 4, value);
    }
    // Bytes that are not UTF-8 spoil their row only.
    let mut bytes = format!("{IMU_HEADER}{good}").into_bytes();
    bytes.extend_from_slice(b"150,0.1,\xc3(,0.3,0.0,0.0,9.81\n");
    bytes.extend_from_slice(last.as_bytes());
    write(&csv, bytes);
    let imu = Euroc::open(&mav0).expect("opens").imu.expect("imu0");
    assert_eq!((imu.rows.len(), imu.skipped.len()), (3, 1));
    let skipped = imu.skipped[0].to_string();
    assert!(
        skipped.contains(&format!("{}:4:", csv.display())) && skipped.contains('\u{fffd}'),
        "{skipped}"
    );
}

#[test]
fn euroc_ground_truth_is_refused_naming_line_and_value() {
    let mav0 = euroc("euroc_gt");
    let csv = mav0.join("state_groundtruth_estimate0/data.csv");
    let pose = |stamp: i64, x: &str| format!("{stamp},{x},0,0,1,0,0,0\n");
    let good = pose(100, "0.0") + &pose(200, "0.1");
    for (row, value) in [
        (pose(300, "nan"), "\"nan\""),
        (pose(300, "-inf"), "\"-inf\""),
        ("300,0,0\n".to_string(), "found 3"),
        (pose(150, "0.2"), "150"),
    ] {
        write(&csv, format!("#header\n{good}{row}"));
        assert_names(Euroc::open(&mav0), &csv, 4, value);
    }
    // A repeated stamp is kept, as for every trajectory.
    write(&csv, format!("#header\n{good}{}", pose(200, "0.1")));
    let seq = Euroc::open(&mav0).expect("opens");
    assert_eq!(seq.ground_truth.expect("ground truth").states.len(), 3);
}

#[test]
fn sensor_yaml_errors_name_the_file_and_the_field() {
    let mav0 = euroc("euroc_yaml");
    let yaml = mav0.join("cam0/sensor.yaml");
    let good = "sensor_type: camera\nrate_hz: 20\nresolution: [8, 6]\ncamera_model: pinhole\n\
                intrinsics: [4.0, 4.0, 4.0, 3.0]\ndistortion_model: radial-tangential\n\
                distortion_coefficients: [0.0, 0.0, 0.0, 0.0]\n\
                T_BS:\n  cols: 4\n  rows: 4\n  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, \
                0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]\n";
    write(&yaml, good);
    assert!(Euroc::open(&mav0).expect("opens").cam0.is_some());
    let cut = &good[..good.find("distortion_model").expect("key")];
    let bad_intrinsics = good.replace("[4.0, 4.0, 4.0, 3.0]", "[.nan, 4.0, 4.0, 3.0]");
    let infinite_rate = good.replace("rate_hz: 20", "rate_hz: .inf");
    for (text, value) in [
        ("", "camera_model"),
        (cut, "distortion_model"),
        (bad_intrinsics.as_str(), "NaN"),
        (infinite_rate.as_str(), "inf"),
    ] {
        write(&yaml, text);
        let message = Euroc::open(&mav0).expect_err(text).to_string();
        assert!(message.contains(&yaml.display().to_string()), "{message}");
        assert!(
            message.to_lowercase().contains(&value.to_lowercase()),
            "{message}"
        );
    }
    let mut bytes = good.as_bytes().to_vec();
    bytes.splice(0..0, b"# \xfe\n".iter().copied());
    write(&yaml, bytes);
    assert_names(Euroc::open(&mav0), &yaml, 1, "0xfe");
}

/// A TUM folder with three colour/depth rows.
fn tum(name: &str) -> PathBuf {
    let root = scratch(name);
    for list in ["rgb", "depth"] {
        let mut text = "# timestamp filename\n".to_string();
        for stamp in ["1.00", "1.10", "1.20"] {
            text += &format!("{stamp} {list}/{stamp}.png\n");
        }
        write(&root.join(format!("{list}.txt")), text);
    }
    root
}

#[test]
fn tum_lists_are_refused_naming_line_and_value() {
    let root = tum("tum_lists");
    for list in ["rgb.txt", "depth.txt"] {
        let path = root.join(list);
        let good = "1.00 a.png\n1.10 b.png\n";
        for (row, value) in [
            ("1.20", "found 1"),
            ("nan c.png", "\"nan\""),
            ("inf c.png", "\"inf\""),
            ("1.20 c.png extra", "found 3"),
            ("1.10 c.png", "1.1"),
            ("1.05 c.png", "1.05"),
        ] {
            write(&path, format!("# list\n{good}{row}\n"));
            assert_names(TumRgbd::open(&root), &path, 4, value);
        }
        let mut bytes = format!("# list\n{good}").into_bytes();
        bytes.extend_from_slice(b"1.20 \x80.png\n");
        write(&path, bytes);
        assert_names(TumRgbd::open(&root), &path, 4, "0x80");
        write(&path, "1.00 a.png\n");
    }
    // Empty lists are a sequence without frames.
    write(&root.join("rgb.txt"), "");
    let seq = TumRgbd::open(&root).expect("opens");
    assert!(seq.rgb.is_empty() && seq.associate(0.02, 0.0).is_empty());
}

#[test]
fn tum_ground_truth_and_accelerometer_are_refused_naming_line_and_value() {
    let root = tum("tum_gt");
    let gt = root.join("groundtruth.txt");
    let good = "1.0 0 0 0 0 0 0 1\n1.1 0.1 0 0 0 0 0 1\n";
    for (row, value) in [
        ("1.2 nan 0 0 0 0 0 1", "\"nan\""),
        ("1.2 0 0 inf 0 0 0 1", "\"inf\""),
        ("1.2 0 0 0", "found 4"),
        ("1.05 0 0 0 0 0 0 1", "1.05"),
        ("1.2 0 0 0 0 0 0 0", "quaternion"),
    ] {
        write(&gt, format!("# gt\n{good}{row}\n"));
        assert_names(TumRgbd::open(&root), &gt, 4, value);
    }
    std::fs::remove_file(&gt).expect("removed");
    let acc = root.join("accelerometer.txt");
    let good = "1.0 0 0 9.8\n1.1 0 0 9.8\n";
    for (row, value) in [
        ("1.2 0 NaN 9.8", "\"NaN\""),
        ("1.2 0 0", "found 3"),
        ("1.1 0 0 9.8", "1.1"),
    ] {
        write(&acc, format!("# acc\n{good}{row}\n"));
        assert_names(TumRgbd::open(&root), &acc, 4, value);
    }
}

const P0: &str = "718.856 0 607.1928 0 0 718.856 185.2157 0 0 0 1 0";
const P1: &str = "718.856 0 607.1928 -386.1448 0 718.856 185.2157 0 0 0 1 0";
const IDENTITY: &str = "1 0 0 0 0 1 0 0 0 0 1 0";

/// A KITTI folder with three frames.
fn kitti(name: &str) -> PathBuf {
    let root = scratch(name);
    for folder in ["image_0", "image_1"] {
        for i in 0..3 {
            png(&root.join(folder).join(format!("{i:06}.png")));
        }
    }
    write(&root.join("calib.txt"), format!("P0: {P0}\nP1: {P1}\n"));
    root
}

#[test]
fn kitti_files_are_refused_naming_line_and_value() {
    let root = kitti("kitti_files");
    let times = root.join("times.txt");
    for (text, line, value) in [
        ("0.0\n0.1\nnan\n", 3, "\"nan\""),
        ("0.0\ninf\n0.2\n", 2, "\"inf\""),
        ("0.0\n0.1 0.2\n0.2\n", 2, "found 2"),
        ("0.0\n0.1\n0.1\n", 3, "0.1"),
        ("0.0\n0.2\n0.1\n", 3, "0.1"),
    ] {
        write(&times, text);
        assert_names(Kitti::open(&root), &times, line, value);
    }
    write(&times, b"0.0\n\xe2\x82\n0.2\n");
    assert_names(Kitti::open(&root), &times, 2, "0xe2");
    // A truncated (or empty) times.txt has fewer stamps than frames.
    write(&times, "0.0\n0.1\n");
    let message = Kitti::open(&root).expect_err("two stamps").to_string();
    assert!(message.contains("2 stamps for 3 frames"), "{message}");
    write(&times, "");
    assert!(matches!(
        Kitti::open(&root),
        Err(Error::FrameCount {
            found: 0,
            frames: 3,
            ..
        })
    ));
    std::fs::remove_file(&times).expect("removed");

    let calib = root.join("calib.txt");
    write(&calib, "");
    assert_names(Kitti::open(&root), &calib, 1, "P0");
    write(&calib, format!("P0: {P0}\nP1: {}\n", &P1[..20]));
    assert_names(Kitti::open(&root), &calib, 2, "found");
    write(
        &calib,
        format!("P0: {P0}\nP1: {}\n", P1.replace("-386.1448", "inf")),
    );
    assert_names(Kitti::open(&root), &calib, 2, "\"inf\"");
    write(&calib, format!("P0: {P0}\nP1: {P1}\n"));

    let poses = root.join("poses.txt");
    for (row, value) in [
        (IDENTITY.replace("1 0 0 0 0", "NaN 0 0 0 0"), "\"NaN\""),
        ("1 0 0 0 0 1".to_string(), "found 6"),
    ] {
        write(&poses, format!("{IDENTITY}\n{row}\n{IDENTITY}\n"));
        assert_names(Kitti::open(&root), &poses, 2, value);
    }
}

#[test]
fn trajectories_are_refused_naming_line_and_value() {
    let dir = scratch("trajectories");
    let tum = dir.join("traj.txt");
    let good = "1.0 0 0 0 0 0 0 1\n";
    for (row, value) in [
        ("2.0 0 0 0 0 0 nan 1", "\"nan\""),
        ("2.0 0 inf 0 0 0 0 1", "\"inf\""),
        ("2.0 0 0 0 0 0 0 1 5", "found 9"),
        ("0.5 0 0 0 0 0 0 1", "0.5"),
    ] {
        write(&tum, format!("{good}{row}\n"));
        assert_names(
            Trajectory::read(&tum, TrajectoryFormat::Tum),
            &tum,
            2,
            value,
        );
    }
    write(&tum, b"1.0 0 0 0 0 0 0 1\n2.0 0 0 0 \xff 0 0 1\n");
    assert_names(
        Trajectory::read(&tum, TrajectoryFormat::Tum),
        &tum,
        2,
        "0xff",
    );
    let euroc = dir.join("traj.csv");
    write(&euroc, "#t,x,y,z,qw,qx,qy,qz\n100,0,0,0,1,0,0,0\n200,0,0\n");
    assert_names(
        Trajectory::read(&euroc, TrajectoryFormat::Euroc),
        &euroc,
        3,
        "found 3",
    );
    let kitti = dir.join("traj.kitti");
    write(
        &kitti,
        format!(
            "{IDENTITY}\n{}\n",
            IDENTITY.replace("0 1 0 0", "0 -inf 0 0")
        ),
    );
    assert_names(
        Trajectory::read(&kitti, TrajectoryFormat::Kitti),
        &kitti,
        2,
        "\"-inf\"",
    );
    // An empty file is a trajectory without poses.
    write(&tum, "");
    assert!(
        Trajectory::read(&tum, TrajectoryFormat::Tum)
            .expect("empty")
            .is_empty()
    );
}

#[test]
fn imu_csv_is_refused_naming_line_and_value() {
    let dir = scratch("imu_csv");
    let csv = dir.join("imu.csv");
    let good = "0.000,0.1,0.2,0.3,0,0,9.8\n0.005,0.1,0.2,0.3,0,0,9.8\n";
    for (row, value) in [
        ("0.010,NaN,0.2,0.3,0,0,9.8", "\"NaN\""),
        ("0.010,0.1,0.2,0.3,0,inf,9.8", "\"inf\""),
        ("0.010,0.1,0.2", "3 columns"),
        ("0.001,0.1,0.2,0.3,0,0,9.8", "0.001"),
    ] {
        write(&csv, format!("{good}{row}\n"));
        assert_names(imu::read_csv(&csv), &csv, 3, value);
    }
    write(&csv, format!("{good}0.010,0.1,0.2,0.3,0,0,\x009.8\n"));
    assert_names(imu::read_csv(&csv), &csv, 3, "\"\\0");
    let mut bytes = good.as_bytes().to_vec();
    bytes.extend_from_slice(b"0.010,0.1,\xf0,0.3,0,0,9.8\n");
    write(&csv, bytes);
    assert_names(imu::read_csv(&csv), &csv, 3, "0xf0");
    // A repeated stamp is kept as read (documented); an empty file is an empty record.
    write(&csv, format!("{good}0.005,0.1,0.2,0.3,0,0,9.8\n"));
    assert_eq!(imu::read_csv(&csv).expect("repeated stamp").len(), 3);
    write(&csv, "");
    assert!(imu::read_csv(&csv).expect("empty").is_empty());
}

#[test]
fn gps_csv_and_nmea_are_refused_naming_line_and_value() {
    let dir = scratch("gps");
    let csv = dir.join("gnss.csv");
    let header = "#timestamp [ns],latitude [deg],longitude [deg],altitude [m]\n";
    let good = "100,48.1,11.5,520.0\n";
    for (row, value) in [
        ("200,nan,11.5,520.0", "nan"),
        ("200,48.1,inf,520.0", "inf"),
        ("200,48.1", "2"),
    ] {
        write(&csv, format!("{header}{good}{row}\n"));
        assert_names(gnss::read_fix_csv(&csv), &csv, 3, value);
    }
    write(&csv, "");
    assert_names(gnss::read_fix_csv(&csv), &csv, 1, "empty");
    let mut bytes = format!("{header}{good}").into_bytes();
    bytes.extend_from_slice(b"200,48.\xff,11.5,520.0\n");
    write(&csv, bytes);
    assert_names(gnss::read_fix_csv(&csv), &csv, 3, "0xff");

    let nmea = dir.join("log.nmea");
    let gga = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
    write(&nmea, format!("{gga}\n"));
    assert_eq!(gnss::read_nmea_file(&nmea).expect("one fix").len(), 1);
    for (text, value) in [
        (format!("{gga}\n{}\n", &gga[..30]), &gga[..30]),
        (format!("{gga}\n{}\n", gga.replace("*47", "*00")), "*00"),
    ] {
        write(&nmea, &text);
        assert_names(gnss::read_nmea_file(&nmea), &nmea, 2, value);
    }
    let mut bytes = format!("{gga}\n").into_bytes();
    bytes.extend_from_slice(b"$GPGGA,1\xff\n");
    write(&nmea, bytes);
    assert_names(gnss::read_nmea_file(&nmea), &nmea, 2, "0xff");
}

#[test]
fn bad_images_are_errors_of_their_frame_naming_the_file() {
    let mav0 = euroc("euroc_images");
    let seq = Euroc::open(&mav0).expect("opens");
    let [first, second, third] = [0, 1, 2].map(|i| seq.stereo[i].clone());
    assert!(first.load().is_ok());
    // Missing.
    std::fs::remove_file(&second.left).expect("removed");
    let message = second.load().expect_err("missing").to_string();
    assert!(
        message.contains(&second.left.display().to_string()),
        "{message}"
    );
    assert!(message.contains("not found"), "{message}");
    // Truncated.
    let bytes = std::fs::read(&third.right).expect("png");
    write(&third.right, &bytes[..bytes.len() / 2]);
    assert!(matches!(third.load(), Err(Error::Image { path, .. }) if path == third.right));
    // 16-bit where 8-bit is expected.
    png16(&first.left, 40_000);
    let message = first.load().expect_err("16-bit").to_string();
    assert!(
        message.contains(&first.left.display().to_string()),
        "{message}"
    );
    assert!(
        message.contains("L16") && message.contains("8-bit"),
        "{message}"
    );

    // TUM: an 8-bit depth image would be read as depths 257 times too far.
    let root = tum("tum_images");
    let seq = TumRgbd::open(&root).expect("opens");
    png(&seq.depth[0].path);
    let message = seq.depth[0]
        .load_depth()
        .expect_err("8-bit depth")
        .to_string();
    assert!(
        message.contains("L8") && message.contains("16-bit"),
        "{message}"
    );
    png16(&seq.depth[1].path, 0);
    let (_, _, depth) = seq.depth[1].load_depth().expect("all-zero depth reads");
    assert!(depth.iter().all(|&z| z == 0.0), "0 is no depth");
    png16(&seq.rgb[0].path, 9);
    let message = seq.rgb[0]
        .load_rgb()
        .expect_err("16-bit colour")
        .to_string();
    assert!(message.contains("L16"), "{message}");
    let message = seq.rgb[1].load_rgb().expect_err("missing").to_string();
    assert!(
        message.contains(&seq.rgb[1].path.display().to_string()),
        "{message}"
    );
}
