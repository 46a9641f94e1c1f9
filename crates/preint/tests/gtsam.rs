//! Agreement with GTSAM 4.3's manifold preintegration (fixtures made by
//! tools/fixtures/preint/gtsam_preint.py): deltas to 1e-9, covariances to 1e-6 relative,
//! predictions to 1e-9, on synthetic streams and on real EuRoC IMU data.

mod common;

use common::*;
use nalgebra::Vector3;
use slam_optim::lie::{LieGroup, So3};
use slam_preint::{ImuSample, NavState, Preintegrated, PreintegrationParams};

fn check_deltas(name: &str, p: &Preintegrated, g: &serde_json::Value) {
    assert!(
        (p.dt() - g["dt"].as_f64().unwrap()).abs() < 1e-12,
        "{name} dt"
    );
    let dr = (p.delta_rotation_matrix() - mat3(&g["rotation"])).amax();
    let dp = (p.delta_position() - vec3(&g["position"])).amax();
    let dv = (p.delta_velocity() - vec3(&g["velocity"])).amax();
    assert!(
        dr < 1e-9 && dp < 1e-9 && dv < 1e-9,
        "{name}: ΔR {dr:e} Δp {dp:e} Δv {dv:e}"
    );
    let cov = relative_error(&covariance_in_gtsam(p), &matrix(&g["covariance"]));
    assert!(cov < 1e-6, "{name}: covariance relative error {cov:e}");
}

#[test]
fn synthetic_streams_match_gtsam() {
    let f = fixture("synthetic.json");
    let gravity = f["gravity"].as_f64().unwrap();
    for s in f["streams"].as_array().unwrap() {
        let name = s["name"].as_str().unwrap();
        let params = PreintegrationParams::new(noise(&s["noise"]))
            .with_gravity(Vector3::new(0.0, 0.0, -gravity));
        let mut p = Preintegrated::new(params, bias(&s["bias_hat"]));
        let mut c = Preintegrated::new_combined(params, bias(&s["bias_hat"]));
        for step in s["steps"].as_array().unwrap() {
            let sample = ImuSample::new(0.0, vec3(&step["gyro"]), vec3(&step["accel"]));
            let dt = step["dt"].as_f64().unwrap();
            p.integrate(&sample, dt).unwrap();
            c.integrate(&sample, dt).unwrap();
        }
        check_deltas(name, &p, &s["gtsam"]);
        let comb = relative_error(
            &combined_covariance_in_gtsam(&c),
            &matrix(&s["combined_covariance"]),
        );
        assert!(
            comb < 1e-6,
            "{name}: combined covariance relative error {comb:e}"
        );

        let pr = &s["predict"];
        let si = &pr["state_i"];
        let state_i = NavState::new(
            So3::from_matrix(&mat3(&si["rotation"])),
            vec3(&si["position"]),
            vec3(&si["velocity"]),
        );
        let got = p.predict(&state_i, &bias(&pr["bias"]));
        let dr = (got.rotation.matrix() - mat3(&pr["rotation"])).amax();
        let dp = (got.position - vec3(&pr["position"])).amax();
        let dv = (got.velocity - vec3(&pr["velocity"])).amax();
        assert!(
            dr < 1e-9 && dp < 1e-9 && dv < 1e-9,
            "{name} predict: {dr:e} {dp:e} {dv:e}"
        );
    }
}

/// A ground-truth row: time, then EuRoC's values (position, quaternion w x y z, velocity, gyro
/// bias, accel bias).
type GroundTruth = (f64, Vec<f64>);

/// The EuRoC V1_02_medium record: IMU samples with times relative to the first IMU stamp, and
/// ground-truth rows (time, values) on the same clock.
fn euroc_v1_02() -> Option<(Vec<ImuSample>, Vec<GroundTruth>)> {
    let dir = std::env::var_os("SLAM_DATA_DIR")?;
    let mav0 = std::path::Path::new(&dir).join("euroc/V1_02_medium_imu_gt/mav0");
    let imu = read_euroc_csv(&mav0.join("imu0/data.csv"));
    let gt = read_euroc_csv(&mav0.join("gt0/data.csv"));
    let ns0 = imu[0].0;
    let secs = |ns: i64| (ns - ns0) as f64 * 1e-9;
    let samples = imu
        .iter()
        .map(|(ns, v)| {
            ImuSample::new(
                secs(*ns),
                Vector3::new(v[0], v[1], v[2]),
                Vector3::new(v[3], v[4], v[5]),
            )
        })
        .collect();
    let gt = gt.into_iter().map(|(ns, v)| (secs(ns), v)).collect();
    Some((samples, gt))
}

#[test]
#[ignore = "needs SLAM_DATA_DIR"]
fn euroc_windows_match_gtsam_and_ground_truth() {
    let (samples, gt) = euroc_v1_02().expect("SLAM_DATA_DIR is set");
    let f = fixture("euroc_windows.json");
    let params = PreintegrationParams::new(noise(&f["noise"])).with_gravity(Vector3::new(
        0.0,
        0.0,
        -f["gravity"].as_f64().unwrap(),
    ));
    let in_range: Vec<_> = gt
        .iter()
        .filter(|(t, _)| *t >= samples[0].t && *t <= samples[samples.len() - 1].t)
        .collect();
    let windows = f["windows"].as_array().unwrap();
    let (mut rot, mut vel, mut pos) = (vec![], vec![], vec![]);
    for (w_index, w) in windows.iter().enumerate() {
        let (ti, gi) = in_range[w["start_index"].as_u64().unwrap() as usize];
        let (tj, gj) = in_range[w["end_index"].as_u64().unwrap() as usize];
        assert_eq!(*ti, w["t_start"].as_f64().unwrap());
        let b = slam_preint::ImuBias::new(
            Vector3::new(gi[10], gi[11], gi[12]),
            Vector3::new(gi[13], gi[14], gi[15]),
        );
        let mut p = Preintegrated::new(params, b);
        p.integrate_between(&samples, *ti, *tj).unwrap();
        assert_eq!(p.len() as u64, w["steps"].as_u64().unwrap());
        check_deltas(&format!("window {w_index}"), &p, &w["gtsam"]);
        if let Some(expected) = w.get("combined_covariance") {
            let mut c = Preintegrated::new_combined(params, b);
            c.integrate_between(&samples, *ti, *tj).unwrap();
            let e = relative_error(&combined_covariance_in_gtsam(&c), &matrix(expected));
            assert!(e < 1e-6, "window {w_index}: combined covariance {e:e}");
        }
        let state = |g: &[f64]| {
            NavState::new(
                So3::from_wxyz(g[3], g[4], g[5], g[6]).unwrap(),
                Vector3::new(g[0], g[1], g[2]),
                Vector3::new(g[7], g[8], g[9]),
            )
        };
        let (si, sj) = (state(gi), state(gj));
        let pred = p.predict(&si, &b);
        rot.push(sj.rotation.minus(&pred.rotation).norm().to_degrees());
        vel.push((pred.velocity - sj.velocity).norm());
        pos.push((pred.position - sj.position).norm());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let summary = &f["summary"];
    for (name, values) in [
        ("rotation_error_deg", &mut rot),
        ("velocity_error", &mut vel),
        ("position_error", &mut pos),
    ] {
        let ours = median(values);
        let max = values.last().copied().unwrap();
        let theirs = summary[name]["median"].as_f64().unwrap();
        println!("{name}: median {ours:.6} (GTSAM {theirs:.6}), max {max:.6}");
        assert!(
            ours <= theirs * 1.05,
            "{name}: median {ours} vs GTSAM {theirs}"
        );
    }
}
