//! TUM's RGB-D layout: `rgb/`, `depth/`, `rgb.txt`, `depth.txt`, `groundtruth.txt`,
//! `accelerometer.txt`, plus `imu.txt` and `calibration.yaml` for visual-inertial use.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::{Summary, canonical, create_dir, for_each_frame, matrix_rows, png, write_file};
use crate::error::Result;
use crate::scenario::Simulation;
use slam_camera::CameraCalibration;

/// Depth PNG units per metre (TUM: 5000, i.e. 0.2 mm; 0 = no depth, max 13.1 m).
pub const DEPTH_SCALE: f64 = 5000.0;

/// TUM's `seconds.microseconds` timestamp of nanoseconds.
fn tum_stamp(ns: i64) -> String {
    let us = (ns as f64 / 1e3).round() as i64;
    format!(
        "{}.{:06}",
        us.div_euclid(1_000_000),
        us.rem_euclid(1_000_000)
    )
}

/// The 16-bit depth image of metric z-depths: `round(z · 5000)`, 0 where nothing is hit or
/// beyond the format's range.
pub fn depth_to_u16(depth: &[f32]) -> Vec<u16> {
    depth
        .iter()
        .map(|&z| {
            let v = (z as f64 * DEPTH_SCALE).round();
            if v > 0.0 && v <= u16::MAX as f64 {
                v as u16
            } else {
                0
            }
        })
        .collect()
}

/// Writes an RGB-D simulation in `dir`: colour (grey replicated to RGB) and depth PNGs named by
/// their timestamp, the index files, the camera ground truth `T_wc` as
/// `timestamp tx ty tz qx qy qz qw`, the specific force in the camera frame
/// (`accelerometer.txt`), and the full IMU in the body frame (`imu.txt`:
/// `timestamp wx wy wz ax ay az`).
pub(crate) fn write_tum(
    sim: &Simulation,
    cam: &CameraCalibration,
    dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Summary> {
    let mut summary = Summary::default();
    create_dir(&dir.join("rgb"))?;
    create_dir(&dir.join("depth"))?;
    let mut rgb_txt = String::from("# color images\n# file: 'slam-sim'\n# timestamp filename\n");
    let mut depth_txt = String::from("# depth maps\n# file: 'slam-sim'\n# timestamp filename\n");
    let total = sim.camera_stamps.len();
    for_each_frame(
        sim,
        |frame| {
            let stamp = tum_stamp(frame.stamp);
            let encode = |folder: &str, data: &[u8], color| -> Result<(Vec<u8>, PathBuf)> {
                let path = dir.join(folder).join(format!("{stamp}.png"));
                Ok((png(cam.resolution, data, color, &path)?, path))
            };
            let rgb: Vec<u8> = frame.images[0].iter().flat_map(|&g| [g, g, g]).collect();
            let depth: Vec<u8> = depth_to_u16(&frame.depths[0])
                .iter()
                .flat_map(|d| d.to_ne_bytes())
                .collect();
            let files = [
                encode("rgb", &rgb, image::ExtendedColorType::Rgb8)?,
                encode("depth", &depth, image::ExtendedColorType::L16)?,
            ];
            Ok((stamp, files))
        },
        |i, (stamp, files)| {
            for (bytes, path) in files {
                write_file(&path, &bytes, &mut summary)?;
                summary.images += 1;
            }
            let _ = writeln!(rgb_txt, "{stamp} rgb/{stamp}.png");
            let _ = writeln!(depth_txt, "{stamp} depth/{stamp}.png");
            summary.frames += 1;
            progress(i + 1, total);
            Ok(())
        },
    )?;
    write_file(&dir.join("rgb.txt"), rgb_txt.as_bytes(), &mut summary)?;
    write_file(&dir.join("depth.txt"), depth_txt.as_bytes(), &mut summary)?;
    let mut gt = String::from(
        "# ground truth trajectory\n# file: 'slam-sim'\n# timestamp tx ty tz qx qy qz qw\n",
    );
    let mut acc = String::from("# accelerometer data\n# file: 'slam-sim'\n# timestamp ax ay az\n");
    let mut imu =
        String::from("# imu data, body frame\n# file: 'slam-sim'\n# timestamp wx wy wz ax ay az\n");
    let t_bc = cam.t_bc.to_isometry();
    let r_cb = t_bc.rotation.inverse();
    for (&ns, s) in sim.imu_stamps.iter().zip(&sim.imu) {
        let stamp = tum_stamp(ns);
        let t_wc = sim.state(ns).t_wb() * t_bc;
        let p = t_wc.translation.vector;
        let [qw, qx, qy, qz] = canonical(&t_wc.rotation);
        let _ = writeln!(gt, "{stamp} {} {} {} {qx} {qy} {qz} {qw}", p.x, p.y, p.z);
        let a = r_cb * s.accel;
        let _ = writeln!(acc, "{stamp} {} {} {}", a.x, a.y, a.z);
        let (w, f) = (s.gyro, s.accel);
        let _ = writeln!(
            imu,
            "{stamp} {} {} {} {} {} {}",
            w.x, w.y, w.z, f.x, f.y, f.z
        );
    }
    write_file(&dir.join("groundtruth.txt"), gt.as_bytes(), &mut summary)?;
    write_file(&dir.join("accelerometer.txt"), acc.as_bytes(), &mut summary)?;
    write_file(&dir.join("imu.txt"), imu.as_bytes(), &mut summary)?;
    let k = cam.camera.pinhole();
    let t = matrix_rows(&t_bc)
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let n = &sim.scenario.imu.noise;
    let calib = format!(
        "# slam-sim RGB-D calibration\nwidth: {}\nheight: {}\nrate_hz: {}\nfx: {}\nfy: {}\ncx: {}\ncy: {}\n\
         depth_scale: {DEPTH_SCALE}\n# camera in the body (IMU) frame, row major\nT_BS: [{t}]\nimu_rate_hz: {}\n\
         gyroscope_noise_density: {}\ngyroscope_random_walk: {}\naccelerometer_noise_density: {}\naccelerometer_random_walk: {}\n",
        cam.resolution.0,
        cam.resolution.1,
        cam.rate_hz,
        k.fx,
        k.fy,
        k.cx,
        k.cy,
        sim.scenario.imu.rate_hz,
        n.gyro_noise_density,
        n.gyro_random_walk,
        n.accel_noise_density,
        n.accel_random_walk
    );
    write_file(
        &dir.join("calibration.yaml"),
        calib.as_bytes(),
        &mut summary,
    )?;
    summary.imu_samples = sim.imu.len();
    Ok(summary)
}
