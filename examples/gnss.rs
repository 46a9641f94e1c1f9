//! The GPS fallback over a vision outage, and the speed of geodetic → ENU.
//!
//! ```text
//! cargo run --release --example gnss -- [MAV0_DIR] [--outage-start S] [--outage S]
//!     [--seconds S] [--seed N] [--points N] [--geojson OUT] [--kml OUT] [--json]
//! ```
//!
//! Without a directory, slam-sim's `outdoor-gps` sequence is generated in memory (IMU and GPS
//! only, no images). MAV0_DIR is a `mav0/` folder as `simulate --scenario outdoor-gps` writes
//! it: `imu0/data.csv`, `gnss0/data.csv`, `state_groundtruth_estimate0/data.csv` (EuRoC
//! columns). The ENU reference is chosen by the validator from the first agreeing fixes; `T_wo`
//! is aligned (4-DoF, 20 s window) between the ground-truth antenna positions, standing in for
//! the tracked SLAM poses, and the validated fixes before the outage; the filter starts from the
//! ground truth at the outage start with VIO-sized errors (0.3° attitude, 8 cm, 4 cm/s, biases
//! off by 3e-4 rad/s and 0.03 m/s²) and runs with GPS, and a second one without. Reported: the
//! position RMS and worst heading error against the ground truth, the final position σ of both,
//! the fixes used/rejected, and the time of geodetic → ENU over `--points` points (best of 5,
//! columns and batch on rayon's pool, single-point loop).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::json;
use slam_gnss::align::{Aligner, AlignmentConfig, AlignmentPair};
use slam_gnss::csv::read_fix_csv;
use slam_gnss::export::{write_geojson, write_kml};
use slam_gnss::{
    FallbackFilter, FilterConfig, Geodetic, GnssFix, GpsFallback, GpsOutcome, InitialSigmas,
    LocalFrame, ValidationConfig, Validator,
};
use slam_optim::lie::{LieGroup, So3};
use slam_preint::{ImuBias, ImuSample, NavState};
use slam_sim::{Scenario, Simulation};

#[derive(Parser)]
#[command(about = "GPS/IMU fallback over a vision outage, and geodetic -> ENU speed")]
struct Args {
    /// A `mav0/` folder with imu0, gnss0 and state_groundtruth_estimate0; none: simulate.
    mav0: Option<PathBuf>,
    /// Start of the vision outage, s from the first IMU sample.
    #[arg(long, default_value_t = 24.0)]
    outage_start: f64,
    /// Length of the outage, s.
    #[arg(long, default_value_t = 10.0)]
    outage: f64,
    /// Length of the simulated sequence, s.
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Seed of the simulated sequence.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Points of the geodetic -> ENU timing (0: skip).
    #[arg(long, default_value_t = 1_000_000)]
    points: usize,
    /// Write the estimated trajectory during the outage as GeoJSON.
    #[arg(long)]
    geojson: Option<PathBuf>,
    /// Write it as KML.
    #[arg(long)]
    kml: Option<PathBuf>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Ground truth at one IMU instant.
struct Truth {
    position: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    velocity: Vector3<f64>,
    bias: ImuBias,
}

/// What the run needs, from the simulator or from files; times in seconds.
struct Sequence {
    imu: Vec<ImuSample>,
    /// Per IMU sample.
    truth: Vec<Truth>,
    fixes: Vec<GnssFix>,
    antenna: Vector3<f64>,
    gravity: Vector3<f64>,
}

fn simulated(seconds: f64, seed: u64) -> Result<Sequence, Box<dyn std::error::Error>> {
    let scenario = Scenario::preset("outdoor-gps", seconds, seed)?;
    let sim = Simulation::new(&scenario)?;
    let g = scenario.gps.clone().ok_or("outdoor-gps without GPS")?;
    let truth = sim
        .imu
        .iter()
        .zip(&sim.imu_biases)
        .map(|(s, &bias)| {
            let st = scenario.trajectory.state(s.t);
            Truth {
                position: st.position,
                rotation: st.rotation,
                velocity: st.velocity,
                bias,
            }
        })
        .collect();
    Ok(Sequence {
        imu: sim.imu.clone(),
        truth,
        fixes: sim.gps.iter().map(|&(_, fix)| fix).collect(),
        antenna: g.antenna,
        gravity: scenario.imu.gravity,
    })
}

/// Rows of numbers of a EuRoC csv (comment lines skipped), the first column as integer ns.
fn euroc_rows(path: &Path, columns: usize) -> Result<Vec<(i64, Vec<f64>)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty())
        .map(|(i, l)| {
            let cells: Vec<&str> = l.split(',').map(str::trim).collect();
            let bad = || format!("{}:{}: expected {columns} numbers", path.display(), i + 1);
            if cells.len() < columns {
                return Err(bad());
            }
            let ns = cells[0].parse().map_err(|_| bad())?;
            let v = cells[1..columns]
                .iter()
                .map(|c| c.parse::<f64>().map_err(|_| bad()))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((ns, v))
        })
        .collect()
}

