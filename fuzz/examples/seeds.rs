//! Writes the seed corpus of every fuzz target (`CORPUS_DIR/TARGET/`) from the real files of
//! the shared data folder: small files whole, the first few KB of large ones cut at a line end,
//! and, for the formats the folder has no file of, files made by the project's own writers
//! from its data (a vocabulary trained on a real frame's ORB descriptors, MCAP recordings of
//! EuRoC's first IMU rows, small crops of the real PNGs in their bit depth and colour type)
//! or written out here (NMEA sentences, GNSS csv, Kalibr's `imu.yaml` and `camchain.yaml`,
//! KITTI's `times.txt`, a small map saved by `Map::save`).
//!
//! `cargo run --release --manifest-path fuzz/Cargo.toml --example seeds -- DATA_DIR CORPUS_DIR`

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;

use image::{DynamicImage, ImageFormat};
use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, Se3};
use slam_orb::bow::{Scoring, TrainConfig, TreeShape, Vocabulary, Weighting};
use slam_orb::{OrbConfig, OrbExtractor};
use slam_vio::{Map, test_scene};

/// Files above this are cut to it (at the last line end before it).
const HEAD: usize = 4096;

type Failure = Box<dyn std::error::Error>;

fn main() -> Result<(), Failure> {
    let args: Vec<String> = std::env::args().collect();
    let [_, data, corpus] = args.as_slice() else {
        return Err("usage: seeds DATA_DIR CORPUS_DIR".into());
    };
    let seeds = Seeds {
        data: PathBuf::from(data),
        corpus: PathBuf::from(corpus),
    };
    seeds.text_files()?;
    seeds.written_here()?;
    seeds.vocabularies()?;
    seeds.mcap()?;
    seeds.images()?;
    seeds.map_file()?;
    Ok(())
}

struct Seeds {
    data: PathBuf,
    corpus: PathBuf,
}

impl Seeds {
    fn write(&self, target: &str, name: &str, bytes: &[u8]) -> Result<(), Failure> {
        let dir = self.corpus.join(target);
        fs::create_dir_all(&dir)?;
        fs::write(dir.join(name), bytes)?;
        Ok(())
    }

    fn read(&self, relative: &str) -> Result<Vec<u8>, Failure> {
        let path = self.data.join(relative);
        fs::read(&path).map_err(|e| format!("{}: {e}", path.display()).into())
    }

    /// The real text files, whole or their head.
    fn text_files(&self) -> Result<(), Failure> {
        let euroc = "euroc/V1_01_easy_head/mav0";
        let medium = "euroc/V1_02_medium_imu_gt/mav0";
        let tum = "tum/rgbd_dataset_freiburg1_xyz_head";
        let kitti = "kitti/stereo_clip_a";
        let mut files: Vec<(&str, String)> = vec![
            ("g2o", "posegraph/tinyGrid3D.g2o".into()),
            ("g2o", "posegraph/smallGrid3D.g2o".into()),
            ("g2o", "posegraph/sphere2500.g2o".into()),
            ("g2o", "posegraph/parking-garage.g2o".into()),
            ("g2o", "posegraph/intel.g2o".into()),
            ("g2o", "posegraph/CSAIL.g2o".into()),
            ("g2o", "posegraph/MIT.g2o".into()),
            ("bal", "bal/dubrovnik-1-1-pre.txt".into()),
            ("bal", "bal/dubrovnik-3-7-pre.txt".into()),
            (
                "trajectory",
                "euroc/V1_01_easy_head/V101_GT_leftcam.txt".into(),
            ),
            ("trajectory", format!("{medium}/gt0/data.csv")),
            ("trajectory", format!("{tum}/groundtruth.txt")),
            ("trajectory", format!("{kitti}/poses.txt")),
            ("euroc", format!("{euroc}/cam0/data.csv")),
            ("euroc", format!("{euroc}/imu0/data.csv")),
            ("euroc", format!("{medium}/gt0/data.csv")),
            ("sensor_yaml", format!("{euroc}/cam0/sensor.yaml")),
            ("sensor_yaml", format!("{euroc}/imu0/sensor.yaml")),
            (
                "sensor_yaml",
                format!("{euroc}/state_groundtruth_estimate0/sensor.yaml"),
            ),
            ("sensor_yaml", format!("{euroc}/body.yaml")),
            ("imu_noise_yaml", format!("{euroc}/imu0/sensor.yaml")),
            (
                "orb_slam_settings",
                "settings/orbslam3_EuRoC_stereo_inertial.yaml".into(),
            ),
            (
                "orb_slam_settings",
                "settings/orbslam3_RealSense_D435i_stereo_inertial.yaml".into(),
            ),
            (
                "orb_slam_settings",
                "settings/orbslam3_TUM1_rgbd.yaml".into(),
            ),
            ("tum", format!("{tum}/rgb.txt")),
            ("tum", format!("{tum}/depth.txt")),
            ("tum", format!("{tum}/accelerometer.txt")),
            ("kitti", format!("{kitti}/calib.txt")),
            ("imu_csv", format!("{euroc}/imu0/data.csv")),
            ("imu_csv", format!("{medium}/imu0/data.csv")),
        ];
        let mut nist: Vec<String> = fs::read_dir(self.data.join("nist"))?
            .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect::<Result<_, _>>()?;
        nist.sort();
        files.extend(nist.iter().map(|name| ("nist", format!("nist/{name}"))));
        for (target, relative) in &files {
            let bytes = self.read(relative)?;
            let name = relative.replace('/', "_");
            self.write(target, &name, head(&bytes))?;
        }
        // The TUM listing again, naming the image the target's folder has.
        let rgb = String::from_utf8(head(&self.read(&format!("{tum}/rgb.txt"))?).to_vec())?;
        let renamed: String = rgb
            .lines()
            .map(|l| match l.split_once(' ') {
                Some((stamp, _)) if !l.starts_with('#') => format!("{stamp} frame.png\n"),
                _ => format!("{l}\n"),
            })
            .collect();
        self.write("tum", "rgb_frame.txt", renamed.as_bytes())
    }

