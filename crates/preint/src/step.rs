//! One step of the preintegration (mean, bias Jacobians, covariance) on 3×3 blocks stored by
//! columns, written once over the [`Lanes`] backends and dispatched at run time.
//!
//! Every 3×3 product of the step is a sum of columns scaled by broadcast scalars: `M·x` is
//! `Σ m_j x_j`, `M [x]×` takes two columns per result column, and `[u]× B` uses the three
//! columns of `[u]×` and the elements of `B`. The covariance is kept whole (both triangles), so
//! the step needs no transpose. That keeps the four lanes busy with fused multiply-adds and
//! no shuffles, about twice as fast as the same arithmetic on `nalgebra`'s `Matrix3`.
//!
//! The rotation error is the *left* perturbation `ΔR = Exp(δφ)·ΔR̂` (in the frame at i,
//! `δφ = ΔR̂·δθ`), and so is the rotation's gyro-bias Jacobian: the transition matrix is then the
//! identity on `δφ` and every product with it is a cross product.

use crate::lanes::{Col, Lanes, Portable};
use crate::noise::ImuNoise;
use crate::so3::Increment;
use crate::types::ImuBias;
use nalgebra::{Matrix3, Vector3};

/// A 3×3 block, column by column.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Block(pub [Col; 3]);

/// A 3-vector in four lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Column(pub Col);

impl Block {
    pub const ZERO: Self = Self([[0.0; 4]; 3]);
    pub const IDENTITY: Self = Self([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ]);

    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.0[c][r])
    }
}

impl Column {
    pub const ZERO: Self = Self([0.0; 4]);

    pub fn vector(&self) -> Vector3<f64> {
        Vector3::new(self.0[0], self.0[1], self.0[2])
    }
}

/// What one step updates: the deltas, their bias Jacobians and the 9×9 covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct State {
    pub rotation: Block,
    pub position: Column,
    pub velocity: Column,
    /// `ΔR̂·∂δθ/∂bg` (the left form, see the module docs).
    pub rotation_gyro: Block,
    pub position_gyro: Block,
    pub position_accel: Block,
    pub velocity_gyro: Block,
    pub velocity_accel: Block,
    /// The symmetric covariance of `[δφ, δp, δv]`, `[row][column]` blocks, both triangles.
    pub cov: [[Block; 3]; 3],
}

impl State {
    pub const START: Self = Self {
        rotation: Block::IDENTITY,
        position: Column::ZERO,
        velocity: Column::ZERO,
        rotation_gyro: Block::ZERO,
        position_gyro: Block::ZERO,
        position_accel: Block::ZERO,
        velocity_gyro: Block::ZERO,
        velocity_accel: Block::ZERO,
        cov: [[Block::ZERO; 3]; 3],
    };
}

/// The bias part of the 15×15 covariance: the cross blocks `cov([δφ, δp, δv], [δbg, δba])` and
/// the (isotropic) bias drift variances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BiasState {
    /// `[row φ/p/v][column bg/ba]`.
    pub cross: [[Block; 2]; 3],
    /// Variance of each gyro and accel bias axis.
    pub gyro_var: f64,
    pub accel_var: f64,
}

impl BiasState {
    pub const START: Self = Self {
        cross: [[Block::ZERO; 2]; 3],
        gyro_var: 0.0,
        accel_var: 0.0,
    };
}

/// One raw reading held over `dt`, and the bias it is corrected with. By reference: the step
/// reads the caller's values directly, as a copy just written element by element and read back
/// as a vector would stall on store forwarding.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reading<'a> {
    pub gyro: &'a [f64; 3],
    pub accel: &'a [f64; 3],
    pub dt: f64,
    pub bias: &'a ImuBias,
}

/// Where the step runs, detected once per preintegration. AVX-512 adds nothing to the
/// arithmetic (the columns stay four lanes wide) but doubles the vector registers, which halves
/// the spills; letting the compiler widen the code to eight lanes was slower (it spent the lanes
/// on permutes). Only [`Backend::best`] makes the x86 variants, so holding one proves the CPU
/// has its features.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Backend {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2(pulp::x86::V3),
    #[cfg(target_arch = "x86_64")]
    Avx512(pulp::x86::V3, slam_simd::Avx512Vl),
}