fn from_files(mav0: &Path) -> Result<Sequence, Box<dyn std::error::Error>> {
    let imu_rows = euroc_rows(&mav0.join("imu0/data.csv"), 7)?;
    let gt_rows = euroc_rows(&mav0.join("state_groundtruth_estimate0/data.csv"), 17)?;
    let first = imu_rows.first().ok_or("imu0/data.csv is empty")?.0;
    let secs = |ns: i64| (ns - first) as f64 * 1e-9;
    let imu: Vec<ImuSample> = imu_rows
        .iter()
        .map(|(ns, v)| {
            ImuSample::new(
                secs(*ns),
                Vector3::new(v[0], v[1], v[2]),
                Vector3::new(v[3], v[4], v[5]),
            )
        })
        .collect();
    // The ground truth nearest to each IMU stamp.
    let truth = imu_rows
        .iter()
        .map(|(ns, _)| {
            let k = gt_rows
                .partition_point(|(g, _)| g < ns)
                .min(gt_rows.len() - 1);
            let v = &gt_rows[k].1;
            Truth {
                position: Vector3::new(v[0], v[1], v[2]),
                rotation: UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    v[3], v[4], v[5], v[6],
                )),
                velocity: Vector3::new(v[7], v[8], v[9]),
                bias: ImuBias::new(
                    Vector3::new(v[10], v[11], v[12]),
                    Vector3::new(v[13], v[14], v[15]),
                ),
            }
        })
        .collect();
    let mut fixes = read_fix_csv(mav0.join("gnss0/data.csv"))?;
    let offset = first as f64 * 1e-9;
    for f in &mut fixes {
        f.t -= offset;
    }
    Ok(Sequence {
        imu,
        truth,
        fixes,
        // slam-sim's lever arm (gnss0/sensor.yaml: antenna_in_body).
        antenna: Vector3::new(0.0, 0.0, 0.1),
        gravity: Vector3::new(0.0, 0.0, -9.81),
    })
}

/// Heading error about world z, rad.
fn heading_error(estimate: &So3, truth: &UnitQuaternion<f64>) -> f64 {
    let e = estimate.matrix() * truth.to_rotation_matrix().matrix().transpose();
    e[(1, 0)].atan2(e[(0, 0)])
}

