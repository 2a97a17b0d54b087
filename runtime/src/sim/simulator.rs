//! The streaming simulator of a [`DiscreteSystem`]:
//! `x_{k+1} = A_d x_k + B_d u_k`, `y_k = C x_k + D u_k`, `t_k = k T`.
//!
//! This module owns [`Simulator`]. Inputs are pulled at each step from
//! [`InputSource`]s, each wired to a list of input indices (several sources on the same
//! input add up; an input without a source is zero). Each output sample `y_k` is pushed
//! to a sink callback `sink(k, t_k, y_k)` and then forgotten: memory is `O(n (n + m))`
//! whatever the duration. Only the current state is kept ([`Simulator::state`]).
//!
//! **Stepping.** Two exact representations of the same recursion ([`Stepping`]):
//! - *modal* (the default when it is well conditioned): the real block-diagonal modal form
//!   `A_d = V Λ V⁻¹`, `Λ` with a 1×1 block `λ` per real eigenvalue and a 2×2 block
//!   `[[a, b], [−b, a]]` per complex pair `a ± i b` (the columns of `V` are the real and
//!   imaginary parts `p, q` of an eigenvector, its phase chosen so that `p ⟂ q`, scaled so
//!   that `‖p‖² + ‖q‖² = 2`; a real eigenvector has unit norm). The state stepped is
//!   `z = V⁻¹ x`: `z_{k+1} = Λ z_k + (V⁻¹ B_d) u_k`, `y_k = (C V) z_k + D u_k`. A step costs
//!   `3n + n m + p (n + m)` multiply-adds instead of `(n + p)(n + m)`. The eigenvectors
//!   are faer's; one whose residual `‖A_d w − λ w‖` exceeds `1e-13 n ‖A_d‖_F` (faer's can,
//!   for clustered eigenvalues near 1: slow modes at a high rate) is refined by two steps
//!   of inverse iteration. The form is used only when the eigendecomposition succeeds,
//!   every eigenvector meets that residual, every complex eigenvalue comes with its conjugate,
//!   `κ₂(V) ≤` [`MAX_MODAL_CONDITION`] and the residual `‖A_d V − V Λ‖_F ≤ 1e-12 n ‖A_d‖_F
//!   ‖V‖_F`: rounding in the modal coordinates is amplified by at most `κ₂(V)`, so a step
//!   of the two forms agrees to about `κ₂(V) ε` relative. Over a run, rounding accumulates
//!   in either form as in any recursion, most in the slow modes (a mode with `|λ|` near 1
//!   sums about `1/(1 − |λ|)` steps of it): the FIREBall closed loop at 200 Hz
//!   (`κ₂(V) = 8.4e3`, slowest `|λ| = 1 − 5e-6`) agrees to 7e-7 of its largest output over
//!   600 s and to 3e-12 on its RPE. A defective or nearly defective `A_d` (a
//!   Jordan block, close eigenvalues with nearly parallel eigenvectors) has a large `κ₂(V)`
//!   and is stepped in the dense form.
//! - *dense*: two contiguous row-major buffers, `[A_d | B_d]` (`n × (n + m)`) and
//!   `[C | D]` (`p × (n + m)`), applied to the one vector `[x_k; u_k]`.
//!
//! In both, each output (and each dense state entry) is one dot product of contiguous
//! memory, computed four rows at a time with eight independent accumulators (vectorised by
//! the compiler; on x86-64 with AVX2 and FMA a dispatched copy of the kernels uses them);
//! the modal state update is three element-wise products and one `axpy` per non-zero
//! input. The same seed and inputs give bit-identical outputs on the same machine and
//! stepping.

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, c64};

use super::discretize::DiscreteSystem;
use super::sources::InputSource;
use crate::LtiError;

struct Wired<'a> {
    source: Box<dyn InputSource + 'a>,
    inputs: Vec<usize>,
    buffer: Vec<f64>,
}

/// The largest condition number `κ₂(V)` of the eigenvector matrix for which
/// [`Stepping::Auto`] steps in the modal form (the two forms then agree to about
/// `κ₂(V) ε ≈ 2e-10` relative).
pub const MAX_MODAL_CONDITION: f64 = 1e6;