impl Backend {
    /// The fastest this CPU runs.
    pub fn best() -> Self {
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = pulp::x86::V3::try_new() {
            return match slam_simd::Avx512Vl::try_new() {
                Some(wide) => Self::Avx512(simd, wide),
                None => Self::Avx2(simd),
            };
        }
        Self::Portable
    }

    /// Advances `state` (and the bias blocks of a combined preintegration) by one reading.
    #[inline]
    pub fn propagate(
        self,
        state: &mut State,
        bias: Option<&mut BiasState>,
        noise: &ImuNoise,
        reading: &Reading<'_>,
    ) {
        match self {
            Self::Portable => propagate_with(Portable, state, bias, noise, reading),
            #[cfg(target_arch = "x86_64")]
            Self::Avx2(simd) => simd.vectorize(
                #[inline(always)]
                || propagate_with(simd, state, bias, noise, reading),
            ),
            // the AVX2 step compiled with AVX-512VL's 32 vector registers
            #[cfg(target_arch = "x86_64")]
            Self::Avx512(simd, wide) => wide.vectorize(
                #[inline(always)]
                || propagate_with(simd, state, bias, noise, reading),
            ),
        }
    }
}

/// Three columns in registers.
type Cols<S> = [<S as Lanes>::V; 3];

/// `[e(0), e(1), e(2)]` for an expression `e` of the index `k`: a macro and not a closure, as a
/// closure would be compiled without the AVX2 features and could not inline the intrinsics.
macro_rules! map3 {
    ($k:ident => $e:expr) => {
        [
            {
                let $k = 0;
                $e
            },
            {
                let $k = 1;
                $e
            },
            {
                let $k = 2;
                $e
            },
        ]
    };
}

#[inline(always)]
fn load<S: Lanes>(s: S, b: &Block) -> Cols<S> {
    map3!(k => s.load(b.0[k]))
}

#[inline(always)]
fn store<S: Lanes>(s: S, m: &Cols<S>) -> Block {
    Block(map3!(k => s.store(m[k])))
}

/// `M x + y` for the vector `x` given by its elements.
#[inline(always)]
fn mul_vec_add<S: Lanes>(s: S, m: &Cols<S>, x: [f64; 3], y: S::V) -> S::V {
    let y = s.mul_add(m[0], s.splat(x[0]), y);
    let y = s.mul_add(m[1], s.splat(x[1]), y);
    s.mul_add(m[2], s.splat(x[2]), y)
}

#[inline(always)]
fn mul_vec<S: Lanes>(s: S, m: &Cols<S>, x: [f64; 3]) -> S::V {
    mul_vec_add(s, m, x, s.splat(0.0))
}

/// `M Nᵀ` for a stored `N`: column k is `M` times row k of `N`.
#[inline(always)]
fn mul_transposed<S: Lanes>(s: S, m: &Cols<S>, n: &Block) -> Cols<S> {
    map3!(k => mul_vec(s, m, [n.0[0][k], n.0[1][k], n.0[2][k]]))
}

/// `[u]× B` for a stored `B`, given the columns of `[u]×`.
#[inline(always)]
fn skew_mul<S: Lanes>(s: S, u_hat: &Cols<S>, b: &Block) -> Cols<S> {
    map3!(k => mul_vec(s, u_hat, [b.0[k][0], b.0[k][1], b.0[k][2]]))
}

/// `M [x]× + Y`: the columns `m₁x₂ − m₂x₁`, `m₂x₀ − m₀x₂`, `m₀x₁ − m₁x₀`, plus `Y`'s.
#[inline(always)]
fn mul_skew_add<S: Lanes>(s: S, m: &Cols<S>, x: [f64; 3], y: &Cols<S>) -> Cols<S> {
    let x = map3!(k => s.splat(x[k]));
    map3!(k => {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        s.neg_mul_add(m[j], x[i], s.mul_add(m[i], x[j], y[k]))
    })
}

/// `A x + B` column by column.
#[inline(always)]
fn scale_add<S: Lanes>(s: S, a: &Cols<S>, x: f64, b: &Cols<S>) -> Cols<S> {
    let x = s.splat(x);
    map3!(k => s.mul_add(a[k], x, b[k]))
}

/// `A + B`.
#[inline(always)]
fn add<S: Lanes>(s: S, a: &Cols<S>, b: &Cols<S>) -> Cols<S> {
    map3!(k => s.add(a[k], b[k]))
}