    /// The formats the data folder has no file of.
    fn written_here(&self) -> Result<(), Failure> {
        // Kalibr's imu.yaml, with EuRoC's ADIS16448 figures.
        let kalibr = "#Accelerometers\naccelerometer_noise_density: 2.0000e-3\n\
            accelerometer_random_walk: 3.0000e-3\n\n#Gyroscopes\n\
            gyroscope_noise_density: 1.6968e-04\ngyroscope_random_walk: 1.9393e-05\n\n\
            rostopic: /imu0\nupdate_rate: 200.0\n";
        self.write("imu_noise_yaml", "kalibr_imu.yaml", kalibr.as_bytes())?;
        self.write("kalibr", "imu.yaml", kalibr.as_bytes())?;
        // Kalibr's camchain of the EuRoC pair (cam0 on the IMU, cam1 through T_cn_cnm1),
        // with the figures of EuRoC's sensor.yaml files.
        let camchain = "cam0:\n  T_cam_imu:\n  \
            - [0.0148655429818, 0.999557249008, -0.0257744366974, 0.0652229095355]\n  \
            - [-0.999880929698, 0.0149672133247, 0.00375618835797, -0.0207063854927]\n  \
            - [0.00414029679422, 0.025715529948, 0.999660727178, -0.00805460246003]\n  \
            - [0.0, 0.0, 0.0, 1.0]\n  cam_overlaps: [1]\n  camera_model: pinhole\n  \
            distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]\n  \
            distortion_model: radtan\n  intrinsics: [458.654, 457.296, 367.215, 248.375]\n  \
            resolution: [752, 480]\n  rostopic: /cam0/image_raw\n  timeshift_cam_imu: 0.0\n\
            cam1:\n  T_cn_cnm1:\n  \
            - [0.999997256477, 0.00231206719242, 0.000376008102351, -0.110073808127]\n  \
            - [-0.00231713572328, 0.999898048507, 0.0140898358467, 0.000399121547014]\n  \
            - [-0.000343393120589, -0.0140906684527, 0.999900662638, -0.000853702503351]\n  \
            - [0.0, 0.0, 0.0, 1.0]\n  camera_model: pinhole\n  \
            distortion_coeffs: [-0.28368365, 0.07451284, -0.00010473, -3.555907e-05]\n  \
            distortion_model: radtan\n  intrinsics: [457.587, 456.134, 379.999, 255.238]\n  \
            resolution: [752, 480]\n  rostopic: /cam1/image_raw\n";
        self.write("kalibr", "camchain.yaml", camchain.as_bytes())?;
        // KITTI's times.txt for the target's single frame, and for two.
        self.write("kitti", "times_1.txt", b"0.000000e+00\n")?;
        self.write("kitti", "times_2.txt", b"0.000000e+00\n1.036200e-01\n")?;
        // A GGA/RMC epoch pair of a receiver near Zurich, then one without a fix.
        let sentences = [
            "GPRMC,092750.000,A,4723.1234,N,00832.5678,E,0.02,31.66,210324,,,A",
            "GPGGA,092750.000,4723.1234,N,00832.5678,E,1,08,1.03,408.2,M,48.0,M,,",
            "GNGGA,092751.000,4723.1240,N,00832.5690,E,2,12,0.80,408.5,M,48.0,M,1.0,0000",
            "GPGGA,092752.000,,,,,0,00,99.99,,,,,,",
        ];
        let nmea: String = sentences
            .iter()
            .map(|s| format!("${s}*{:02X}\r\n", s.bytes().fold(0, |a, b| a ^ b)))
            .collect();
        self.write("nmea", "gga_rmc.nmea", nmea.as_bytes())?;
        let euroc_style = "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],\
            sigma_horizontal [m],sigma_vertical [m]\n\
            1403715273262142976,47.385390,8.542796,456.2,1.5,3.0\n\
            1403715274262142976,47.385392,8.542799,456.3,1.5,3.0\n";
        self.write("gnss_csv", "gnss0_data.csv", euroc_style.as_bytes())?;
        let covariance: Vec<String> = (0..9)
            .map(|k| format!("field.position_covariance{k}"))
            .collect();
        let ros = format!(
            "%time,field.header.seq,field.header.stamp,field.status.status,field.latitude,\
             field.longitude,field.altitude,{},field.position_covariance_type\n\
             1403715273262142976,0,1403715273262142976,0,47.385390,8.542796,456.2,\
             2.25,0,0,0,2.25,0,0,0,9.0,2\n",
            covariance.join(",")
        );
        self.write("gnss_csv", "navsatfix.csv", ros.as_bytes())
    }