/// Which representation of `A_d` the simulator steps with (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stepping {
    /// The real block-diagonal modal form when its eigenvector matrix is well conditioned
    /// (`κ₂(V) ≤` [`MAX_MODAL_CONDITION`]), else the dense form.
    #[default]
    Auto,
    /// The dense `[A_d | B_d]` always.
    Dense,
}

/// The real block-diagonal modal form of `A_d` (see the module documentation).
struct Modal {
    /// Diagonal of `Λ` (`n`).
    diag: Vec<f64>,
    /// Superdiagonal `Λ[i, i+1]` (`n`, 0 outside the 2×2 blocks and at `n − 1`).
    sup: Vec<f64>,
    /// Subdiagonal `Λ[i, i−1]` (`n`, 0 outside the 2×2 blocks and at 0).
    sub: Vec<f64>,
    /// `V⁻¹ B_d`, column-major `n × m`.
    bm: Vec<f64>,
    /// `V`: `x = V z`.
    v: Mat<f64>,
    /// `V⁻¹`: `z = V⁻¹ x`.
    v_inv: Mat<f64>,
}

/// `‖A_d w − λ w‖₂ / ‖w‖₂` for a complex vector `w`.
fn eig_residual(ad: &Mat<f64>, lam: c64, w: &[c64]) -> f64 {
    let (mut res, mut nw) = (0.0, 0.0);
    for (r, wr) in w.iter().enumerate() {
        let mut acc = -lam * wr;
        for (j, wj) in w.iter().enumerate() {
            acc += wj * ad[(r, j)];
        }
        res += acc.norm_sqr();
        nw += wr.norm_sqr();
    }
    (res / nw).sqrt()
}

/// Two steps of inverse iteration on `A_d − λ I` from `w` (in complex arithmetic): an
/// eigenvector as accurate as `λ` allows. `None` if the solve is not finite.
fn refine_eigenvector(ad: &Mat<f64>, lam: c64, w: &[c64]) -> Option<Vec<c64>> {
    let n = w.len();
    // A shift a few ulps off λ keeps the factorisation finite when λ is exact.
    let shift = lam + c64::new(8.0 * f64::EPSILON * (1.0 + lam.norm()), 0.0);
    let m = Mat::<c64>::from_fn(n, n, |i, j| {
        c64::new(ad[(i, j)], 0.0) - if i == j { shift } else { c64::new(0.0, 0.0) }
    });
    let lu = m.partial_piv_lu();
    let mut x = Mat::<c64>::from_fn(n, 1, |i, _| w[i]);
    for _ in 0..2 {
        x = lu.solve(&x);
        let norm = (0..n).map(|i| x[(i, 0)].norm_sqr()).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        for i in 0..n {
            x[(i, 0)] /= norm;
        }
    }
    Some((0..n).map(|i| x[(i, 0)]).collect())
}