/// `A − B`.
#[inline(always)]
fn sub<S: Lanes>(s: S, a: &Cols<S>, b: &Cols<S>) -> Cols<S> {
    map3!(k => s.sub(a[k], b[k]))
}

/// `A + x I`.
#[inline(always)]
fn add_diagonal<S: Lanes>(s: S, a: &Cols<S>, x: f64) -> Cols<S> {
    let d = Block([[x, 0.0, 0.0, 0.0], [0.0, x, 0.0, 0.0], [0.0, 0.0, x, 0.0]]);
    add(s, a, &load(s, &d))
}

/// `R + c₁·R[w]× + c₂·R[w]×²`, as `R·Exp(w)` and `R·Jl(w)` are.
#[inline(always)]
fn quadratic<S: Lanes>(
    s: S,
    r: &Cols<S>,
    r_hat: &Cols<S>,
    c1: f64,
    r_hat2: &Cols<S>,
    c2: f64,
) -> Cols<S> {
    scale_add(s, r_hat2, c2, &scale_add(s, r_hat, c1, r))
}

/// The rows `[δφ, δp, δv]` of `L C` for a stored 9×3 block column `C` (`L` as in the
/// covariance of [`step`]): of the covariance's block columns and of the bias cross blocks.
#[inline(always)]
fn l_times<S: Lanes>(s: S, u_hat: &Cols<S>, dt: f64, [ct, cp, cv]: [&Block; 3]) -> [Cols<S>; 3] {
    let uc = skew_mul(s, u_hat, ct);
    let (cp, cv) = (load(s, cp), load(s, cv));
    [
        load(s, ct),
        scale_add(s, &uc, -0.5 * dt, &scale_add(s, &cv, dt, &cp)),
        sub(s, &cv, &uc),
    ]
}

/// The step, in two copies: without bias blocks nothing is kept live for them.
#[inline(always)]
fn propagate_with<S: Lanes>(
    s: S,
    st: &mut State,
    bias: Option<&mut BiasState>,
    noise: &ImuNoise,
    reading: &Reading<'_>,
) {
    match bias {
        None => step(s, st, None, noise, reading),
        Some(b) => step(s, st, Some(b), noise, reading),
    }
}