    /// A small vocabulary trained on the ORB descriptors of a real frame, in both formats.
    fn vocabularies(&self) -> Result<(), Failure> {
        let frame = image::load_from_memory(&self.read("images/realImage.png")?)?.into_luma8();
        let extractor = OrbExtractor::new(OrbConfig::default())?;
        let descriptors = extractor.extract(&frame).descriptors;
        let halves: Vec<_> = descriptors.chunks(descriptors.len().div_ceil(2)).collect();
        let images: Vec<_> = halves.iter().map(|h| h.to_vec()).collect();
        let config = TrainConfig {
            shape: TreeShape {
                k: 3,
                levels: 3,
                scoring: Scoring::L1,
                weighting: Weighting::TfIdf,
            },
            ..TrainConfig::default()
        };
        let vocabulary = Vocabulary::train(&images, &config)?;
        self.write(
            "vocabulary_text",
            "realImage_k3_l3.txt",
            vocabulary.to_text().as_bytes(),
        )?;
        self.write(
            "vocabulary_binary",
            "realImage_k3_l3.bin",
            &vocabulary.to_binary(),
        )
    }

    /// EuRoC's first IMU rows as `sensor_msgs/Imu` in MCAP, ROS 2 (CDR) and ROS 1 encodings.
    fn mcap(&self) -> Result<(), Failure> {
        let csv = String::from_utf8(self.read("euroc/V1_01_easy_head/mav0/imu0/data.csv")?)?;
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .filter(|l| !l.starts_with('#'))
            .take(8)
            .map(|l| l.split(',').map(|f| f.trim().parse()).collect())
            .collect::<Result<_, _>>()?;
        for (encoding, cdr) in [("cdr", true), ("ros1", false)] {
            let mut bytes = Vec::new();
            let mut writer = mcap::Writer::new(std::io::Cursor::new(&mut bytes))?;
            let schema = writer.add_schema("sensor_msgs/msg/Imu", "ros2msg", b"")?;
            let channel = writer.add_channel(schema, "/imu0", encoding, &BTreeMap::new())?;
            for (k, row) in rows.iter().enumerate() {
                let ns = row[0] as u64;
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: k as u32,
                    log_time: ns,
                    publish_time: ns,
                };
                let message = imu_message(cdr, k as u32, ns, &row[1..7]);
                writer.write_to_known_channel(&header, &message)?;
            }
            writer.finish()?;
            drop(writer);
            self.write("imu_mcap", &format!("euroc_imu0_{encoding}.mcap"), &bytes)?;
        }
        Ok(())
    }

    /// A small map saved by `Map::save` (two keyframes seeing three points with depth, a
    /// loop edge, a correction), for `map_file`: the whole file behind mode byte 0, its
    /// payload behind mode byte 1 (the target puts a valid header before it).
    fn map_file(&self) -> Result<(), Failure> {
        let points = [
            Vector3::new(0.0, 0.0, 4.0),
            Vector3::new(1.0, 0.0, 4.0),
            Vector3::new(0.0, 1.0, 4.5),
        ];
        let frame =
            |id: u64, t_cw: Se3| test_scene::observe(id, test_scene::CAMERA, &t_cw, &points, true);
        let mut map = Map::new();
        let a = map
            .add_keyframe(&frame(0, Se3::identity()))
            .ok_or("a posed frame")?;
        let ids: Vec<_> = (0..points.len())
            .map(|i| map.add_point(points[i], a, i))
            .collect();
        let mut second = frame(1, Se3::from_translation(Vector3::new(-0.1, 0.0, 0.0)));
        second.map_points = ids;
        let b = map.add_keyframe(&second).ok_or("a posed frame")?;
        map.add_loop_edge(a, b);
        map.mark_corrected();
        let dir = self.corpus.join("map_file");
        fs::create_dir_all(&dir)?;
        let saved = dir.join("saved.slammap");
        map.save(&saved, None)?;
        let file = fs::read(&saved)?;
        fs::remove_file(&saved)?;
        self.write("map_file", "whole", &[&[0], &file[..]].concat())?;
        self.write("map_file", "payload", &[&[1], &file[24..]].concat())
    }

    /// Crops of the real images, in their own bit depth and colour type, and the heads of
    /// the files.
    fn images(&self) -> Result<(), Failure> {
        let files = [
            ("chessboard", "images/chessboard.png"),
            ("euroc_gray8", "images/realImage.png"),
            ("kitti_gray8", "kitti/stereo_clip_a/image_l/000000.png"),
            (
                "tum_rgb8",
                "tum/rgbd_dataset_freiburg1_xyz_head/rgb/1305031102.175304.png",
            ),
            (
                "tum_depth16",
                "tum/rgbd_dataset_freiburg1_xyz_head/depth/1305031102.160407.png",
            ),
        ];
        for (name, relative) in files {
            let bytes = self.read(relative)?;
            if bytes.len() <= HEAD {
                self.write("png", &format!("{name}.png"), &bytes)?;
                continue;
            }
            self.write("png", &format!("{name}_head.png"), &bytes[..HEAD])?;
            let image = image::load_from_memory(&bytes)?;
            let crop = DynamicImage::crop_imm(&image, 100, 100, 24, 16);
            let mut out = Vec::new();
            crop.write_to(&mut std::io::Cursor::new(&mut out), ImageFormat::Png)?;
            self.write("png", &format!("{name}_crop.png"), &out)?;
        }
        Ok(())
    }
}