/// The real modal form of `sys` with `C V`, and `κ₂(V)` when it was computed; the form is
/// `None` when it is not usable (see the module documentation).
fn modal_form(sys: &DiscreteSystem) -> (Option<(Modal, Mat<f64>)>, Option<f64>) {
    let n = sys.nstates();
    if n == 0 {
        return (None, None);
    }
    let Ok((s, u)) = crate::eig::real_eigen(sys.ad.as_ref(), "the discrete A") else {
        return (None, None);
    };
    let ad_norm = sys.ad.norm_l2();
    // Per eigenvector, ‖A_d w − λ w‖ ≤ this (‖w‖ = 1): a backward-stable eigensolver gives
    // about n ε ‖A_d‖; eigenvectors of clustered eigenvalues may need refining.
    let tol = 1e-13 * n as f64 * ad_norm.max(f64::MIN_POSITIVE);
    let mut v = Mat::<f64>::zeros(n, n);
    let (mut diag, mut sup, mut sub) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut i = 0;
    while i < n {
        let lam = s[i];
        let pair = lam.im != 0.0;
        // A complex pair a ± ib comes as two consecutive conjugate eigenvalues.
        if pair && (i + 1 >= n || (s[i + 1] - lam.conj()).norm() > 1e-12 * lam.norm()) {
            return (None, None);
        }
        let mut w: Vec<c64> = (0..n)
            .map(|r| {
                if pair {
                    u[(r, i)]
                } else {
                    c64::new(u[(r, i)].re, 0.0)
                }
            })
            .collect();
        let norm = w.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return (None, None);
        }
        w.iter_mut().for_each(|x| *x /= norm);
        let accurate = eig_residual(&sys.ad, lam, &w) <= tol; // false for NaN
        if !accurate {
            match refine_eigenvector(&sys.ad, lam, &w) {
                Some(better) if eig_residual(&sys.ad, lam, &better) <= tol => w = better,
                _ => return (None, None),
            }
        }
        if !pair {
            // A real eigenvalue: the eigenvector up to a complex phase; its real direction.
            let k = (0..n)
                .max_by(|&a, &b| w[a].norm().total_cmp(&w[b].norm()))
                .expect("invariant: n > 0");
            let phase = w[k].conj() / w[k].norm();
            let norm = w.iter().map(|x| (x * phase).re.powi(2)).sum::<f64>().sqrt();
            for r in 0..n {
                v[(r, i)] = (w[r] * phase).re / norm;
            }
            diag[i] = lam.re;
            i += 1;
            continue;
        }
        // λ = a + ib with eigenvector p + iq gives A_d [p q] = [p q] [[a, b], [−b, a]].
        let (mut pp, mut qq, mut pq) = (0.0, 0.0, 0.0);
        for x in &w {
            pp += x.re * x.re;
            qq += x.im * x.im;
            pq += x.re * x.im;
        }
        // The phase e^{iφ} that makes p ⟂ q: tan 2φ = −2 p·q / (p·p − q·q).
        let phi = 0.5 * (-2.0 * pq).atan2(pp - qq);
        let (sn, cs) = phi.sin_cos();
        let scale = (0.5 * (pp + qq)).sqrt();
        for (r, x) in w.iter().enumerate() {
            v[(r, i)] = (x.re * cs - x.im * sn) / scale;
            v[(r, i + 1)] = (x.re * sn + x.im * cs) / scale;
        }
        diag[i] = lam.re;
        diag[i + 1] = lam.re;
        sup[i] = lam.im;
        sub[i + 1] = -lam.im;
        i += 2;
    }
    let Ok(sv) = v.singular_values() else {
        return (None, None);
    };
    let (smax, smin) = (sv[0], sv[n - 1]);
    let cond = if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    };
    let well_conditioned = cond <= MAX_MODAL_CONDITION;
    if !well_conditioned {
        return (None, Some(cond));
    }
    // The whole form: ‖A_d V − V Λ‖_F.
    let av = &sys.ad * &v;
    let mut res = 0.0;
    for j in 0..n {
        for r in 0..n {
            let mut vl = v[(r, j)] * diag[j];
            if j > 0 {
                vl += v[(r, j - 1)] * sup[j - 1];
            }
            if j + 1 < n {
                vl += v[(r, j + 1)] * sub[j + 1];
            }
            res += (av[(r, j)] - vl).powi(2);
        }
    }
    let exact = res.sqrt() <= 1e-12 * n as f64 * ad_norm * v.norm_l2(); // false for NaN
    if !exact {
        return (None, Some(cond));
    }
    let lu = v.partial_piv_lu();
    let v_inv = lu.inverse();
    let bmat = lu.solve(&sys.bd);
    let cv = &sys.c * &v;
    let m = sys.ninputs();
    let mut bm = vec![0.0; n * m];
    for j in 0..m {
        for r in 0..n {
            bm[j * n + r] = bmat[(r, j)];
        }
    }
    let finite = |a: &Mat<f64>| a.col_iter().all(|c| c.iter().all(|x| x.is_finite()));
    if !(bm.iter().all(|x| x.is_finite()) && finite(&v_inv) && finite(&cv)) {
        return (None, Some(cond));
    }
    (
        Some((
            Modal {
                diag,
                sup,
                sub,
                bm,
                v,
                v_inv,
            },
            cv,
        )),
        Some(cond),
    )
}

/// A streaming simulator of a discrete-time system (see the module documentation).
pub struct Simulator<'a> {
    n: usize,
    m: usize,
    p: usize,
    ts: f64,
    /// `[A_d | B_d]`, row-major `n × (n + m)` (dense stepping; empty in modal stepping).
    ab: Vec<f64>,
    /// `[C | D]` (dense) or `[C V | D]` (modal), row-major `p × (n + m)`.
    cd: Vec<f64>,
    /// The modal form, when stepping in it.
    modal: Option<Modal>,
    /// `κ₂(V)` when the modal form was computed.
    condition: Option<f64>,
    /// `[x_k; u_k]` (dense) or `[z_k; u_k]` (modal).
    xu: Vec<f64>,
    next: Vec<f64>,
    y: Vec<f64>,
    sources: Vec<Wired<'a>>,
    k: u64,
}