/// The step; see [`Preintegrated`](crate::Preintegrated) for the rule and the coordinates.
#[inline(always)]
fn step<S: Lanes>(
    s: S,
    st: &mut State,
    bias: Option<&mut BiasState>,
    noise: &ImuNoise,
    reading: &Reading<'_>,
) {
    let Reading {
        gyro,
        accel,
        dt,
        bias: b,
    } = *reading;
    let w = map3!(k => (gyro[k] - b.gyro[k]) * dt);
    let a = map3!(k => accel[k] - b.accel[k]);
    let half_dt = 0.5 * dt;
    let dt2_2 = half_dt * dt;
    let inc = Increment::new(&Vector3::from(w));
    let r = load(s, &st.rotation);
    let ra = mul_vec(s, &r, a);
    let ra_s = s.store(ra);
    let u = [ra_s[0] * dt, ra_s[1] * dt, ra_s[2] * dt];
    let half_u = u.map(|e| e * half_dt);
    let u_hat = map3!(k => {
        let mut c = [0.0; 4];
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        (c[i], c[j]) = (u[j], -u[i]);
        s.load(c)
    });

    // ΔR·Exp(w) and K = ΔR·Jl(w) (how gyro noise moves δφ) from R[w]× and
    // R[w]×² = (Rw)wᵀ − θ²R.
    let rw = mul_vec(s, &r, w);
    let zero = s.splat(0.0);
    let r_hat = mul_skew_add(s, &r, w, &[zero; 3]);
    let theta2 = s.splat(inc.theta2);
    let r_hat2 = map3!(k => s.neg_mul_add(r[k], theta2, s.mul(rw, s.splat(w[k]))));
    let r_next = quadratic(s, &r, &r_hat, inc.sinc, &r_hat2, inc.a);
    let k_mat = quadratic(s, &r, &r_hat, inc.a, &r_hat2, inc.b);

    // Bias Jacobians, from the values before the step; [u]×·J for the rotated acceleration.
    let u_jrg = skew_mul(s, &u_hat, &st.rotation_gyro);
    let (pa, pg) = (load(s, &st.position_accel), load(s, &st.position_gyro));
    let (va, vg) = (load(s, &st.velocity_accel), load(s, &st.velocity_gyro));
    st.position_accel = store(s, &scale_add(s, &r, -dt2_2, &scale_add(s, &va, dt, &pa)));
    st.position_gyro = store(
        s,
        &scale_add(s, &u_jrg, -half_dt, &scale_add(s, &vg, dt, &pg)),
    );
    st.velocity_accel = store(s, &scale_add(s, &r, -dt, &va));
    st.velocity_gyro = store(s, &sub(s, &vg, &u_jrg));
    let rg = load(s, &st.rotation_gyro);
    st.rotation_gyro = store(s, &scale_add(s, &k_mat, -dt, &rg));

    // Mean, with the rotation before the step.
    let (p, v) = (s.load(st.position.0), s.load(st.velocity.0));
    let p = s.mul_add(ra, s.splat(dt2_2), s.mul_add(v, s.splat(dt), p));
    st.position = Column(s.store(p));
    st.velocity = Column(s.store(s.mul_add(ra, s.splat(dt), v)));
    st.rotation = store(s, &r_next);

    // Covariance: P ← L P Lᵀ + noise, L = [[I,0,0], [−½dt U, I, dt I], [−U, 0, I]], U = [u]×.
    // X = L P row by row, then X Lᵀ column by column (−Uᵀ = U). Each block is stored once
    // complete, with its noise, so few columns are live at a time.
    // Variances of the noise on one step's rotation and velocity increments, `σ²/dt · dt²`
    // (white noise of density σ held over dt), written without a division. The bias error of a
    // combined preintegration enters the same way (see `propagate_bias`).
    let (mut gyro_step_var, mut accel_step_var) = (
        noise.gyro_noise_density.powi(2) * dt,
        noise.accel_noise_density.powi(2) * dt,
    );
    if let Some(b) = &bias {
        gyro_step_var += b.gyro_var * dt * dt;
        accel_step_var += b.accel_var * dt * dt;
    }
    let c = &mut st.cov;
    let [tt, x_pt, x_vt] = l_times(s, &u_hat, dt, map3!(i => &c[i][0]));
    let [tp, x_pp, x_vp] = l_times(s, &u_hat, dt, map3!(i => &c[i][1]));
    let [tv, x_pv, x_vv] = l_times(s, &u_hat, dt, map3!(i => &c[i][2]));

    // White gyro noise through [K dt; 0; 0]: K Kᵀ = R Jr Jrᵀ Rᵀ = I + c·[Rw]×² with
    // c = 2b − a² − b²θ² (as [w]×³ = −θ²[w]×), and [Rw]×² = (Rw)(Rw)ᵀ − θ²I.
    let cj = 2.0 * inc.b - inc.a * inc.a - inc.b * inc.b * inc.theta2;
    let rw_s = s.store(rw);
    let outer = map3!(k => s.mul(rw, s.splat(rw_s[k] * cj * gyro_step_var)));
    let gyro_diag = gyro_step_var * (1.0 - cj * inc.theta2);
    c[0][1] = store(
        s,
        &mul_skew_add(s, &tt, half_u, &scale_add(s, &tv, dt, &tp)),
    );
    c[0][2] = store(s, &mul_skew_add(s, &tt, u, &tv));
    c[0][0] = store(s, &add_diagonal(s, &add(s, &tt, &outer), gyro_diag));
    c[1][0] = store(s, &x_pt);
    c[2][0] = store(s, &x_vt);

    // White accel noise through [0; ½ΔR dt²; ΔR dt] (ΔR ΔRᵀ = I).
    let pp = mul_skew_add(s, &x_pt, half_u, &scale_add(s, &x_pv, dt, &x_pp));
    c[1][1] = store(s, &add_diagonal(s, &pp, accel_step_var * (0.25 * dt * dt)));
    let pv = mul_skew_add(s, &x_pt, u, &x_pv);
    c[1][2] = store(s, &add_diagonal(s, &pv, accel_step_var * half_dt));
    let vp = mul_skew_add(s, &x_vt, half_u, &scale_add(s, &x_vv, dt, &x_vp));
    c[2][1] = store(s, &add_diagonal(s, &vp, accel_step_var * half_dt));
    let vv = mul_skew_add(s, &x_vt, u, &x_vv);
    c[2][2] = store(s, &add_diagonal(s, &vv, accel_step_var));

    if let Some(b) = bias {
        propagate_bias(s, &mut st.cov, b, noise, &u_hat, &r, &k_mat, dt);
    }
}

