//! Elimination of variables (bundle-adjustment landmarks) by the Schur complement.
//!
//! With the unknowns split into kept `c` and eliminated `p`, and no factor between two
//! eliminated variables, `H_pp` is block diagonal and
//!
//! ```text
//! S δc = −g_c + H_cp H_pp⁻¹ g_p,   S = H_cc − H_cp H_pp⁻¹ H_pc,
//! δp  = −H_pp⁻¹ (g_p + H_pc δc).
//! ```
//!
//! Each eliminated variable owns its block of `H_pp`, its blocks `H_cp` with the kept variables
//! it shares factors with ("slots"), and their products `E = H_cp H_pp⁻¹`. `S` is accumulated
//! per column block of the system matrix, each column summing its terms in a fixed order, so the
//! parallel result equals the serial one bit for bit.

use super::dot;
use super::layout::Layout;
use crate::linearization::Linearization;
use crate::parallel::{for_each, map};
use std::ops::Range;

/// A kept variable that shares factors with an eliminated one.
#[derive(Debug, Clone)]
struct Slot {
    var: usize,
    /// Offset of the kept variable in δ (and in the system matrix).
    offset: usize,
    dim: usize,
    /// Start of its `H_cp` and `E` blocks (`dim × point dim`, column-major) in the point's
    /// arrays.
    start: usize,
}

/// One eliminated variable and its share of the normal equations.
#[derive(Debug, Clone)]
struct Point {
    offset: usize,
    dim: usize,
    /// Factors touching it: index, the point's first column in the factor's Jacobian, and
    /// the slot of every key (`None` for fixed keys and the point itself).
    factors: Vec<(usize, usize, Vec<Option<usize>>)>,
    slots: Vec<Slot>,
    /// `H_pp` (column-major `dim × dim`), its damped inverse, and room for the Cholesky factor.
    hpp: Vec<f64>,
    inverse: Vec<f64>,
    factor: Vec<f64>,
    /// `H_cp` and `E = H_cp (H_pp + λD)⁻¹` of every slot.
    hcp: Vec<f64>,
    e: Vec<f64>,
    /// The point's part of the step.
    step: Vec<f64>,
}

/// One product `E_a H_bᵀ` subtracted from block `(a, b)` of `S`.
#[derive(Debug, Clone, Copy)]
struct Term {
    point: usize,
    slot_a: usize,
    slot_b: usize,
    /// Block start relative to each column's `col_start`.
    base: usize,
}

/// The terms of one column block of `S`: a contiguous range of the value array.
#[derive(Debug, Clone)]
struct Column {
    offset: usize,
    dim: usize,
    values: Range<usize>,
    terms: Vec<Term>,
}

/// The eliminated variables of a layout and the work space of the reduction.
#[derive(Debug, Clone)]
pub(crate) struct Schur {
    points: Vec<Point>,
    columns: Vec<Column>,
}