impl<'a> Simulator<'a> {
    /// A simulator of `sys` from the zero state at `t = 0`, stepping in the modal form
    /// when it is well conditioned ([`Stepping::Auto`]).
    pub fn new(sys: &DiscreteSystem) -> Result<Self, LtiError> {
        Self::with_stepping(sys, Stepping::Auto)
    }

    /// A simulator of `sys` from the zero state at `t = 0` with the given stepping.
    pub fn with_stepping(sys: &DiscreteSystem, stepping: Stepping) -> Result<Self, LtiError> {
        let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
        if sys.bd.nrows() != n || sys.c.ncols() != n || sys.d.nrows() != p || sys.d.ncols() != m {
            return Err(LtiError::DimensionMismatch {
                context: "Simulator::new".into(),
                expected: format!("A_d {n}×{n}, B_d {n}×{m}, C {p}×{n}, D {p}×{m}"),
                found: format!(
                    "B_d {}×{}, C {}×{}, D {}×{}",
                    sys.bd.nrows(),
                    sys.bd.ncols(),
                    sys.c.nrows(),
                    sys.c.ncols(),
                    sys.d.nrows(),
                    sys.d.ncols()
                ),
            });
        }
        if !(sys.ts.is_finite() && sys.ts > 0.0) {
            return Err(LtiError::InvalidArgument(format!(
                "sampling period must be positive, got {}",
                sys.ts
            )));
        }
        let w = n + m;
        let all = [&sys.ad, &sys.bd, &sys.c, &sys.d];
        if all
            .iter()
            .any(|a| a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())))
        {
            return Err(LtiError::NonFinite {
                context: "Simulator::new: system matrices".into(),
            });
        }
        let (modal, condition) = match stepping {
            Stepping::Auto => modal_form(sys),
            Stepping::Dense => (None, None),
        };
        let (modal, c) = match modal {
            Some((modal, cv)) => (Some(modal), cv),
            None => (None, sys.c.clone()),
        };
        let mut ab = Vec::new();
        if modal.is_none() {
            ab = vec![0.0; n * w];
            for i in 0..n {
                for j in 0..n {
                    ab[i * w + j] = sys.ad[(i, j)];
                }
                for j in 0..m {
                    ab[i * w + n + j] = sys.bd[(i, j)];
                }
            }
        }
        let mut cd = vec![0.0; p * w];
        for i in 0..p {
            for j in 0..n {
                cd[i * w + j] = c[(i, j)];
            }
            for j in 0..m {
                cd[i * w + n + j] = sys.d[(i, j)];
            }
        }
        Ok(Self {
            n,
            m,
            p,
            ts: sys.ts,
            ab,
            cd,
            modal,
            condition,
            xu: vec![0.0; w],
            next: vec![0.0; n],
            y: vec![0.0; p],
            sources: Vec::new(),
            k: 0,
        })
    }

    /// Wires `source` to the inputs `inputs` (its channel `i` adds into input
    /// `inputs[i]`).
    pub fn with_source(
        mut self,
        inputs: &[usize],
        source: impl InputSource + 'a,
    ) -> Result<Self, LtiError> {
        if source.channels() != inputs.len() {
            return Err(LtiError::DimensionMismatch {
                context: "Simulator::with_source".into(),
                expected: format!("{} input indices (one per channel)", source.channels()),
                found: format!("{}", inputs.len()),
            });
        }
        if let Some(&bad) = inputs.iter().find(|&&i| i >= self.m) {
            return Err(LtiError::InvalidArgument(format!(
                "input index {bad} out of range (the system has {} inputs)",
                self.m
            )));
        }
        self.sources.push(Wired {
            buffer: vec![0.0; inputs.len()],
            inputs: inputs.to_vec(),
            source: Box::new(source),
        });
        Ok(self)
    }

    /// Sets the current state (length `n`).
    pub fn with_initial_state(mut self, x0: &[f64]) -> Result<Self, LtiError> {
        if x0.len() != self.n {
            return Err(LtiError::DimensionMismatch {
                context: "Simulator::with_initial_state".into(),
                expected: format!("{} states", self.n),
                found: format!("{}", x0.len()),
            });
        }
        match &self.modal {
            Some(modal) => {
                for (i, z) in self.xu[..self.n].iter_mut().enumerate() {
                    *z = (0..self.n).map(|j| modal.v_inv[(i, j)] * x0[j]).sum();
                }
            }
            None => self.xu[..self.n].copy_from_slice(x0),
        }
        Ok(self)
    }

    /// The current state `x_k` (in the coordinates of the system given; in modal
    /// stepping, `V z_k`).
    pub fn state(&self) -> Vec<f64> {
        let z = &self.xu[..self.n];
        match &self.modal {
            Some(modal) => (0..self.n)
                .map(|i| (0..self.n).map(|j| modal.v[(i, j)] * z[j]).sum())
                .collect(),
            None => z.to_vec(),
        }
    }

    /// Whether the simulator steps in the modal form (else the dense one).
    pub fn is_modal(&self) -> bool {
        self.modal.is_some()
    }

    /// The condition number `κ₂(V)` of the modal form's eigenvector matrix, when it was
    /// computed ([`Stepping::Auto`] and a successful eigendecomposition), whether or not
    /// the modal form is used.
    pub fn modal_condition(&self) -> Option<f64> {
        self.condition
    }

    /// Number of outputs `p` (the length of each sample pushed to the sink).
    pub fn noutputs(&self) -> usize {
        self.p
    }

    /// The index `k` of the next step.
    pub fn step_index(&self) -> u64 {
        self.k
    }

    /// Runs `steps` steps: for each, reads the inputs `u_k`, pushes `sink(k, t_k, y_k)`,
    /// then advances the state. A further call continues from where this one stopped.
    pub fn run(&mut self, steps: u64, mut sink: impl FnMut(u64, f64, &[f64])) {
        let (n, w) = (self.n, self.n + self.m);
        let kernel = select_kernel();
        let modal_step = select_modal_kernel();
        for _ in 0..steps {
            let t = self.k as f64 * self.ts;
            let u = &mut self.xu[n..];
            u.fill(0.0);
            for s in &mut self.sources {
                s.source.fill(self.k, t, &mut s.buffer);
                for (&i, &v) in s.inputs.iter().zip(&s.buffer) {
                    u[i] += v;
                }
            }
            kernel(&self.cd, w, &self.xu, &mut self.y);
            sink(self.k, t, &self.y);
            match &self.modal {
                Some(modal) => modal_step(modal, &self.xu, &mut self.next),
                None => kernel(&self.ab, w, &self.xu, &mut self.next),
            }
            self.xu[..n].copy_from_slice(&self.next);
            self.k += 1;
        }
    }
}