/// Best of 5 wall-clock times of `f`, seconds.
fn best_of_5(mut f: impl FnMut()) -> f64 {
    (0..5)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let seq = match &args.mav0 {
        Some(dir) => from_files(dir)?,
        None => simulated(args.seconds, args.seed)?,
    };
    let (t_start, t_end) = (args.outage_start, args.outage_start + args.outage);

    // Tracking: reference from agreeing fixes, T_wo from the pairs of the last 20 s.
    let mut validator = Validator::new(ValidationConfig::default());
    let mut aligner = Aligner::new(AlignmentConfig {
        window: 20.0,
        ..Default::default()
    });
    let mut rejected_before = 0;
    for f in seq.fixes.iter().filter(|f| f.t < t_start) {
        let Some(k) = seq.imu.iter().position(|s| s.t >= f.t) else {
            break;
        };
        let tr = &seq.truth[k];
        match validator.check(f, None) {
            Ok(v) => aligner.push(AlignmentPair {
                t: f.t,
                slam: tr.position + tr.rotation * seq.antenna,
                enu: v.enu,
                weight: 1.0 / v.covariance[(0, 0)],
            })?,
            Err(_) => rejected_before += 1,
        }
    }
    let alignment = aligner.estimate()?;
    let frame: LocalFrame = *validator
        .frame()
        .ok_or("no GPS reference before the outage")?;

    // The last tracked state, with VIO-sized errors.
    let k0 = seq
        .imu
        .iter()
        .position(|s| s.t >= t_start)
        .ok_or("the outage starts after the data")?;
    let tr = &seq.truth[k0];
    let state = NavState::new(
        So3::from_quaternion(tr.rotation).compose(&So3::exp(&Vector3::new(0.003, -0.003, 0.005))),
        tr.position + Vector3::new(0.05, -0.05, 0.03),
        tr.velocity + Vector3::new(0.03, -0.02, 0.01),
    );
    let bias = ImuBias::new(
        tr.bias.gyro + Vector3::new(2e-4, -2e-4, 3e-4),
        tr.bias.accel + Vector3::new(0.02, -0.02, 0.03),
    );
    let config = FilterConfig {
        lever_arm: seq.antenna,
        gravity: seq.gravity,
        ..FilterConfig::new(alignment.t_wo)
    };
    let t0 = seq.imu[k0].t;
    let cov = InitialSigmas::default().covariance();
    let filter = FallbackFilter::new(config, t0, state, bias, cov)?;
    let mut blind = filter.clone();
    let mut fallback = GpsFallback::new(
        Validator::with_reference(ValidationConfig::default(), frame),
        filter,
    )?;

    let mut fixes = seq
        .fixes
        .iter()
        .filter(|f| f.t > t0 && f.t <= t_end)
        .peekable();
    let (mut sum2, mut n, mut worst_heading, mut blind_err) = (0.0, 0usize, 0.0f64, 0.0);
    let mut enu_track = Vec::new();
    let mut rejections = std::collections::BTreeMap::<String, usize>::new();
    for (s, tr) in seq.imu.iter().zip(&seq.truth).skip(k0) {
        if s.t > t_end {
            break;
        }
        while let Some(f) = fixes.next_if(|f| f.t <= s.t) {
            if let GpsOutcome::Rejected(r) = fallback.gps(f)? {
                let kind = format!("{r:?}");
                let kind = kind.split([' ', '(', '{']).next().unwrap_or("").to_string();
                *rejections.entry(kind).or_default() += 1;
            }
        }
        fallback.imu(s)?;
        blind.propagate(s)?;
        let est = fallback.estimate();
        sum2 += (est.pose.translation - tr.position).norm_squared();
        n += 1;
        worst_heading = worst_heading.max(heading_error(&est.pose.rotation, &tr.rotation).abs());
        blind_err = (blind.estimate().pose.translation - tr.position).norm();
        enu_track.push(alignment.t_wo.inverse_act(&est.pose.translation));
    }
    if n == 0 {
        return Err("no IMU samples in the outage".into());
    }
    let rms = (sum2 / n as f64).sqrt();
    let sigma = |e: &slam_gnss::PoseEstimate| e.covariance.fixed_view::<3, 3>(3, 3).trace().sqrt();
    let (used, rejected) = fallback.counts();
    if let Some(p) = &args.geojson {
        write_geojson(p, &frame, &enu_track, "GPS fallback")?;
    }
    if let Some(p) = &args.kml {
        write_kml(p, &frame, &enu_track, "GPS fallback")?;
    }

    // Geodetic -> ENU speed on the grid of tools/fixtures/gnss/time_pymap3d.py.
    let (batch_s, serial_s, columns_s) = if args.points > 0 {
        let o = Geodetic::from_degrees(47.376887, 8.547657, 490.0)?;
        let zurich = LocalFrame::new(o)?;
        let pts: Vec<Geodetic> = (0..args.points)
            .map(|i| Geodetic {
                latitude: (o.latitude_deg() + ((i * 7919) % 1000) as f64 / 1000.0 * 0.018 - 0.009)
                    .to_radians(),
                longitude: (o.longitude_deg() + ((i * 104_729) % 1000) as f64 / 1000.0 * 0.027
                    - 0.0135)
                    .to_radians(),
                altitude: o.altitude + (i % 500) as f64,
            })
            .collect();
        let mut out = vec![Vector3::zeros(); pts.len()];
        let batch = best_of_5(|| {
            zurich
                .geodetic_to_enu_batch(&pts, &mut out)
                .expect("equal lengths");
        });
        let serial = best_of_5(|| {
            for (o, p) in out.iter_mut().zip(&pts) {
                *o = zurich.geodetic_to_enu(std::hint::black_box(p));
            }
        });
        let lat: Vec<f64> = pts.iter().map(|p| p.latitude).collect();
        let lon: Vec<f64> = pts.iter().map(|p| p.longitude).collect();
        let alt: Vec<f64> = pts.iter().map(|p| p.altitude).collect();
        let mut enu = [
            vec![0.0; pts.len()],
            vec![0.0; pts.len()],
            vec![0.0; pts.len()],
        ];
        let columns = best_of_5(|| {
            let [e, n, u] = &mut enu;
            zurich
                .geodetic_to_enu_columns(&lat, &lon, &alt, e, n, u)
                .expect("equal lengths");
        });
        (Some(batch), Some(serial), Some(columns))
    } else {
        (None, None, None)
    };

    let report = json!({
        "source": args.mav0.as_ref().map_or("simulated outdoor-gps".to_string(), |p| p.display().to_string()),
        "outage_s": [t0, t_end],
        "alignment": {
            "yaw_deg": alignment.t_wo.rotation.log()[2].to_degrees(),
            "yaw_sigma_deg": alignment.rotation_sigma.to_degrees(),
            "rms_m": alignment.rms,
            "pairs": alignment.pairs,
            "observable": alignment.observable,
            "fixes_rejected_while_tracking": rejected_before,
        },
        "with_gps": {
            "position_rms_m": rms,
            "max_heading_error_deg": worst_heading.to_degrees(),
            "final_position_sigma_m": sigma(&fallback.estimate()),
            "fixes_used": used,
            "fixes_rejected": rejected,
            "rejections": rejections,
        },
        "without_gps": {
            "final_position_error_m": blind_err,
            "final_position_sigma_m": sigma(&blind.estimate()),
        },
        "geodetic_to_enu": {
            "points": args.points,
            "batch_s": batch_s,
            "serial_s": serial_s,
            "columns_s": columns_s,
            "threads": rayon::current_num_threads(),
        },
    });
    if args.json {
        println!("{report}");
    } else {
        println!(
            "T_wo: yaw {:.3} deg (sigma {:.4} deg, {} pairs, observable: {}), residual {:.2} m",
            alignment.t_wo.rotation.log()[2].to_degrees(),
            alignment.rotation_sigma.to_degrees(),
            alignment.pairs,
            alignment.observable,
            alignment.rms
        );
        println!(
            "outage {t0:.2}-{t_end:.2} s with GPS: position RMS {rms:.3} m, max heading error {:.3} deg, final sigma {:.2} m, fixes used {used}, rejected {rejected} {rejections:?}",
            worst_heading.to_degrees(),
            sigma(&fallback.estimate())
        );
        println!(
            "without GPS: final error {blind_err:.2} m, final sigma {:.2} m",
            sigma(&blind.estimate())
        );
        if let (Some(b), Some(s), Some(c)) = (batch_s, serial_s, columns_s) {
            println!(
                "geodetic -> ENU over {} points: columns {:.2} ms and batch {:.2} ms ({} threads), serial {:.2} ms",
                args.points,
                c * 1e3,
                b * 1e3,
                rayon::current_num_threads(),
                s * 1e3
            );
        }
    }
    Ok(())
}
