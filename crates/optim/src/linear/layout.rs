//! Where every entry of the Hessian's upper triangle lives in the value array, computed once per
//! problem so that each iteration only scatters numbers.

use super::{Columns, dot};
use crate::graph::FactorGraph;
use crate::variable::VariableId;
use std::ops::Range;

/// Dense column-major or sparse compressed-column storage of the upper triangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Storage {
    Dense,
    Sparse,
}

impl Storage {
    /// Dense up to [`DENSE_LIMIT`](crate::solver::DENSE_LIMIT) unknowns, sparse above.
    pub fn automatic(dim: usize) -> Self {
        if dim <= crate::solver::DENSE_LIMIT {
            Self::Dense
        } else {
            Self::Sparse
        }
    }
}

/// One Hessian block `J_aᵀ J_b` that a factor contributes to.
#[derive(Debug, Clone)]
pub(crate) struct BlockEntry {
    /// Positions of the two variables in the factor's key list; variable `a` has the lower
    /// offset (the block lies in the upper triangle).
    pub ka: usize,
    pub kb: usize,
    /// Added to `col_start[column]` to find the first row of block `a` in that column.
    pub base: usize,
}

/// One key of a factor: its columns in the factor's Jacobian and its place in δ.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KeyLayout {
    /// The variable.
    pub var: usize,
    /// First column in the factor's Jacobian.
    pub column: usize,
    /// Tangent dimension.
    pub dim: usize,
    /// Offset in δ if free.
    pub offset: Option<usize>,
    /// Whether the variable is eliminated by the Schur complement (then not in the matrix).
    pub eliminated: bool,
}

impl KeyLayout {
    /// Offset of a free variable that stays in the system matrix.
    pub fn kept(&self) -> Option<usize> {
        self.offset.filter(|_| !self.eliminated)
    }
}

/// Per-factor data for assembly. Its keys and blocks lie in the layout's shared arrays
/// ([`Layout::keys`], [`Layout::blocks`]): one allocation for all factors.
#[derive(Debug, Clone)]
pub(crate) struct FactorLayout {
    pub residual_dim: usize,
    /// Columns of the factor's Jacobian (all its variables, fixed ones included).
    pub jacobian_cols: usize,
    /// Where its keys lie in the layout's array of all factors' keys.
    pub keys: Range<usize>,
    /// Blocks of the system matrix (between kept variables) the factor adds to.
    blocks: Range<usize>,
    /// Position in the keys of the factor's eliminated variable, if it has one.
    pub eliminated_key: Option<usize>,
}

/// The layout of the whole system.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub storage: Storage,
    /// Dimension of δ: all free variables, the kept ones first, then the eliminated ones.
    pub dim: usize,
    /// Dimension of the system matrix: the kept variables.
    pub reduced_dim: usize,
    /// Offset of each variable in δ, `None` when fixed.
    pub offsets: Vec<Option<usize>>,
    /// Tangent dimension of each variable.
    pub dims: Vec<usize>,
    /// Whether each variable is eliminated.
    pub eliminated: Vec<bool>,
    pub factors: Vec<FactorLayout>,
    /// The keys and the blocks of all factors, one factor after the other.
    factor_keys: Vec<KeyLayout>,
    factor_blocks: Vec<BlockEntry>,
    /// Index in the value array of the first stored entry of each column.
    pub col_start: Vec<usize>,
    /// Index of each diagonal entry.
    pub diagonal: Vec<usize>,
    /// Length of the value array.
    pub len: usize,
    /// Compressed-column pattern (sparse storage only).
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// For each kept variable `b`: the kept variables `a` with a stored block `(a, b)`, in
    /// offset order, each with the number of rows stored above it in `b`'s columns.
    column_blocks: Vec<Vec<(usize, usize)>>,
}