type Kernel = fn(&[f64], usize, &[f64], &mut [f64]);
type ModalKernel = fn(&Modal, &[f64], &mut [f64]);

fn select_modal_kernel() -> ModalKernel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return modal_avx2;
        }
    }
    modal_portable
}

#[cfg(target_arch = "x86_64")]
fn modal_avx2(modal: &Modal, xu: &[f64], next: &mut [f64]) {
    // SAFETY: selected only after `is_x86_feature_detected!("avx2")` and `("fma")`.
    unsafe { modal_avx2_inner(modal, xu, next) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn modal_avx2_inner(modal: &Modal, xu: &[f64], next: &mut [f64]) {
    modal_body(modal, xu, next, true)
}

fn modal_portable(modal: &Modal, xu: &[f64], next: &mut [f64]) {
    modal_body(modal, xu, next, false)
}

/// `next = Λ z + (V⁻¹ B_d) u` for `xu = [z; u]`: the tridiagonal `Λ` as three element-wise
/// products, then one `axpy` per non-zero input.
#[inline(always)]
fn modal_body(modal: &Modal, xu: &[f64], next: &mut [f64], fused: bool) {
    let n = next.len();
    let (z, u) = xu.split_at(n);
    for ((o, &d), &x) in next.iter_mut().zip(&modal.diag).zip(z) {
        *o = d * x;
    }
    for ((o, &s), &x) in next[..n - 1].iter_mut().zip(&modal.sup).zip(&z[1..]) {
        *o = madd(fused, s, x, *o);
    }
    for ((o, &s), &x) in next[1..].iter_mut().zip(&modal.sub[1..]).zip(z) {
        *o = madd(fused, s, x, *o);
    }
    for (&uj, col) in u.iter().zip(modal.bm.chunks_exact(n)) {
        if uj != 0.0 {
            for (o, &b) in next.iter_mut().zip(col) {
                *o = madd(fused, b, uj, *o);
            }
        }
    }
}

fn select_kernel() -> Kernel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return matvec_avx2;
        }
    }
    matvec_portable
}

