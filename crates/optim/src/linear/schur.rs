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

use super::cholesky::NotPositiveDefinite;
use super::layout::{KeyLayout, Layout};
use super::{Columns, dot};
use crate::linearization::Linearization;
use crate::parallel::{for_each, try_for_each};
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
    /// Factors touching it: index and the point's first column in the factor's Jacobian.
    factors: Vec<(usize, usize)>,
    slots: Vec<Slot>,
    /// `H_pp` (column-major `dim × dim`), its damped inverse, and room for the Cholesky factor
    /// (and the back substitution's right-hand side).
    hpp: Vec<f64>,
    inverse: Vec<f64>,
    scratch: Vec<f64>,
    /// Where its slots' blocks lie in [`Schur::hcp`] and [`Schur::e`].
    arena: Range<usize>,
    /// The point's part of the step.
    step: Vec<f64>,
}

/// One product `E_a H_bᵀ` subtracted from block `(a, b)` of `S`.
#[derive(Debug, Clone, Copy)]
struct Term {
    /// Start of `E_a` in [`Schur::e`] and of `H_b` in [`Schur::hcp`].
    e_start: usize,
    h_start: usize,
    /// Block start relative to each column's `col_start`.
    base: u32,
    /// Rows of block `a`, and the point's dimension.
    a_dim: u16,
    point_dim: u16,
    /// Whether `a = b` (only the upper triangle is stored).
    diagonal: bool,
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
    /// `H_cp` and `E = H_cp (H_pp + λD)⁻¹` of every slot of every point, in point order so
    /// that the accumulation of `S` walks them forwards.
    hcp: Vec<f64>,
    e: Vec<f64>,
    /// The slot of every key of every factor, laid out as the layout's keys (`None` for fixed
    /// keys, for eliminated ones, and for the keys of factors without an eliminated variable).
    key_slots: Vec<Option<usize>>,
    /// Whether the last [`reduce`](Self::reduce) succeeded: `inverse` and `e` of every point
    /// are then the damped ones of its factorisation (the assembly does not change them).
    reduced: bool,
}

