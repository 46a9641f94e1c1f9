//! Shared helpers of the integration tests: fixture reading and GTSAM's coordinates.

#![allow(dead_code)]

use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};
use serde_json::Value;
use slam_preint::{ImuBias, ImuNoise, Preintegrated};

/// A fixture of tools/fixtures/preint.
pub fn fixture(name: &str) -> Value {
    let path = format!(
        "{}/../../tools/fixtures/preint/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).expect("fixture is JSON")
}

pub fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::from_iterator((0..3).map(|i| v[i].as_f64().expect("number")))
}

pub fn matrix(v: &Value) -> DMatrix<f64> {
    let rows = v.as_array().expect("rows");
    DMatrix::from_fn(rows.len(), rows.len(), |r, c| {
        v[r][c].as_f64().expect("number")
    })
}

pub fn mat3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| v[r][c].as_f64().expect("number"))
}

pub fn noise(v: &Value) -> ImuNoise {
    let f = |k: &str| v[k].as_f64().expect("noise number");
    ImuNoise::new(
        f("gyro_noise_density"),
        f("accel_noise_density"),
        f("gyro_random_walk"),
        f("accel_random_walk"),
    )
    .expect("valid noise")
}

pub fn bias(v: &Value) -> ImuBias {
    ImuBias::new(vec3(&v["gyro"]), vec3(&v["accel"]))
}

/// The map from our `[δθ, δp, δv (, δbg, δba)]` (Forster's coordinates, bias drift `b_j − b_i`)
/// to GTSAM's (`NavState` coordinates `Δp = Δp̂ + ΔR̂ δp`, bias `[ba, bg]` as `b_i − b_j`).
pub fn to_gtsam(delta_rotation: &Matrix3<f64>, dim: usize) -> DMatrix<f64> {
    let mut t = DMatrix::zeros(dim, dim);
    let rt = delta_rotation.transpose();
    t.view_mut((0, 0), (3, 3)).copy_from(&Matrix3::identity());
    t.view_mut((3, 3), (3, 3)).copy_from(&rt);
    t.view_mut((6, 6), (3, 3)).copy_from(&rt);
    if dim == 15 {
        t.view_mut((9, 12), (3, 3)).copy_from(&-Matrix3::identity());
        t.view_mut((12, 9), (3, 3)).copy_from(&-Matrix3::identity());
    }
    t
}

/// Our covariance in GTSAM's coordinates.
pub fn covariance_in_gtsam(p: &Preintegrated) -> DMatrix<f64> {
    let t = to_gtsam(&p.delta_rotation_matrix(), 9);
    let c: SMatrix<f64, 9, 9> = p.covariance();
    &t * DMatrix::from_column_slice(9, 9, c.as_slice()) * t.transpose()
}

/// Our 15×15 covariance in GTSAM's coordinates.
pub fn combined_covariance_in_gtsam(p: &Preintegrated) -> DMatrix<f64> {
    let t = to_gtsam(&p.delta_rotation_matrix(), 15);
    let c = p.combined_covariance().expect("combined");
    &t * DMatrix::from_column_slice(15, 15, c.as_slice()) * t.transpose()
}

/// `max |a − b| / max |b|`.
pub fn relative_error(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax()
}

/// A EuRoC csv (`#` header, integer ns stamp then numbers) as (ns, values) rows.
pub fn read_euroc_csv(path: &std::path::Path) -> Vec<(i64, Vec<f64>)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut parts = l.trim().split(',');
            let ns = parts.next().and_then(|s| s.parse().ok()).expect("stamp");
            (
                ns,
                parts.map(|s| s.trim().parse().expect("number")).collect(),
            )
        })
        .collect()
}