/// Start of block `(a, b)` in each of `b`'s columns relative to the column's `col_start`:
/// the row offset `oa` in dense storage, the rows of the blocks above it in sparse storage.
fn block_base(
    storage: Storage,
    column_blocks: &[Vec<(usize, usize)>],
    oa: usize,
    a: usize,
    b: usize,
) -> usize {
    match storage {
        Storage::Dense => oa,
        Storage::Sparse => {
            let blocks = &column_blocks[b];
            blocks
                .binary_search_by_key(&a, |&(v, _)| v)
                .map_or(0, |i| blocks[i].1)
        }
    }
}

impl Layout {
    /// Analyses the graph. With `eliminate`, the variables marked for elimination leave the
    /// system matrix, whose pattern then also holds the Schur complement's fill-in (every pair
    /// of kept variables with a common eliminated neighbour); a factor may touch at most one
    /// eliminated variable. `storage` chooses dense or sparse from the matrix dimension.
    pub fn new(
        graph: &FactorGraph,
        eliminate: bool,
        storage: impl FnOnce(usize) -> Storage,
    ) -> crate::Result<Self> {
        let values = graph.values();
        let fixed = graph.fixed_flags();
        let n = values.len();
        let dims: Vec<usize> = values.iter().map(|(_, v)| v.dim()).collect();
        let eliminated: Vec<bool> = (0..n)
            .map(|v| eliminate && !fixed[v] && graph.is_eliminated(VariableId(v)))
            .collect();
        let mut offsets = vec![None; n];
        let mut dim = 0;
        for pass in [false, true] {
            for v in (0..n).filter(|&v| !fixed[v] && eliminated[v] == pass) {
                offsets[v] = Some(dim);
                dim += dims[v];
            }
        }
        let reduced_dim = dim
            - (0..n)
                .filter(|&v| eliminated[v])
                .map(|v| dims[v])
                .sum::<usize>();
        let storage = storage(reduced_dim);
        let kept = |v: usize| offsets[v].filter(|_| !eliminated[v]);

        // Cliques of kept variables that become dense blocks: each factor's kept variables,
        // and the kept neighbours of each eliminated variable (from its `(eliminated, kept)`
        // links, sorted and deduplicated).
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        let mut links: Vec<(usize, usize)> = Vec::new();
        // Every `(b, a)` with `a`'s offset ≤ `b`'s of the kept variables of one clique (none for
        // a single variable: every kept variable's own block is added below).
        let add_clique = |pairs: &mut Vec<(usize, usize)>, clique: &[usize]| {
            if clique.len() < 2 {
                return;
            }
            for &a in clique {
                pairs.extend(
                    clique
                        .iter()
                        .filter(|&&b| kept(a) <= kept(b))
                        .map(|&b| (b, a)),
                );
            }
        };
        let mut clique = Vec::new();
        for (index, f) in graph.factors().iter().enumerate() {
            let ids = f.factor.keys().iter().map(|id| id.0);
            let mut removed = ids.clone().filter(|&v| eliminated[v]);
            let point = removed.next();
            if let (Some(first), Some(second)) = (point, removed.next()) {
                return Err(crate::Error::InvalidFactor {
                    factor: index,
                    message: format!(
                        "connects eliminated variables {first} and {second}: the Schur \
                         complement needs eliminated variables that share no factor"
                    ),
                });
            }
            clique.clear();
            clique.extend(ids.filter(|&v| kept(v).is_some()));
            if let Some(p) = point {
                links.extend(clique.iter().map(|&v| (p, v)));
            }
            add_clique(&mut pairs, &clique);
        }
        links.sort_unstable();
        links.dedup();
        for neighbours in links.chunk_by(|x, y| x.0 == y.0) {
            clique.clear();
            clique.extend(neighbours.iter().map(|&(_, v)| v));
            add_clique(&mut pairs, &clique);
        }
        // Block pattern of the upper triangle: for each kept variable (column block), the kept
        // variables with a lower offset it shares a clique with, itself included.
        pairs.extend((0..n).filter(|&v| kept(v).is_some()).map(|v| (v, v)));
        pairs.sort_unstable();
        pairs.dedup();
        // Each block column's row blocks with the rows stored above them in every column.
        let mut column_blocks: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
        for column in pairs.chunk_by(|x, y| x.0 == y.0) {
            let mut prefix = 0;
            column_blocks[column[0].0] = column
                .iter()
                .map(|&(_, a)| {
                    let entry = (a, prefix);
                    prefix += dims[a];
                    entry
                })
                .collect();
        }

        let mut col_start = vec![0; reduced_dim];
        let mut diagonal = vec![0; reduced_dim];
        let mut col_ptr = Vec::new();
        let mut row_idx = Vec::new();
        let len = match storage {
            Storage::Dense => {
                for c in 0..reduced_dim {
                    col_start[c] = c * reduced_dim;
                    diagonal[c] = c * reduced_dim + c;
                }
                reduced_dim * reduced_dim
            }
            Storage::Sparse => {
                col_ptr.reserve(reduced_dim + 1);
                col_ptr.push(0);
                // Kept variables in offset order (the same as id order).
                for (b, blocks) in column_blocks.iter().enumerate() {
                    let Some(ob) = kept(b) else { continue };
                    for j in 0..dims[b] {
                        col_start[ob + j] = row_idx.len();
                        for &(a, _) in blocks {
                            let oa = kept(a).unwrap_or(0);
                            let rows = if a == b { j + 1 } else { dims[a] };
                            row_idx.extend(oa..oa + rows);
                        }
                        diagonal[ob + j] = row_idx.len() - 1;
                        col_ptr.push(row_idx.len());
                    }
                }
                row_idx.len()
            }
        };

        let mut factor_keys = Vec::new();
        let mut factor_blocks = Vec::new();
        let factors = graph
            .factors()
            .iter()
            .map(|f| {
                let ids = f.factor.keys();
                let first_key = factor_keys.len();
                let mut column = 0;
                factor_keys.extend(ids.iter().map(|id| {
                    let key = KeyLayout {
                        var: id.0,
                        column,
                        dim: dims[id.0],
                        offset: offsets[id.0],
                        eliminated: eliminated[id.0],
                    };
                    column += dims[id.0];
                    key
                }));
                let first_block = factor_blocks.len();
                for (ka, a) in ids.iter().enumerate() {
                    for (kb, b) in ids.iter().enumerate() {
                        let (Some(oa), Some(ob)) = (kept(a.0), kept(b.0)) else {
                            continue;
                        };
                        if oa > ob {
                            continue;
                        }
                        let base = block_base(storage, &column_blocks, oa, a.0, b.0);
                        factor_blocks.push(BlockEntry { ka, kb, base });
                    }
                }
                let keys = first_key..factor_keys.len();
                FactorLayout {
                    residual_dim: f.factor.residual_dim(),
                    jacobian_cols: column,
                    eliminated_key: factor_keys[keys.clone()]
                        .iter()
                        .position(|k| k.eliminated && k.offset.is_some()),
                    keys,
                    blocks: first_block..factor_blocks.len(),
                }
            })
            .collect();

        Ok(Self {
            storage,
            dim,
            reduced_dim,
            offsets,
            dims,
            eliminated,
            factors,
            factor_keys,
            factor_blocks,
            col_start,
            diagonal,
            len,
            col_ptr,
            row_idx,
            column_blocks,
        })
    }