/// `dim²` Cholesky factorisation and inverse of the symmetric positive definite `a` (column
/// major, overwritten by its inverse); false if it is not positive definite. Inlined so that a
/// constant `dim` unrolls it.
#[inline(always)]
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
                    scratch: vec![0.0; dim * dim],
                    arena: 0..0,
                    step: vec![0.0; dim],
                });
            }
        }
        if points.is_empty() {
            return None;
        }
        // Each point's slots in the order its factors first mention them.
        let mut key_slots = vec![None; layout.factors.last().map_or(0, |f| f.keys.end)];
        for (f, factor) in layout.factors.iter().enumerate() {
            let Some(kp) = factor.eliminated_key else {
                continue;
            };
            let keys = layout.keys(factor);
            let point = &mut points[index_of[keys[kp].var]];
            let slots = keys.iter().map(|key| {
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
            });
            for (slot, target) in slots.zip(&mut key_slots[factor.keys.clone()]) {
                *target = slot;
            }
            point.factors.push((f, keys[kp].column));
        }
        let mut by_column: Vec<Vec<Term>> = vec![Vec::new(); layout.reduced_dim];
        let mut total = 0;
        for point in &mut points {
            let first = total;
            for slot in &mut point.slots {
                slot.start = total - first;
                total += slot.dim * point.dim;
            }
            point.arena = first..total;
            for (a, sa) in point.slots.iter().enumerate() {
                for (b, sb) in point.slots.iter().enumerate() {
                    if sa.offset > sb.offset {
                        continue;
                    }
                    if let Some(base) = layout.block_base(sa.var, sb.var) {
                        by_column[sb.offset].push(Term {
                            e_start: first + sa.start,
                            h_start: first + sb.start,
                            base: base as u32,
                            a_dim: sa.dim as u16,
                            point_dim: point.dim as u16,
                            diagonal: a == b,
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
        Some(Self {
            points,
            columns,
            hcp: vec![0.0; total],
            e: vec![0.0; total],
            key_slots,
            reduced: false,
        })
    }
}

impl Schur {
    /// Accumulates every point's `H_pp` and `H_cp` from the linearised factors.
    pub fn assemble(&mut self, layout: &Layout, lin: &Linearization, parallel: bool) {
        let key_slots = &self.key_slots;
        let points = with_blocks(&mut self.points, &mut self.hcp, &mut self.e);
        for_each(points, parallel, |(point, hcp, _)| {
            point.assemble(layout, lin, key_slots, hcp)
        });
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
        let points = with_blocks(&mut self.points, &mut self.hcp, &mut self.e);
        let inverted = try_for_each(points, parallel, |(point, hcp, e)| {
            point
                .invert(lambda, hcp, e)
                .then_some(())
                .ok_or(NotPositiveDefinite)
        });
        self.reduced = inverted.is_ok();
        if !self.reduced {
            return false;
        }
        self.reduce_rhs(gradient, rhs);
        let mut rest = matrix;
        let mut consumed = 0;
        let chunks = self.columns.iter().map(|column| {
            let (_, tail) = std::mem::take(&mut rest).split_at_mut(column.values.start - consumed);
            let (chunk, tail) = tail.split_at_mut(column.values.len());
            consumed = column.values.end;
            rest = tail;
            (column, chunk)
        });
        let (e, hcp) = (&self.e[..], &self.hcp[..]);
        for_each(chunks, parallel, |(column, chunk)| {
            subtract_terms(layout, e, hcp, column, chunk)
        });
        true
    }

    /// Adds `E g_p` of every point to `rhs`: `−g_c` becomes the reduced right-hand side.
    fn reduce_rhs(&self, gradient: &[f64], rhs: &mut [f64]) {
        for point in &self.points {
            let g = &gradient[point.offset..point.offset + point.dim];
            for slot in &point.slots {
                for (k, g) in g.iter().enumerate() {
                    let e = &self.e[point.arena.start + slot.start + k * slot.dim..][..slot.dim];
                    for (r, e) in rhs[slot.offset..slot.offset + slot.dim].iter_mut().zip(e) {
                        *r += e * g;
                    }
                }
            }
        }
    }

    /// The reduced right-hand side of `gradient` (added to `rhs`, `−g_c`) with the blocks of
    /// the last [`reduce`](Self::reduce), for a step with its factorisation; `false`, with
    /// `rhs` untouched, when the last reduction failed.
    pub fn reduce_rhs_with_last(&self, gradient: &[f64], rhs: &mut [f64]) -> bool {
        if self.reduced {
            self.reduce_rhs(gradient, rhs);
        }
        self.reduced
    }

    /// The eliminated part of `step` from its kept part with the blocks of the last
    /// [`reduce`](Self::reduce): `δp = −(H_pp + λD)⁻¹ g_p − Eᵀ δc`, the same as
    /// [`back_substitute`](Self::back_substitute) without the `H_cp` that the assembly since
    /// replaced.
    pub fn back_substitute_with_last(&mut self, gradient: &[f64], step: &mut [f64]) {
        let e = &self.e[..];
        for point in &mut self.points {
            point.step_with_last(gradient, step, &e[point.arena.clone()]);
        }
        for point in &self.points {
            step[point.offset..point.offset + point.dim].copy_from_slice(&point.step);
        }
    }

    /// Fills the eliminated part of `step` from its kept part (after the reduced solve).
    pub fn back_substitute(&mut self, gradient: &[f64], step: &mut [f64], parallel: bool) {
        let (kept, hcp) = (&step[..], &self.hcp[..]);
        for_each(self.points.iter_mut(), parallel, |point| {
            point.back_substitute(gradient, kept, &hcp[point.arena.clone()])
        });
        for point in &self.points {
            step[point.offset..point.offset + point.dim].copy_from_slice(&point.step);
        }
    }
}

/// Every point with its own blocks of `hcp` and `e` (see [`Schur::hcp`]), for work in
/// parallel.
fn with_blocks<'a>(
    points: &'a mut [Point],
    hcp: &'a mut [f64],
    e: &'a mut [f64],
) -> impl Iterator<Item = (&'a mut Point, &'a mut [f64], &'a mut [f64])> + Send {
    let (mut hcp, mut e) = (hcp, e);
    points.iter_mut().map(move |point| {
        let n = point.arena.len();
        let (h, h_rest) = std::mem::take(&mut hcp).split_at_mut(n);
        let (x, e_rest) = std::mem::take(&mut e).split_at_mut(n);
        (hcp, e) = (h_rest, e_rest);
        (point, h, x)
    })
}

/// Subtracts `E_a H_bᵀ` of every term of one column block of `S`, one column at a time as
/// scaled column additions (contiguous slices, so the compiler vectorises them).
fn subtract_terms(layout: &Layout, e: &[f64], hcp: &[f64], column: &Column, chunk: &mut [f64]) {
    for term in &column.terms {
        match (term.a_dim, column.dim, term.point_dim) {
            // A landmark between two poses: the sizes known at compile time.
            (6, 6, 3) => subtract_term(layout, e, hcp, column, term, chunk, [6, 6, 3]),
            (a, b, d) => {
                let dims = [a as usize, b, d as usize];
                subtract_term(layout, e, hcp, column, term, chunk, dims)
            }
        }
    }
}

/// One term of [`subtract_terms`], `[a_dim, b_dim, point_dim] = dims`; inlined so that
/// constant dimensions unroll its loops.
#[inline(always)]
fn subtract_term(
    layout: &Layout,
    e: &[f64],
    hcp: &[f64],
    column: &Column,
    term: &Term,
    chunk: &mut [f64],
    [a_dim, b_dim, d]: [usize; 3],
) {
    let e = &e[term.e_start..term.e_start + a_dim * d];
    let h = &hcp[term.h_start..term.h_start + b_dim * d];
    for j in 0..b_dim {
        let start = layout.col_start[column.offset + j] - column.values.start + term.base as usize;
        let rows = if term.diagonal { j + 1 } else { a_dim };
        let target = &mut chunk[start..start + rows];
        if d == 3 {
            // Landmarks: one pass over the target column instead of three.
            let (g0, g1, g2) = (h[j], h[b_dim + j], h[2 * b_dim + j]);
            let (f0, rest) = e.split_at(a_dim);
            let (f1, f2) = rest.split_at(a_dim);
            for (((s, x), y), z) in target.iter_mut().zip(f0).zip(f1).zip(f2) {
                *s -= x * g0 + y * g1 + z * g2;
            }
            continue;
        }
        for k in 0..d {
            let g = h[k * b_dim + j];
            let f = &e[k * a_dim..k * a_dim + rows];
            for (s, f) in target.iter_mut().zip(f) {
                *s -= f * g;
            }
        }
    }
}

impl Point {
    /// Sums `H_pp` and the slots' `H_cp` (into `hcp`, the point's blocks).
    /// `key_slots`: [`Schur::key_slots`].
    fn assemble(
        &mut self,
        layout: &Layout,
        lin: &Linearization,
        key_slots: &[Option<usize>],
        hcp: &mut [f64],
    ) {
        let (hpp, slots) = (&mut self.hpp[..], &self.slots[..]);
        hpp.iter_mut().for_each(|x| *x = 0.0);
        hcp.iter_mut().for_each(|x| *x = 0.0);
        for &(f, point_column) in &self.factors {
            let factor = &layout.factors[f];
            let jacobian = lin.jacobian(f);
            let terms = FactorTerms {
                keys: layout.keys(factor),
                key_slots: &key_slots[factor.keys.clone()],
                point_column,
            };
            // Monocular and stereo reprojections of a landmark: sizes known at compile time.
            match (factor.residual_dim, self.dim) {
                (2, 3) => add_factor(hpp, slots, terms, Columns::new(jacobian, 2), 3, hcp),
                (3, 3) => add_factor(hpp, slots, terms, Columns::new(jacobian, 3), 3, hcp),
                (rows, d) => add_factor(hpp, slots, terms, Columns::new(jacobian, rows), d, hcp),
            }
        }
    }

    /// Inverts the damped `H_pp` and forms `E` of every slot (the point's blocks `hcp`, `e`).
    fn invert(&mut self, lambda: f64, hcp: &[f64], e: &mut [f64]) -> bool {
        match self.dim {
            3 => self.invert_sized(lambda, hcp, e, 3),
            d => self.invert_sized(lambda, hcp, e, d),
        }
    }

    /// [`invert`](Self::invert) for `d = self.dim`, inlined so that a constant `d` unrolls it.
    #[inline(always)]
    fn invert_sized(&mut self, lambda: f64, hcp: &[f64], e: &mut [f64], d: usize) -> bool {
        self.inverse.copy_from_slice(&self.hpp);
        for i in 0..d {
            self.inverse[i * d + i] += damping(lambda, self.hpp[i * d + i]);
        }
        if !invert_spd(&mut self.inverse, d, &mut self.scratch) {
            return false;
        }
        let inverse = &self.inverse[..d * d];
        for slot in &self.slots {
            let range = slot.start..slot.start + slot.dim * d;
            match slot.dim {
                6 => multiply_by_inverse(&hcp[range.clone()], inverse, &mut e[range], 6, d),
                n => multiply_by_inverse(&hcp[range.clone()], inverse, &mut e[range], n, d),
            }
        }
        true
    }

    /// `δp = −(H_pp + λD)⁻¹ g_p − Eᵀ δc` with the last reduction's inverse and `E` (the
    /// point's blocks `e`).
    fn step_with_last(&mut self, gradient: &[f64], step: &[f64], e: &[f64]) {
        let d = self.dim;
        let g = &gradient[self.offset..self.offset + d];
        for (k, s) in self.step.iter_mut().enumerate() {
            *s = -dot(&self.inverse[k * d..(k + 1) * d], g);
            for slot in &self.slots {
                let e = &e[slot.start + k * slot.dim..][..slot.dim];
                *s -= dot(e, &step[slot.offset..slot.offset + slot.dim]);
            }
        }
    }

    /// `δp = −(H_pp + λD)⁻¹ (g_p + H_pc δc)`.
    fn back_substitute(&mut self, gradient: &[f64], step: &[f64], hcp: &[f64]) {
        let d = self.dim;
        let t = &mut self.scratch[..d];
        t.copy_from_slice(&gradient[self.offset..self.offset + d]);
        for slot in &self.slots {
            let dc = &step[slot.offset..slot.offset + slot.dim];
            for (k, t) in t.iter_mut().enumerate() {
                *t += dot(&hcp[slot.start + k * slot.dim..][..slot.dim], dc);
            }
        }
        for (k, s) in self.step.iter_mut().enumerate() {
            *s = -dot(&self.inverse[k * d..(k + 1) * d], t);
        }
    }
}

/// What [`add_factor`] needs of one factor besides its Jacobian.
#[derive(Clone, Copy)]
struct FactorTerms<'a> {
    keys: &'a [KeyLayout],
    /// The slot of every key, see [`Schur::key_slots`].
    key_slots: &'a [Option<usize>],
    /// The point's first column in the factor's Jacobian.
    point_column: usize,
}

/// Adds one factor's share to a point's `H_pp` and its slots' `H_cp` (`d` the point's
/// dimension); inlined so that constant sizes unroll it.
#[inline(always)]
fn add_factor(
    hpp: &mut [f64],
    slots: &[Slot],
    terms: FactorTerms<'_>,
    columns: Columns<'_>,
    d: usize,
    hcp: &mut [f64],
) {
    add_gram(hpp, columns, terms.point_column, d);
    for (key, slot) in terms.keys.iter().zip(terms.key_slots) {
        let Some(slot) = slot.map(|s| &slots[s]) else {
            continue;
        };
        let block = &mut hcp[slot.start..slot.start + slot.dim * d];
        match slot.dim {
            6 => add_cross(block, columns, key.column, 6, terms.point_column, d),
            n => add_cross(block, columns, key.column, n, terms.point_column, d),
        }
    }
}

/// Adds `JᵀJ` of the `d` columns from `first` to the column-major `d × d` block `hpp`, each
/// product below the diagonal copied from above it (the same number).
#[inline(always)]
fn add_gram(hpp: &mut [f64], columns: Columns<'_>, first: usize, d: usize) {
    let point = columns.block(first, d);
    for j in 0..d {
        let pj = point.get(j);
        for i in 0..=j {
            let product = dot(point.get(i), pj);
            hpp[j * d + i] += product;
            if i != j {
                hpp[i * d + j] += product;
            }
        }
    }
}

/// Adds `J_kᵀ J_p` (the `n` columns from `key` against the `d` columns from `point`) to the
/// column-major `n × d` block.
#[inline(always)]
fn add_cross(
    block: &mut [f64],
    columns: Columns<'_>,
    key: usize,
    n: usize,
    point: usize,
    d: usize,
) {
    let (key, point) = (columns.block(key, n), columns.block(point, d));
    for k in 0..d {
        let pk = point.get(k);
        for (i, h) in block[k * n..(k + 1) * n].iter_mut().enumerate() {
            *h += dot(key.get(i), pk);
        }
    }
}

/// `E = H_cp (H_pp + λD)⁻¹` of one slot: `hcp` and `e` column-major `n × d`, `inverse` `d × d`.
#[inline(always)]
fn multiply_by_inverse(hcp: &[f64], inverse: &[f64], e: &mut [f64], n: usize, d: usize) {
    for k in 0..d {
        for i in 0..n {
            let mut sum = 0.0;
            for m in 0..d {
                sum += hcp[m * n + i] * inverse[k * d + m];
            }
            e[k * n + i] = sum;
        }
    }
}