/// The whole file when small, else its first [`HEAD`] bytes up to the last line end.
fn head(bytes: &[u8]) -> &[u8] {
    if bytes.len() <= HEAD {
        return bytes;
    }
    let cut = bytes[..HEAD]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(HEAD, |i| i + 1);
    &bytes[..cut]
}

/// `sensor_msgs/Imu` at `ns` with the gyro and accel of `values`: ROS 2 CDR (little-endian
/// encapsulation, fields aligned from after its header) or ROS 1 (packed, with `seq`).
fn imu_message(cdr: bool, seq: u32, ns: u64, values: &[f64]) -> Vec<u8> {
    let mut out = Vec::new();
    if cdr {
        out.extend([0, 1, 0, 0]);
    } else {
        out.extend(seq.to_le_bytes());
    }
    let origin = if cdr { 4 } else { 0 };
    out.extend(((ns / 1_000_000_000) as u32).to_le_bytes());
    out.extend(((ns % 1_000_000_000) as u32).to_le_bytes());
    let frame = b"imu4\0";
    out.extend((frame.len() as u32).to_le_bytes());
    out.extend(frame);
    let mut fields = vec![0.0, 0.0, 0.0, 1.0];
    fields.extend([0.0; 9]);
    fields.extend(&values[..3]);
    fields.extend([0.0; 9]);
    fields.extend(&values[3..6]);
    fields.extend([0.0; 9]);
    for v in fields {
        while cdr && !(out.len() - origin).is_multiple_of(8) {
            out.push(0);
        }
        out.extend(v.to_le_bytes());
    }
    out
}