/// `dim²` Cholesky factorisation and inverse of the symmetric positive definite `a` (column
/// major, overwritten by its inverse); false if it is not positive definite.
pub(crate) fn invert_spd(a: &mut [f64], dim: usize, l: &mut [f64]) -> bool {
    l.iter_mut().for_each(|x| *x = 0.0);
    for j in 0..dim {
        let mut d = a[j * dim + j];
        for k in 0..j {
            d -= l[k * dim + j] * l[k * dim + j];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        l[j * dim + j] = d;
        for i in j + 1..dim {
            let mut s = a[j * dim + i];
            for k in 0..j {
                s -= l[k * dim + i] * l[k * dim + j];
            }
            l[j * dim + i] = s / d;
        }
    }
    // Columns of A⁻¹ = L⁻ᵀ L⁻¹ eᵢ by forward and back substitution.
    for c in 0..dim {
        let col = &mut a[c * dim..(c + 1) * dim];
        for i in 0..dim {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in 0..i {
                s -= l[k * dim + i] * col[k];
            }
            col[i] = s / l[i * dim + i];
        }
        for i in (0..dim).rev() {
            let mut s = col[i];
            for k in i + 1..dim {
                s -= l[i * dim + k] * col[k];
            }
            col[i] = s / l[i * dim + i];
        }
    }
    true
}

/// The damping added to a diagonal entry: Marquardt's scaling, clamped like Ceres.
pub(crate) fn damping(lambda: f64, diagonal: f64) -> f64 {
    lambda * diagonal.clamp(1e-6, 1e32)
}

impl Schur {
    /// The reduction for `layout`, or `None` if it eliminates nothing.
    pub fn new(layout: &Layout) -> Option<Self> {
        let mut index_of = vec![usize::MAX; layout.offsets.len()];
        let mut points = Vec::new();
        for (v, offset) in layout.offsets.iter().enumerate() {
            if let (Some(offset), true) = (*offset, layout.eliminated[v]) {
                index_of[v] = points.len();
                let dim = layout.dims[v];
                points.push(Point {
                    offset,
                    dim,
                    factors: Vec::new(),
                    slots: Vec::new(),
                    hpp: vec![0.0; dim * dim],
                    inverse: vec![0.0; dim * dim],
                    factor: vec![0.0; dim * dim],
                    hcp: Vec::new(),
                    e: Vec::new(),
                    step: vec![0.0; dim],
                });
            }
        }
        if points.is_empty() {
            return None;
        }
        // Each point's slots in the order its factors first mention them.
        for (f, factor) in layout.factors.iter().enumerate() {
            let Some(kp) = factor.eliminated_key else {
                continue;
            };
            let point = &mut points[index_of[factor.keys[kp].var]];
            let key_slots = factor
                .keys
                .iter()
                .map(|key| {
                    let offset = key.kept()?;
                    let existing = point.slots.iter().position(|s| s.var == key.var);
                    Some(existing.unwrap_or_else(|| {
                        point.slots.push(Slot {
                            var: key.var,
                            offset,
                            dim: key.dim,
                            start: 0,
                        });
                        point.slots.len() - 1
                    }))
                })
                .collect();
            point.factors.push((f, factor.keys[kp].column, key_slots));
        }
        let mut by_column: Vec<Vec<Term>> = vec![Vec::new(); layout.reduced_dim];
        for (p, point) in points.iter_mut().enumerate() {
            let mut start = 0;
            for slot in &mut point.slots {
                slot.start = start;
                start += slot.dim * point.dim;
            }
            point.hcp = vec![0.0; start];
            point.e = vec![0.0; start];
            for (a, sa) in point.slots.iter().enumerate() {
                for (b, sb) in point.slots.iter().enumerate() {
                    if sa.offset > sb.offset {
                        continue;
                    }
                    if let Some(base) = layout.block_base(sa.var, sb.var) {
                        by_column[sb.offset].push(Term {
                            point: p,
                            slot_a: a,
                            slot_b: b,
                            base,
                        });
                    }
                }
            }
        }
        let mut columns = Vec::new();
        for (v, offset) in layout.offsets.iter().enumerate() {
            let Some(offset) = offset.filter(|_| !layout.eliminated[v]) else {
                continue;
            };
            let dim = layout.dims[v];
            if dim == 0 {
                continue;
            }
            let end = if offset + dim < layout.reduced_dim {
                layout.col_start[offset + dim]
            } else {
                layout.len
            };
            columns.push(Column {
                offset,
                dim,
                values: layout.col_start[offset]..end,
                terms: std::mem::take(&mut by_column[offset]),
            });
        }
        Some(Self { points, columns })
    }
}

impl Schur {
    /// Accumulates every point's `H_pp` and `H_cp` from the linearised factors.
    pub fn assemble(&mut self, layout: &Layout, lin: &Linearization, parallel: bool) {
        for_each(&mut self.points, parallel, |point| point.assemble(layout, lin));
    }

    /// Writes the diagonal of every `H_pp` into `diagonal` (indexed by δ).
    pub fn write_diagonal(&self, diagonal: &mut [f64]) {
        for point in &self.points {
            for i in 0..point.dim {
                diagonal[point.offset + i] = point.hpp[i * point.dim + i];
            }
        }
    }

    /// Turns `matrix` (the damped `H_cc + λD`) into the damped `S` and `rhs` (`−g_c`) into the
    /// reduced right-hand side. False if a damped `H_pp` is not positive definite.
    pub fn reduce(
        &mut self,
        layout: &Layout,
        lambda: f64,
        gradient: &[f64],
        matrix: &mut [f64],
        rhs: &mut [f64],
        parallel: bool,
    ) -> bool {
        let ok = map(&mut self.points, parallel, |point| point.invert(lambda));
        if !ok.into_iter().all(|x| x) {
            return false;
        }
        for point in &self.points {
            let g = &gradient[point.offset..point.offset + point.dim];
            for slot in &point.slots {
                for k in 0..point.dim {
                    let e = &point.e[slot.start + k * slot.dim..][..slot.dim];
                    for (r, e) in rhs[slot.offset..slot.offset + slot.dim].iter_mut().zip(e) {
                        *r += e * g[k];
                    }
                }
            }
        }
        let mut chunks = Vec::with_capacity(self.columns.len());
        let mut rest = matrix;
        let mut consumed = 0;
        for column in &self.columns {
            let (_, tail) = std::mem::take(&mut rest).split_at_mut(column.values.start - consumed);
            let (chunk, tail) = tail.split_at_mut(column.values.len());
            consumed = column.values.end;
            rest = tail;
            chunks.push((column, chunk));
        }
        let points = &self.points;
        for_each(&mut chunks, parallel, |(column, chunk)| {
            subtract_terms(layout, points, column, chunk)
        });
        true
    }

    /// Fills the eliminated part of `step` from its kept part (after the reduced solve).
    pub fn back_substitute(&mut self, gradient: &[f64], step: &mut [f64], parallel: bool) {
        let kept = &step[..];
        for_each(&mut self.points, parallel, |point| {
            point.back_substitute(gradient, kept)
        });
        for point in &self.points {
            step[point.offset..point.offset + point.dim].copy_from_slice(&point.step);
        }
    }
}

/// Subtracts `E_a H_bᵀ` of every term of one column block of `S`.
fn subtract_terms(layout: &Layout, points: &[Point], column: &Column, chunk: &mut [f64]) {
    for term in &column.terms {
        let point = &points[term.point];
        let (a, b) = (&point.slots[term.slot_a], &point.slots[term.slot_b]);
        let diagonal = term.slot_a == term.slot_b;
        for j in 0..column.dim {
            let start = layout.col_start[column.offset + j] - column.values.start + term.base;
            let rows = if diagonal { j + 1 } else { a.dim };
            for (i, s) in chunk[start..start + rows].iter_mut().enumerate() {
                let mut sum = 0.0;
                for k in 0..point.dim {
                    sum += point.e[a.start + k * a.dim + i] * point.hcp[b.start + k * b.dim + j];
                }
                *s -= sum;
            }
        }
    }
}

impl Point {
    fn assemble(&mut self, layout: &Layout, lin: &Linearization) {
        let d = self.dim;
        self.hpp.iter_mut().for_each(|x| *x = 0.0);
        self.hcp.iter_mut().for_each(|x| *x = 0.0);
        for (f, point_column, key_slots) in &self.factors {
            let rows = layout.factors[*f].residual_dim;
            let jacobian = lin.jacobian(*f);
            let column = |c: usize| &jacobian[c * rows..(c + 1) * rows];
            for j in 0..d {
                for i in 0..d {
                    self.hpp[j * d + i] += dot(column(point_column + i), column(point_column + j));
                }
            }
            for (key, slot) in layout.factors[*f].keys.iter().zip(key_slots) {
                let Some(slot) = slot.map(|s| &self.slots[s]) else {
                    continue;
                };
                for k in 0..d {
                    let pk = column(point_column + k);
                    for i in 0..slot.dim {
                        self.hcp[slot.start + k * slot.dim + i] += dot(column(key.column + i), pk);
                    }
                }
            }
        }
    }

    /// Inverts the damped `H_pp` and forms `E` of every slot.
    fn invert(&mut self, lambda: f64) -> bool {
        let d = self.dim;
        self.inverse.copy_from_slice(&self.hpp);
        for i in 0..d {
            self.inverse[i * d + i] += damping(lambda, self.hpp[i * d + i]);
        }
        if !invert_spd(&mut self.inverse, d, &mut self.factor) {
            return false;
        }
        for slot in &self.slots {
            for k in 0..d {
                for i in 0..slot.dim {
                    let mut sum = 0.0;
                    for m in 0..d {
                        sum += self.hcp[slot.start + m * slot.dim + i] * self.inverse[k * d + m];
                    }
                    self.e[slot.start + k * slot.dim + i] = sum;
                }
            }
        }
        true
    }

    /// `δp = −(H_pp + λD)⁻¹ (g_p + H_pc δc)`.
    fn back_substitute(&mut self, gradient: &[f64], step: &[f64]) {
        let d = self.dim;
        let mut t: Vec<f64> = gradient[self.offset..self.offset + d].to_vec();
        for slot in &self.slots {
            let dc = &step[slot.offset..slot.offset + slot.dim];
            for (k, t) in t.iter_mut().enumerate() {
                *t += dot(&self.hcp[slot.start + k * slot.dim..][..slot.dim], dc);
            }
        }
        for (k, s) in self.step.iter_mut().enumerate() {
            *s = -dot(&self.inverse[k * d..(k + 1) * d], &t);
        }
    }
}