    /// The keys of a factor of this layout, in the order of the factor's keys.
    pub fn keys(&self, factor: &FactorLayout) -> &[KeyLayout] {
        &self.factor_keys[factor.keys.clone()]
    }

    /// The blocks of the system matrix a factor of this layout adds to.
    fn blocks(&self, factor: &FactorLayout) -> &[BlockEntry] {
        &self.factor_blocks[factor.blocks.clone()]
    }

    /// Where block `(a, b)` of the system matrix (kept variables, `a`'s offset ≤ `b`'s) starts,
    /// relative to `col_start` of each of `b`'s columns; `None` if the pattern lacks it.
    pub fn block_base(&self, a: usize, b: usize) -> Option<usize> {
        let oa = self.offsets[a]?;
        let blocks = self.column_blocks.get(b)?;
        blocks.binary_search_by_key(&a, |&(v, _)| v).ok()?;
        Some(block_base(self.storage, &self.column_blocks, oa, a, b))
    }

    /// Adds the factor's `Jᵀr` into `gradient` (all of δ) and its `JᵀJ` blocks between kept
    /// variables into `hessian` (`jacobian` column-major, `residual_dim` rows).
    pub fn scatter(
        &self,
        factor: &FactorLayout,
        residual: &[f64],
        jacobian: &[f64],
        hessian: &mut [f64],
        gradient: &mut [f64],
    ) {
        // Monocular and stereo reprojections: the row count known at compile time.
        macro_rules! scatter_rows {
            ($rows:expr) => {
                self.scatter_sized(
                    factor,
                    residual,
                    Columns::new(jacobian, $rows),
                    hessian,
                    gradient,
                )
            };
        }
        match factor.residual_dim {
            2 => scatter_rows!(2),
            3 => scatter_rows!(3),
            rows => scatter_rows!(rows),
        }
    }