/// The bias part of a combined step, after the 9×9 one: the bias error enters like the white
/// noise, through `G = −[K dt; ½ΔR dt²; ΔR dt]`. `P_xx += T + Tᵀ` with `T = L C Gᵀ`, and
/// `C ← L C + G P_bb` (`G P_bb Gᵀ` has the form of the white noise and was added with it).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn propagate_bias<S: Lanes>(
    s: S,
    cov: &mut [[Block; 3]; 3],
    b: &mut BiasState,
    noise: &ImuNoise,
    u_hat: &Cols<S>,
    r: &Cols<S>,
    k_mat: &Cols<S>,
    dt: f64,
) {
    let r_block = store(s, r);
    let dt2_2 = 0.5 * dt * dt;
    let lg = l_times(s, u_hat, dt, map3!(i => &b.cross[i][0]));
    let la = l_times(s, u_hat, dt, map3!(i => &b.cross[i][1]));
    let lg_b = map3!(i => store(s, &lg[i]));
    let la_b = map3!(i => store(s, &la[i]));
    let k_block = store(s, k_mat);
    // T's block (row, col) is (LC)_row G_colᵀ; Tᵀ's is G_row (LC)_colᵀ.
    let lc_gt = [
        map3!(i => mul_transposed(s, &lg[i], &k_block)),
        map3!(i => mul_transposed(s, &la[i], &r_block)),
    ];
    let g_lct = [
        map3!(i => mul_transposed(s, k_mat, &lg_b[i])),
        map3!(i => mul_transposed(s, r, &la_b[i])),
    ];
    let g_scale = [-dt, -dt2_2, -dt];
    // G's θ rows come from bg, its p and v rows from ba.
    let source = |i: usize| usize::from(i > 0);
    for (row, blocks) in cov.iter_mut().enumerate() {
        for (col, block) in blocks.iter_mut().enumerate() {
            let t = scale_add(s, &lc_gt[source(col)][row], g_scale[col], &load(s, block));
            *block = store(s, &scale_add(s, &g_lct[source(row)][col], g_scale[row], &t));
        }
    }
    let (sg, sa) = (b.gyro_var, b.accel_var);
    b.cross = [
        [store(s, &scale_add(s, k_mat, -dt * sg, &lg[0])), la_b[0]],
        [lg_b[1], store(s, &scale_add(s, r, -dt2_2 * sa, &la[1]))],
        [lg_b[2], store(s, &scale_add(s, r, -dt * sa, &la[2]))],
    ];
    b.gyro_var += noise.gyro_random_walk.powi(2) * dt;
    b.accel_var += noise.accel_random_walk.powi(2) * dt;
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Matrix3, SMatrix};
    use proptest::prelude::*;
    use slam_optim::lie::{LieGroup, So3, hat};

    fn block(m: &Matrix3<f64>) -> Block {
        Block(std::array::from_fn(|c| {
            [m[(0, c)], m[(1, c)], m[(2, c)], 0.0]
        }))
    }

    fn column(v: &Vector3<f64>) -> Column {
        Column([v.x, v.y, v.z, 0.0])
    }

    fn set_blocks(out: &mut DMatrix<f64>, row: usize, col: usize, m: &Matrix3<f64>) {
        out.view_mut((row, col), (3, 3)).copy_from(m);
    }

    /// The state and its dense 15×15 covariance `[δφ, δp, δv, δbg, δba]`, from random numbers.
    fn random_state(x: &[f64]) -> (State, BiasState, DMatrix<f64>) {
        let mut next = x.iter().copied().cycle();
        let mut mat = || Matrix3::from_fn(|_, _| next.next().unwrap());
        let rotation = So3::exp(&(mat().column(0) * 2.0)).matrix();
        let (position, velocity) = (mat().column(0).into_owned(), mat().column(1).into_owned());
        let jac = [mat(), mat(), mat(), mat(), mat()];
        // A symmetric 15×15 covariance with isotropic bias blocks, as the preintegration keeps.
        let m = DMatrix::from_fn(15, 15, |r, c| {
            ((r * 7 + c * 3) as f64 * 0.37 + x[(r + c) % x.len()]).sin()
        });
        let mut p = &m * m.transpose();
        let (gyro_var, accel_var) = (p[(9, 9)], p[(12, 12)]);
        p.view_mut((9, 9), (6, 6)).fill(0.0);
        for k in 0..3 {
            p[(9 + k, 9 + k)] = gyro_var;
            p[(12 + k, 12 + k)] = accel_var;
        }
        let sub = |r: usize, c: usize| -> Matrix3<f64> { p.fixed_view::<3, 3>(r, c).into_owned() };
        let state = State {
            rotation: block(&rotation),
            position: column(&position),
            velocity: column(&velocity),
            rotation_gyro: block(&jac[0]),
            position_gyro: block(&jac[1]),
            position_accel: block(&jac[2]),
            velocity_gyro: block(&jac[3]),
            velocity_accel: block(&jac[4]),
            cov: std::array::from_fn(|r| std::array::from_fn(|c| block(&sub(3 * r, 3 * c)))),
        };
        let bias = BiasState {
            cross: std::array::from_fn(|r| std::array::from_fn(|c| block(&sub(3 * r, 9 + 3 * c)))),
            gyro_var,
            accel_var,
        };
        (state, bias, p)
    }

    /// One step written densely: `P ← F P Fᵀ + Q` with the whole 15×15 transition, and the
    /// mean and Jacobian recursions of Forster et al. in the left rotation error.
    fn dense_step(
        st: &State,
        p: &DMatrix<f64>,
        noise: &ImuNoise,
        r: &Reading,
    ) -> (State, DMatrix<f64>) {
        let dt = r.dt;
        let w = (Vector3::from(*r.gyro) - r.bias.gyro) * dt;
        let a = Vector3::from(*r.accel) - r.bias.accel;
        let rot = st.rotation.matrix();
        let k = rot * So3::jl(&w);
        let u = hat(&(rot * a * dt));
        let i3 = Matrix3::identity();
        let mut f = DMatrix::identity(15, 15);
        set_blocks(&mut f, 3, 0, &(u * (-0.5 * dt)));
        set_blocks(&mut f, 3, 6, &(i3 * dt));
        set_blocks(&mut f, 6, 0, &(-u));
        set_blocks(&mut f, 0, 9, &(k * -dt));
        set_blocks(&mut f, 3, 12, &(rot * (-0.5 * dt * dt)));
        set_blocks(&mut f, 6, 12, &(rot * -dt));
        let mut g = DMatrix::zeros(15, 12);
        set_blocks(&mut g, 0, 0, &(k * dt));
        set_blocks(&mut g, 3, 3, &(rot * (0.5 * dt * dt)));
        set_blocks(&mut g, 6, 3, &(rot * dt));
        set_blocks(&mut g, 9, 6, &i3);
        set_blocks(&mut g, 12, 9, &i3);
        let q = SMatrix::<f64, 12, 1>::from_fn(|i, _| match i / 3 {
            0 => noise.gyro_noise_density.powi(2) / dt,
            1 => noise.accel_noise_density.powi(2) / dt,
            2 => noise.gyro_random_walk.powi(2) * dt,
            _ => noise.accel_random_walk.powi(2) * dt,
        });
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(q.as_slice()));
        let p_next = &f * p * f.transpose() + &g * q * g.transpose();

        let m = |b: &Block| b.matrix();
        let v = |c: &Column| c.vector();
        let ra = rot * a;
        let mut next = *st;
        next.rotation = block(&(rot * So3::exp(&w).matrix()));
        next.position = column(&(v(&st.position) + v(&st.velocity) * dt + ra * (0.5 * dt * dt)));
        next.velocity = column(&(v(&st.velocity) + ra * dt));
        next.position_accel =
            block(&(m(&st.position_accel) + m(&st.velocity_accel) * dt - rot * (0.5 * dt * dt)));
        next.position_gyro = block(
            &(m(&st.position_gyro) + m(&st.velocity_gyro) * dt
                - u * m(&st.rotation_gyro) * (0.5 * dt)),
        );
        next.velocity_accel = block(&(m(&st.velocity_accel) - rot * dt));
        next.velocity_gyro = block(&(m(&st.velocity_gyro) - u * m(&st.rotation_gyro)));
        next.rotation_gyro = block(&(m(&st.rotation_gyro) - k * dt));
        (next, p_next)
    }

    /// This CPU's best backend and the ones below it.
    fn backends() -> Vec<Backend> {
        match Backend::best() {
            Backend::Portable => vec![Backend::Portable],
            #[cfg(target_arch = "x86_64")]
            Backend::Avx2(simd) => vec![Backend::Portable, Backend::Avx2(simd)],
            #[cfg(target_arch = "x86_64")]
            best @ Backend::Avx512(simd, _) => {
                vec![Backend::Portable, Backend::Avx2(simd), best]
            }
        }
    }

    fn max_diff(a: &Block, b: &Block) -> f64 {
        (a.matrix() - b.matrix()).amax()
    }

    /// The largest error of the mean and Jacobians, and of the covariance relative to its
    /// largest element (all 9×9 blocks, both triangles; the bias blocks when there are any).
    fn errors(got: &State, bias: Option<&BiasState>, want: &State, p: &DMatrix<f64>) -> (f64, f64) {
        let mean = [
            max_diff(&got.rotation, &want.rotation),
            (got.position.vector() - want.position.vector()).amax(),
            (got.velocity.vector() - want.velocity.vector()).amax(),
            max_diff(&got.rotation_gyro, &want.rotation_gyro),
            max_diff(&got.position_gyro, &want.position_gyro),
            max_diff(&got.position_accel, &want.position_accel),
            max_diff(&got.velocity_gyro, &want.velocity_gyro),
            max_diff(&got.velocity_accel, &want.velocity_accel),
        ];
        let block = |r: usize, c: usize| p.fixed_view::<3, 3>(r, c).into_owned();
        let mut cov: f64 = 0.0;
        for r in 0..3 {
            for c in 0..3 {
                cov = cov.max((got.cov[r][c].matrix() - block(3 * r, 3 * c)).amax());
            }
        }
        if let Some(b) = bias {
            for r in 0..3 {
                for c in 0..2 {
                    cov = cov.max((b.cross[r][c].matrix() - block(3 * r, 9 + 3 * c)).amax());
                }
            }
            cov = cov.max(
                (b.gyro_var - p[(9, 9)])
                    .abs()
                    .max((b.accel_var - p[(12, 12)]).abs()),
            );
        }
        (mean.into_iter().fold(0.0, f64::max), cov / p.amax())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn every_backend_matches_the_dense_step(
            x in prop::collection::vec(-1.0..1.0f64, 40),
            gyro in prop::array::uniform3(-3.0..3.0f64),
            accel in prop::array::uniform3(-20.0..20.0f64),
            dt in prop::sample::select(vec![1e-4, 0.005, 0.05]),
        ) {
            let noise = ImuNoise::euroc();
            let bias = ImuBias::new(
                Vector3::new(x[0], x[1], x[2]) * 0.01,
                Vector3::new(x[3], x[4], x[5]) * 0.1,
            );
            let reading = Reading { gyro: &gyro, accel: &accel, dt, bias: &bias };
            let (state, bias_state, p) = random_state(&x);
            let (want, p_want) = dense_step(&state, &p, &noise, &reading);
            // Without bias blocks: the same with no bias error.
            let mut p9 = p.clone();
            p9.view_mut((9, 0), (6, 15)).fill(0.0);
            p9.view_mut((0, 9), (15, 6)).fill(0.0);
            let (_, p9_want) = dense_step(&state, &p9, &noise, &reading);
            for backend in backends() {
                let (mut got, mut b) = (state, bias_state);
                backend.propagate(&mut got, Some(&mut b), &noise, &reading);
                let (mean, cov) = errors(&got, Some(&b), &want, &p_want);
                prop_assert!(mean < 1e-13 && cov < 1e-14, "{backend:?} combined: {mean:e} {cov:e}");
                let mut plain = state;
                backend.propagate(&mut plain, None, &noise, &reading);
                let (mean, cov) = errors(&plain, None, &want, &p9_want);
                prop_assert!(mean < 1e-13 && cov < 1e-14, "{backend:?} 9×9: {mean:e} {cov:e}");
            }
        }
    }
}
