//! The two models of a monocular start, estimated from pixel correspondences `x1 ↔ x2` alone:
//! the fundamental matrix `F₂₁` (`x₂ᵀ F₂₁ x₁ = 0`, any scene) by the normalised eight-point
//! algorithm, and the homography `H₂₁` (`x₂ ~ H₂₁ x₁`, a plane or a pure rotation) by the
//! normalised DLT; their per-correspondence errors; and the camera motions each one admits
//! (four from the essential matrix, eight from the homography after Faugeras and Lustman).

use nalgebra::{Matrix3, SMatrix, SymmetricEigen, Vector2, Vector3};
use slam_optim::lie::{Se3, So3};

/// The fundamental matrix of at least eight correspondences (pixels of view 1 and view 2) by
/// the normalised eight-point algorithm: each view's points centred and scaled to a mean
/// absolute deviation of 1 per axis, the least-squares null vector, rank 2 enforced, then
/// undone. `None` with fewer than eight, or when the points are degenerate (all equal).
pub fn fundamental_eight_point(x1: &[Vector2<f64>], x2: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    if x1.len() < 8 || x1.len() != x2.len() {
        return None;
    }
    let (n1, t1) = normalise(x1)?;
    let (n2, t2) = normalise(x2)?;
    let rows = n1.iter().zip(&n2).map(|(a, b)| {
        [
            b.x * a.x,
            b.x * a.y,
            b.x,
            b.y * a.x,
            b.y * a.y,
            b.y,
            a.x,
            a.y,
            1.0,
        ]
    });
    let f = null_vector(rows)?;
    let svd = f.svd(true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    let mut d = svd.singular_values;
    sort_descending(&mut u, &mut d, &mut v_t);
    d[2] = 0.0;
    let f = u * Matrix3::from_diagonal(&d) * v_t;
    finite(t2.transpose() * f * t1)
}

/// The homography of at least four correspondences by the normalised DLT (each view
/// normalised as in [`fundamental_eight_point`]). `None` with fewer than four, or degenerate
/// points.
pub fn homography_dlt(x1: &[Vector2<f64>], x2: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    if x1.len() < 4 || x1.len() != x2.len() {
        return None;
    }
    let (n1, t1) = normalise(x1)?;
    let (n2, t2) = normalise(x2)?;
    let rows = n1.iter().zip(&n2).flat_map(|(a, b)| {
        [
            [0.0, 0.0, 0.0, -a.x, -a.y, -1.0, b.y * a.x, b.y * a.y, b.y],
            [a.x, a.y, 1.0, 0.0, 0.0, 0.0, -b.x * a.x, -b.x * a.y, -b.x],
        ]
    });
    let h = null_vector(rows)?;
    finite(t2.try_inverse()? * h * t1)
}

/// Squared transfer errors (pixels²) of a correspondence under a homography:
/// `(|x1 − H₁₂ x2|², |x2 − H₂₁ x1|²)`, `h_12` the inverse of `h_21`. Infinite for a point the
/// homography sends to infinity.
pub fn transfer_errors(
    h_21: &Matrix3<f64>,
    h_12: &Matrix3<f64>,
    x1: &Vector2<f64>,
    x2: &Vector2<f64>,
) -> (f64, f64) {
    let transfer = |h: &Matrix3<f64>, x: &Vector2<f64>, to: &Vector2<f64>| {
        let p = h * x.push(1.0);
        if p.z.abs() < f64::EPSILON {
            return f64::INFINITY;
        }
        (p.xy() / p.z - to).norm_squared()
    };
    (transfer(h_12, x2, x1), transfer(h_21, x1, x2))
}

/// Squared distances (pixels²) of a correspondence to its epipolar lines under `F₂₁`:
/// `(x1 to the line Fᵀx2, x2 to the line F x1)`.
pub fn epipolar_errors(f_21: &Matrix3<f64>, x1: &Vector2<f64>, x2: &Vector2<f64>) -> (f64, f64) {
    let (h1, h2) = (x1.push(1.0), x2.push(1.0));
    let distance = |line: Vector3<f64>, x: &Vector3<f64>| {
        let norm = line.x * line.x + line.y * line.y;
        if norm < f64::MIN_POSITIVE {
            return f64::INFINITY;
        }
        line.dot(x).powi(2) / norm
    };
    (
        distance(f_21.transpose() * h2, &h1),
        distance(f_21 * h1, &h2),
    )
}

/// The four motions `T₂₁` (unit translation) an essential matrix `E₂₁ = [t]ₓ R` admits: the two
/// rotations `U W Vᵀ`, `U Wᵀ Vᵀ` (made proper) with `±t`, `t` the left null direction. Only one
/// puts the points in front of both cameras; the caller triangulates to find it.
pub fn essential_motions(e_21: &Matrix3<f64>) -> Option<[Se3; 4]> {
    let svd = e_21.svd(true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    let mut d = svd.singular_values;
    sort_descending(&mut u, &mut d, &mut v_t);
    let t = u.column(2).normalize();
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let proper = |r: Matrix3<f64>| if r.determinant() < 0.0 { -r } else { r };
    let r1 = So3::from_matrix(&proper(u * w * v_t));
    let r2 = So3::from_matrix(&proper(u * w.transpose() * v_t));
    Some([
        Se3::new(r1, t),
        Se3::new(r2, t),
        Se3::new(r1, -t),
        Se3::new(r2, -t),
    ])
}

/// The eight motions `T₂₁` (unit translation) a calibrated homography `A = K⁻¹ H₂₁ K` of a
/// plane admits (Faugeras and Lustman 1988: four with `d' = d₂`, four with `d' = −d₂`, the
/// singular values `d₁ ≥ d₂ ≥ d₃` of `A`); the visibility of the points decides between them.
/// `None` when two singular values coincide: a pure rotation (all three equal) or a motion
/// along the plane's normal, which the homography cannot tell apart.
pub fn homography_motions(a: &Matrix3<f64>) -> Option<[Se3; 8]> {
    let svd = a.svd(true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    let mut d = svd.singular_values;
    sort_descending(&mut u, &mut d, &mut v_t);
    let s = u.determinant() * v_t.determinant();
    let (d1, d2, d3) = (d[0], d[1], d[2]);
    if !(d1 / d2 >= 1.00001 && d2 / d3 >= 1.00001) {
        return None;
    }
    let x1 = ((d1 * d1 - d2 * d2) / (d1 * d1 - d3 * d3)).sqrt();
    let x3 = ((d2 * d2 - d3 * d3) / (d1 * d1 - d3 * d3)).sqrt();
    let root = ((d1 * d1 - d2 * d2) * (d2 * d2 - d3 * d3)).sqrt();
    let mut motions = [Se3::new(So3::from_matrix(&Matrix3::identity()), Vector3::zeros()); 8];
    let signs = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
    for (i, (e1, e3)) in signs.into_iter().enumerate() {
        // d' = d₂: a rotation about the second axis by θ.
        let (cos, sin) = (
            (d2 * d2 + d1 * d3) / ((d1 + d3) * d2),
            e1 * e3 * root / ((d1 + d3) * d2),
        );
        let r = Matrix3::new(cos, 0.0, -sin, 0.0, 1.0, 0.0, sin, 0.0, cos);
        let t = u * Vector3::new(e1 * x1, 0.0, -e3 * x3) * (d1 - d3);
        motions[i] = motion(s * u * r * v_t, t)?;
        // d' = −d₂: a reflection composed with a rotation by φ.
        let (cos, sin) = (
            (d1 * d3 - d2 * d2) / ((d1 - d3) * d2),
            e1 * e3 * root / ((d1 - d3) * d2),
        );
        let r = Matrix3::new(cos, 0.0, sin, 0.0, -1.0, 0.0, sin, 0.0, -cos);
        let t = u * Vector3::new(e1 * x1, 0.0, e3 * x3) * (d1 + d3);
        motions[4 + i] = motion(s * u * r * v_t, t)?;
    }
    Some(motions)
}

/// `T₂₁` from a rotation matrix and a translation, normalised to unit length.
fn motion(r: Matrix3<f64>, t: Vector3<f64>) -> Option<Se3> {
    let t = t.try_normalize(f64::EPSILON)?;
    Some(Se3::new(So3::from_matrix(&r), t))
}

/// Hartley's normalisation as ORB-SLAM2 does it: the points centred on their mean and each
/// axis scaled by the inverse mean absolute deviation; the points and the transform `T`.
fn normalise(points: &[Vector2<f64>]) -> Option<(Vec<Vector2<f64>>, Matrix3<f64>)> {
    let n = points.len() as f64;
    let mean = points.iter().sum::<Vector2<f64>>() / n;
    let deviation = points
        .iter()
        .map(|p| (p - mean).abs())
        .sum::<Vector2<f64>>()
        / n;
    if !(deviation.x > 0.0 && deviation.y > 0.0) {
        return None;
    }
    let (sx, sy) = (1.0 / deviation.x, 1.0 / deviation.y);
    let normalised = points
        .iter()
        .map(|p| Vector2::new((p.x - mean.x) * sx, (p.y - mean.y) * sy))
        .collect();
    let t = Matrix3::new(sx, 0.0, -mean.x * sx, 0.0, sy, -mean.y * sy, 0.0, 0.0, 1.0);
    Some((normalised, t))
}

/// The unit vector `h` minimising `Σ (aᵢ · h)²` over the rows, as a row-major 3x3 matrix: the
/// eigenvector of the smallest eigenvalue of `AᵀA` (accumulated without forming `A`, so any
/// number of rows costs no allocation).
fn null_vector(rows: impl Iterator<Item = [f64; 9]>) -> Option<Matrix3<f64>> {
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for row in rows {
        let a = SMatrix::<f64, 9, 1>::from_row_slice(&row);
        ata += a * a.transpose();
    }
    let eigen = SymmetricEigen::new(ata);
    let (smallest, _) = eigen
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let h = eigen.eigenvectors.column(smallest);
    Some(Matrix3::from_row_slice(h.as_slice()))
}

/// Orders an SVD's singular values (and the vectors with them) from the largest down.
fn sort_descending(u: &mut Matrix3<f64>, d: &mut Vector3<f64>, v_t: &mut Matrix3<f64>) {
    for i in 0..3 {
        for j in i + 1..3 {
            if d[j] > d[i] {
                d.swap_rows(i, j);
                u.swap_columns(i, j);
                v_t.swap_rows(i, j);
            }
        }
    }
}

/// `m` when all its entries are finite.
fn finite(m: Matrix3<f64>) -> Option<Matrix3<f64>> {
    m.iter().all(|v| v.is_finite()).then_some(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::fundamental;
    use nalgebra::Vector6;
    use proptest::prelude::*;
    use slam_optim::lie::LieGroup;

    fn k() -> Matrix3<f64> {
        Matrix3::new(400.0, 0.0, 320.0, 0.0, 410.0, 240.0, 0.0, 0.0, 1.0)
    }

    fn pixel(t_cw: &Se3, p: &Vector3<f64>) -> Vector2<f64> {
        let x = k() * t_cw.act(p);
        x.xy() / x.z
    }

    /// `n` points of a box in front of the first camera (`plane`: on the plane z = 4 + 0.3 x).
    fn points(seed: &[f64], plane: bool) -> Vec<Vector3<f64>> {
        seed.chunks(3)
            .map(|c| {
                let (x, y) = (c[0] * 2.0, c[1] * 1.5);
                let z = if plane {
                    4.0 + 0.3 * x
                } else {
                    3.0 + 4.0 * c[2].abs()
                };
                Vector3::new(x, y, z)
            })
            .collect()
    }

    fn same_motion(a: &Se3, b: &Se3) -> bool {
        let dr = a.rotation.inverse().compose(&b.rotation).angle();
        dr < 1e-6 && (a.translation.normalize() - b.translation.normalize()).norm() < 1e-6
    }

    proptest! {
        #[test]
        fn estimators_fit_exact_correspondences(
            seed in proptest::collection::vec(-1.0f64..1.0, 36),
            xi in proptest::array::uniform6(-0.3f64..0.3),
        ) {
            let t_21 = Se3::exp(&Vector6::from(xi));
            prop_assume!(t_21.translation.norm() > 0.05);
            // A general scene: every correspondence on its epipolar lines.
            let scene = points(&seed, false);
            let (x1, x2): (Vec<_>, Vec<_>) =
                scene.iter().map(|p| (pixel(&Se3::identity(), p), pixel(&t_21, p))).unzip();
            let f = fundamental_eight_point(&x1, &x2).unwrap();
            for (a, b) in x1.iter().zip(&x2) {
                let (e1, e2) = epipolar_errors(&f, a, b);
                prop_assert!(e1 < 1e-12 && e2 < 1e-12, "{e1} {e2}");
            }
            // The fundamental matrix of the poses is the same up to scale.
            let truth = fundamental(&Se3::identity(), &k(), &t_21, &k());
            let (f, truth) = (f / f.norm(), truth / truth.norm());
            prop_assert!((f - truth).norm().min((f + truth).norm()) < 1e-6);
            // A plane: every correspondence transferred exactly.
            let plane = points(&seed, true);
            let (x1, x2): (Vec<_>, Vec<_>) =
                plane.iter().map(|p| (pixel(&Se3::identity(), p), pixel(&t_21, p))).unzip();
            let h = homography_dlt(&x1, &x2).unwrap();
            let h_12 = h.try_inverse().unwrap();
            for (a, b) in x1.iter().zip(&x2) {
                let (e1, e2) = transfer_errors(&h, &h_12, a, b);
                prop_assert!(e1 < 1e-12 && e2 < 1e-12, "{e1} {e2}");
            }
        }
    }

    #[test]
    fn the_true_motion_is_among_the_hypotheses() {
        let t_21 = Se3::exp(&Vector6::new(0.02, -0.05, 0.01, 0.3, 0.05, -0.02));
        let r = t_21.rotation.matrix();
        let t = t_21.translation;
        let e = slam_optim::lie::hat(&t) * r;
        let motions = essential_motions(&e).unwrap();
        assert_eq!(motions.iter().filter(|m| same_motion(m, &t_21)).count(), 1);
        // The plane n·X = d of the first camera: H = R + t nᵀ / d.
        let (n, d) = (
            Vector3::new(-0.3, 0.0, 1.0).normalize(),
            4.0 / 1.09f64.sqrt(),
        );
        let a = r + t * n.transpose() / d;
        let motions = homography_motions(&a).unwrap();
        assert!(motions.iter().any(|m| same_motion(m, &t_21)));
        // A pure rotation has no translation to recover.
        assert!(homography_motions(&r).is_none());
    }
}