#[cfg(target_arch = "x86_64")]
fn matvec_avx2(a: &[f64], w: usize, v: &[f64], out: &mut [f64]) {
    // SAFETY: selected only after `is_x86_feature_detected!("avx2")` and `("fma")`.
    unsafe { matvec_avx2_inner(a, w, v, out) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn matvec_avx2_inner(a: &[f64], w: usize, v: &[f64], out: &mut [f64]) {
    matvec_body(a, w, v, out, true)
}

fn matvec_portable(a: &[f64], w: usize, v: &[f64], out: &mut [f64]) {
    matvec_body(a, w, v, out, false)
}

#[inline(always)]
fn madd(fused: bool, x: f64, y: f64, acc: f64) -> f64 {
    if fused {
        x.mul_add(y, acc)
    } else {
        acc + x * y
    }
}

/// `out = A v`, `A` row-major with `w` columns, `v.len() == w`.
#[inline(always)]
fn matvec_body(a: &[f64], w: usize, v: &[f64], out: &mut [f64], fused: bool) {
    debug_assert_eq!(v.len(), w);
    debug_assert_eq!(a.len(), out.len() * w);
    let rows = out.len();
    let main = w - w % 8;
    let (v8, vt) = v.split_at(main);
    let mut r = 0;
    while r + 4 <= rows {
        let rs = [
            &a[r * w..(r + 1) * w],
            &a[(r + 1) * w..(r + 2) * w],
            &a[(r + 2) * w..(r + 3) * w],
            &a[(r + 3) * w..(r + 4) * w],
        ];
        let mut acc = [[0.0_f64; 8]; 4];
        for (c, vc) in v8.chunks_exact(8).enumerate() {
            for (q, row) in rs.iter().enumerate() {
                let rc = &row[c * 8..c * 8 + 8];
                for l in 0..8 {
                    acc[q][l] = madd(fused, rc[l], vc[l], acc[q][l]);
                }
            }
        }
        for (q, row) in rs.iter().enumerate() {
            let mut s = ((acc[q][0] + acc[q][4]) + (acc[q][1] + acc[q][5]))
                + ((acc[q][2] + acc[q][6]) + (acc[q][3] + acc[q][7]));
            for (x, y) in row[main..].iter().zip(vt) {
                s = madd(fused, *x, *y, s);
            }
            out[r + q] = s;
        }
        r += 4;
    }
    while r < rows {
        let row = &a[r * w..(r + 1) * w];
        let mut acc = [0.0_f64; 8];
        for (rc, vc) in row[..main].chunks_exact(8).zip(v8.chunks_exact(8)) {
            for l in 0..8 {
                acc[l] = madd(fused, rc[l], vc[l], acc[l]);
            }
        }
        let mut s =
            ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
        for (x, y) in row[main..].iter().zip(vt) {
            s = madd(fused, *x, *y, s);
        }
        out[r] = s;
        r += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_agree_with_naive_matvec() {
        for (rows, w) in [(1, 1), (3, 7), (5, 9), (9, 161), (150, 161), (4, 16)] {
            let a: Vec<f64> = (0..rows * w)
                .map(|i| ((i * 37 % 101) as f64 - 50.0) / 7.0)
                .collect();
            let v: Vec<f64> = (0..w).map(|i| ((i * 13 % 17) as f64 - 8.0) / 3.0).collect();
            let naive: Vec<f64> = (0..rows)
                .map(|r| (0..w).map(|j| a[r * w + j] * v[j]).sum())
                .collect();
            let mut out = vec![0.0; rows];
            matvec_portable(&a, w, &v, &mut out);
            let mut out2 = vec![0.0; rows];
            select_kernel()(&a, w, &v, &mut out2);
            for r in 0..rows {
                let s = naive[r].abs().max(1.0);
                assert!((out[r] - naive[r]).abs() < 1e-12 * s * w as f64);
                assert!((out2[r] - naive[r]).abs() < 1e-12 * s * w as f64);
            }
        }
    }
}
