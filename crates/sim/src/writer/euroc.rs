//! EuRoC's ASL layout: `mav0/{cam0,cam1,imu0,state_groundtruth_estimate0,gnss0}`.

use std::fmt::Write as _;
use std::path::Path;

use super::{Summary, canonical, create_dir, for_each_frame, matrix_rows, png, write_file};
use slam_camera::{Camera, CameraCalibration};

use crate::StereoRig;
use crate::error::Result;
use crate::scenario::Simulation;

/// Writes a stereo simulation under `dir/mav0`: each camera's PNGs (`data/<ns>.png`), `data.csv`
/// and `sensor.yaml`; `imu0/data.csv` (`w_RS_S` then `a_RS_S`); the ground truth at IMU rate
/// (position, quaternion `w x y z`, velocity, gyro and accel biases); and, with a GPS,
/// `gnss0/data.csv` (latitude, longitude, altitude, sigmas) plus `gnss0/truth.csv` (true antenna
/// ENU and the outlier flag) and `gnss0/sensor.yaml` (reference, `T_OW`, lever arm).
pub(crate) fn write_euroc(
    sim: &Simulation,
    rig: &StereoRig,
    dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Summary> {
    let mav = dir.join("mav0");
    let mut summary = Summary::default();
    let cams = [("cam0", &rig.left), ("cam1", &rig.right)];
    for (name, cam) in cams {
        create_dir(&mav.join(name).join("data"))?;
        write_file(
            &mav.join(name).join("sensor.yaml"),
            camera_yaml(name, cam).as_bytes(),
            &mut summary,
        )?;
    }
    write_file(
        &mav.join("body.yaml"),
        b"%YAML:1.0\ncomment: slam-sim body (the IMU frame)\n",
        &mut summary,
    )?;
    let total = sim.camera_stamps.len();
    let mut index = String::from("#timestamp [ns],filename\n");
    for_each_frame(
        sim,
        |frame| {
            let mut pngs = Vec::new();
            for ((name, cam), img) in cams.iter().zip(&frame.images) {
                let path = mav
                    .join(name)
                    .join("data")
                    .join(format!("{}.png", frame.stamp));
                let png = png(cam.resolution, img, image::ExtendedColorType::L8, &path)?;
                pngs.push((png, path));
            }
            Ok((frame.stamp, pngs))
        },
        |i, (stamp, pngs)| {
            for (bytes, path) in pngs {
                write_file(&path, &bytes, &mut summary)?;
                summary.images += 1;
            }
            let _ = writeln!(index, "{stamp},{stamp}.png");
            summary.frames += 1;
            progress(i + 1, total);
            Ok(())
        },
    )?;
    for (name, _) in cams {
        write_file(
            &mav.join(name).join("data.csv"),
            index.as_bytes(),
            &mut summary,
        )?;
    }
    write_imu(sim, &mav, &mut summary)?;
    write_ground_truth(sim, &mav, &mut summary)?;
    if sim.scenario.gps.is_some() {
        write_gnss(sim, &mav, &mut summary)?;
    }
    Ok(summary)
}

fn rows_yaml(t: &[f64; 16]) -> String {
    let row = |r: usize| {
        t[4 * r..4 * r + 4]
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "  data: [{},\n         {},\n         {},\n         {}]\n",
        row(0),
        row(1),
        row(2),
        row(3)
    )
}

/// Kalibr's name of a camera's distortion model and its coefficients.
fn kalibr_distortion(camera: &Camera) -> (&'static str, Vec<f64>) {
    match camera {
        Camera::RadTan(c) => {
            let mut d = vec![c.k1, c.k2, c.p1, c.p2];
            if c.k3 != 0.0 {
                d.push(c.k3);
            }
            ("radial-tangential", d)
        }
        Camera::KannalaBrandt(c) => ("equidistant", c.k.to_vec()),
    }
}

fn camera_yaml(name: &str, cam: &CameraCalibration) -> String {
    let k = cam.camera.pinhole();
    let (model, d) = kalibr_distortion(&cam.camera);
    let d: Vec<String> = d.iter().map(f64::to_string).collect();
    format!(
        "%YAML:1.0\n# General sensor definitions.\nsensor_type: camera\ncomment: slam-sim {name}\n\n\
         # Sensor extrinsics wrt. the body-frame.\nT_BS:\n  cols: 4\n  rows: 4\n{}\n\
         # Camera specific definitions.\nrate_hz: {}\nresolution: [{}, {}]\ncamera_model: pinhole\n\
         intrinsics: [{}, {}, {}, {}] #fu, fv, cu, cv\ndistortion_model: {model}\n\
         distortion_coefficients: [{}]\n",
        rows_yaml(&matrix_rows(&cam.t_bc.to_isometry())),
        cam.rate_hz,
        cam.resolution.0,
        cam.resolution.1,
        k.fx,
        k.fy,
        k.cx,
        k.cy,
        d.join(", ")
    )
}

/// Writes `dir/sensor.yaml` of a sensor mounted at the body origin (`T_BS` identity), with
/// `extra` keys after it.
fn write_identity_yaml(
    dir: &Path,
    sensor_type: &str,
    extra: &str,
    summary: &mut Summary,
) -> Result<()> {
    let identity = matrix_rows(&nalgebra::Isometry3::identity());
    let yaml = format!(
        "%YAML:1.0\nsensor_type: {sensor_type}\n\nT_BS:\n  cols: 4\n  rows: 4\n{}{extra}",
        rows_yaml(&identity)
    );
    write_file(&dir.join("sensor.yaml"), yaml.as_bytes(), summary)
}

fn write_imu(sim: &Simulation, mav: &Path, summary: &mut Summary) -> Result<()> {
    let dir = mav.join("imu0");
    create_dir(&dir)?;
    let mut csv = String::from(
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n",
    );
    for (ns, s) in sim.imu_stamps.iter().zip(&sim.imu) {
        let (w, a) = (s.gyro, s.accel);
        let _ = writeln!(csv, "{ns},{},{},{},{},{},{}", w.x, w.y, w.z, a.x, a.y, a.z);
    }
    write_file(&dir.join("data.csv"), csv.as_bytes(), summary)?;
    let imu = &sim.scenario.imu;
    let n = &imu.noise;
    let extra = format!(
        "rate_hz: {}\n\n# inertial sensor noise model parameters (static)\n\
         gyroscope_noise_density: {}     # [ rad / s / sqrt(Hz) ]   ( gyro \"white noise\" )\n\
         gyroscope_random_walk: {}       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )\n\
         accelerometer_noise_density: {}  # [ m / s^2 / sqrt(Hz) ]   ( accel \"white noise\" )\n\
         accelerometer_random_walk: {}    # [ m / s^3 / sqrt(Hz) ].  ( accel bias diffusion )\n\
         gravity: [{}, {}, {}]\n",
        imu.rate_hz,
        n.gyro_noise_density,
        n.gyro_random_walk,
        n.accel_noise_density,
        n.accel_random_walk,
        imu.gravity.x,
        imu.gravity.y,
        imu.gravity.z
    );
    write_identity_yaml(&dir, "imu", &extra, summary)?;
    summary.imu_samples = sim.imu.len();
    Ok(())
}

fn write_ground_truth(sim: &Simulation, mav: &Path, summary: &mut Summary) -> Result<()> {
    let dir = mav.join("state_groundtruth_estimate0");
    create_dir(&dir)?;
    let mut csv = String::from(
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n",
    );
    for (&ns, bias) in sim.imu_stamps.iter().zip(&sim.imu_biases) {
        let s = sim.state(ns);
        let (p, v, bg, ba) = (s.position, s.velocity, bias.gyro, bias.accel);
        let [qw, qx, qy, qz] = canonical(&s.rotation);
        let _ = writeln!(
            csv,
            "{ns},{},{},{},{qw},{qx},{qy},{qz},{},{},{},{},{},{},{},{},{}",
            p.x, p.y, p.z, v.x, v.y, v.z, bg.x, bg.y, bg.z, ba.x, ba.y, ba.z
        );
    }
    write_file(&dir.join("data.csv"), csv.as_bytes(), summary)?;
    write_identity_yaml(&dir, "visual-inertial", "", summary)
}

fn write_gnss(sim: &Simulation, mav: &Path, summary: &mut Summary) -> Result<()> {
    let Some(g) = &sim.scenario.gps else {
        return Ok(());
    };
    let dir = mav.join("gnss0");
    create_dir(&dir)?;
    let mut data = String::from(
        "#timestamp [ns],latitude [deg],longitude [deg],altitude [m],sigma_horizontal [m],sigma_vertical [m]\n",
    );
    let mut truth = String::from("#timestamp [ns],east [m],north [m],up [m],outlier\n");
    for ((ns, f), t) in sim.gps.iter().zip(&sim.gps_truth) {
        let p = &f.position;
        let _ = writeln!(
            data,
            "{ns},{},{},{},{},{}",
            p.latitude_deg(),
            p.longitude_deg(),
            p.altitude,
            g.sigma_horizontal,
            g.sigma_vertical
        );
        let e = t.antenna_enu;
        let _ = writeln!(
            truth,
            "{ns},{},{},{},{}",
            e.x,
            e.y,
            e.z,
            u8::from(t.outlier)
        );
    }
    write_file(&dir.join("data.csv"), data.as_bytes(), summary)?;
    write_file(&dir.join("truth.csv"), truth.as_bytes(), summary)?;
    let r = &g.reference;
    let extra = format!(
        "rate_hz: {}\nreference_wgs84: [{}, {}, {}] # latitude [deg], longitude [deg], altitude [m]\n\
         # The world frame W in the local ENU frame O at the reference (p_O = T_OW p_W).\nT_OW:\n  cols: 4\n  rows: 4\n{}\
         antenna_in_body: [{}, {}, {}]\nsigma_horizontal: {}\nsigma_vertical: {}\n",
        g.rate_hz,
        r.latitude_deg(),
        r.longitude_deg(),
        r.altitude,
        rows_yaml(&matrix_rows(&g.t_ow)),
        g.antenna.x,
        g.antenna.y,
        g.antenna.z,
        g.sigma_horizontal,
        g.sigma_vertical
    );
    write_identity_yaml(&dir, "gnss", &extra, summary)?;
    summary.gps_fixes = sim.gps.len();
    Ok(())
}