    /// [`scatter`](Self::scatter), inlined so that constant sizes unroll it.
    #[inline(always)]
    fn scatter_sized(
        &self,
        factor: &FactorLayout,
        residual: &[f64],
        columns: Columns<'_>,
        hessian: &mut [f64],
        gradient: &mut [f64],
    ) {
        let keys = self.keys(factor);
        for key in keys {
            if let Some(o) = key.offset {
                // Poses and landmarks: the sizes known at compile time.
                match key.dim {
                    6 => add_gradient(
                        &mut gradient[o..o + 6],
                        columns.block(key.column, 6),
                        residual,
                    ),
                    3 => add_gradient(
                        &mut gradient[o..o + 3],
                        columns.block(key.column, 3),
                        residual,
                    ),
                    n => add_gradient(
                        &mut gradient[o..o + n],
                        columns.block(key.column, n),
                        residual,
                    ),
                }
            }
        }
        for block in self.blocks(factor) {
            let (a, b) = (&keys[block.ka], &keys[block.kb]);
            match (a.dim, b.dim) {
                // A pose's own block.
                (6, 6) => self.add_block(block, a, b, [6, 6], columns, hessian),
                dims => self.add_block(block, a, b, dims.into(), columns, hessian),
            }
        }
    }

    /// Adds `J_aᵀ J_b` to its block of `hessian`, `[a.dim, b.dim] = dims`.
    #[inline(always)]
    fn add_block(
        &self,
        block: &BlockEntry,
        a: &KeyLayout,
        b: &KeyLayout,
        [a_dim, b_dim]: [usize; 2],
        columns: Columns<'_>,
        hessian: &mut [f64],
    ) {
        let ob = b.offset.unwrap_or(0);
        let diagonal = block.ka == block.kb;
        let (ja, jb) = (
            columns.block(a.column, a_dim),
            columns.block(b.column, b_dim),
        );
        for j in 0..b_dim {
            let start = self.col_start[ob + j] + block.base;
            let rows_in_block = if diagonal { j + 1 } else { a_dim };
            let target = &mut hessian[start..start + rows_in_block];
            for (i, h) in target.iter_mut().enumerate() {
                *h += dot(ja.get(i), jb.get(j));
            }
        }
    }
}

/// Adds `Jᵀr` of one key (its columns `block`) to its part of the gradient.
#[inline(always)]
fn add_gradient(gradient: &mut [f64], block: Columns<'_>, residual: &[f64]) {
    for (i, g) in gradient.iter_mut().enumerate() {
        *g += dot(block.get(i), residual);
    }
}
