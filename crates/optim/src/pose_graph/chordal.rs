//! The chordal initialisation of SE2 and SE3 pose graphs: rotations from the linear relaxation
//! of `R_j = R_i · R_ij` over all edges, projected onto the rotations, then positions from
//! `t_j − t_i = R_i · t_ij` by weighted linear least squares with the rotations held.

use super::linear::BlockLeastSquares;
use crate::error::Result;
use crate::g2o::{Edge, G2oPose};
use crate::lie::{LieGroup, Se2, Se3, So3};
use crate::variable::Variable;
use nalgebra::{Matrix2, Matrix3, SMatrix, UnitComplex, Vector2};

/// A pose type with a chordal initialisation ([`Se2`] and [`Se3`]).
pub trait ChordalPose<const N: usize>: LieGroup<N> + Variable + G2oPose {
    /// The chordal start of the vertices `given` joined by `edges` (`(from, to, edge)` with
    /// indices into `given`): the vertices with `known[i]` keep their pose and fix the gauge.
    fn chordal(
        given: &[Self],
        edges: &[(usize, usize, &Edge<Self, N>)],
        known: &[bool],
    ) -> Result<Vec<Self>>;
}

/// The solved poses, with the known ones exactly as given (not through the projection).
fn keep_known<G: Clone>(solved: impl Iterator<Item = G>, given: &[G], known: &[bool]) -> Vec<G> {
    solved
        .zip(given.iter().zip(known))
        .map(|(s, (g, &k))| if k { g.clone() } else { s })
        .collect()
}

/// The rotation weight of an edge: the mean of the diagonal of its rotation information (the
/// relaxation is isotropic, as in Carlone et al.).
fn rotation_weight<const D: usize>(information: SMatrix<f64, D, D>) -> f64 {
    information.trace() / D as f64
}

/// Positions given the rotations: `min Σ ‖t_j − t_i − R_i t_ij‖²` weighted by each edge's
/// translation information turned into the world frame (`R_i Ω_t R_iᵀ`).
fn positions<const D: usize>(
    rotations: &[SMatrix<f64, D, D>],
    given: Vec<SMatrix<f64, D, 1>>,
    edges: impl Iterator<Item = (usize, usize, SMatrix<f64, D, 1>, SMatrix<f64, D, D>)>,
    known: &[bool],
) -> Result<Vec<SMatrix<f64, D, 1>>> {
    let mut ls = BlockLeastSquares::<D, 1>::new(given, known);
    let (minus, plus) = (-SMatrix::<f64, D, D>::identity(), SMatrix::identity());
    for (i, j, t_ij, information) in edges {
        let r_wi = &rotations[i];
        let w = r_wi * information * r_wi.transpose();
        ls.add((i, &minus), (j, &plus), &w, &(r_wi * t_ij));
    }
    ls.solve()
}

impl ChordalPose<3> for Se2 {
    /// A planar rotation is the unit complex number `z = cos θ + i sin θ` and `z_j = z_i · z_ij`
    /// is linear in `z_i`: the relaxation drops `|z| = 1`, the projection normalises.
    fn chordal(
        given: &[Self],
        edges: &[(usize, usize, &Edge<Self, 3>)],
        known: &[bool],
    ) -> Result<Vec<Self>> {
        let z = (given.iter())
            .map(|t| Vector2::new(t.rotation.re, t.rotation.im))
            .collect();
        let mut ls = BlockLeastSquares::<2, 1>::new(z, known);
        let zero = Vector2::zeros();
        for (i, j, e) in edges {
            let z_ij = e.measured.rotation;
            // multiplication by z_ij as a 2x2 matrix
            let times_z_ij = -Matrix2::new(z_ij.re, -z_ij.im, z_ij.im, z_ij.re);
            let w = Matrix2::identity() * e.information[(2, 2)];
            ls.add((*i, &times_z_ij), (*j, &Matrix2::identity()), &w, &zero);
        }
        let rotations: Vec<UnitComplex<f64>> = ls
            .solve()?
            .iter()
            .map(|z: &Vector2<f64>| UnitComplex::new(z.y.atan2(z.x)))
            .collect();
        let matrices: Vec<Matrix2<f64>> = rotations
            .iter()
            .map(|r| r.to_rotation_matrix().into_inner())
            .collect();
        let t = positions(
            &matrices,
            given.iter().map(|t| t.translation).collect(),
            edges.iter().map(|(i, j, e)| {
                let info = e.information.fixed_view::<2, 2>(0, 0).into_owned();
                (*i, *j, e.measured.translation, info)
            }),
            known,
        )?;
        Ok(keep_known(
            rotations
                .into_iter()
                .zip(t)
                .map(|(rotation, translation)| Se2 {
                    rotation,
                    translation,
                }),
            given,
            known,
        ))
    }
}

/// The rotation nearest to `m` in the Frobenius norm: `U Vᵀ` of its SVD, the last singular
/// direction flipped if that is a reflection.
fn nearest_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Matrix3::identity();
    };
    let mut u = u;
    if (u * v_t).determinant() < 0.0 {
        u.column_mut(2).neg_mut();
    }
    u * v_t
}

impl ChordalPose<6> for Se3 {
    /// `R_j = R_i R_ij` is `R_jᵀ = R_ijᵀ R_iᵀ`: each vertex's unknown is `R_iᵀ`, its three
    /// columns (the rows of `R_i`) three right-hand sides of one sparse system.
    fn chordal(
        given: &[Self],
        edges: &[(usize, usize, &Edge<Self, 6>)],
        known: &[bool],
    ) -> Result<Vec<Self>> {
        let r_iw = given
            .iter()
            .map(|t| t.rotation.matrix().transpose())
            .collect();
        let mut ls = BlockLeastSquares::<3, 3>::new(r_iw, known);
        let zero = Matrix3::zeros();
        for (i, j, e) in edges {
            let minus_r_ji = -e.measured.rotation.matrix().transpose();
            let w = Matrix3::identity()
                * rotation_weight(e.information.fixed_view::<3, 3>(0, 0).into_owned());
            ls.add((*i, &minus_r_ji), (*j, &Matrix3::identity()), &w, &zero);
        }
        let rotations: Vec<Matrix3<f64>> = ls
            .solve()?
            .iter()
            .map(|r_iw| nearest_rotation(&r_iw.transpose()))
            .collect();
        let t = positions(
            &rotations,
            given.iter().map(|t| t.translation).collect(),
            edges.iter().map(|(i, j, e)| {
                let info = e.information.fixed_view::<3, 3>(3, 3).into_owned();
                (*i, *j, e.measured.translation, info)
            }),
            known,
        )?;
        Ok(keep_known(
            rotations
                .iter()
                .zip(t)
                .map(|(r_wi, t_wi)| Se3::new(So3::from_matrix(r_wi), t_wi)),
            given,
            known,
        ))
    }
}
