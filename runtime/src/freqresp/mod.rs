//! Frequency response `G(jω) = C (jωI − A)⁻¹ B + D` over many frequencies (rad/s).
//!
//! This module owns [`FrequencyEvaluator`], [`freqresp`], [`sigma`] and [`logspace`].
//! The state matrix is reduced once to upper Hessenberg form by an orthogonal similarity
//! `A = Q H Qᵀ` (faer's Householder reduction); `QᵀB` and `CQ` are precomputed.
//! At each frequency `jωI − H` is factorised by Gaussian elimination with partial pivoting
//! specialised to Hessenberg matrices (one subdiagonal entry to eliminate per column,
//! pivoting between two adjacent rows), O(n²), and `G = CQ (jωI − H)⁻¹ QᵀB + D` follows in
//! O(n² p) more. [`FrequencyEvaluator::eval`] streams the factorisation (no
//! `n × n` complex storage, see `eval_streaming`); the stored factors serve the H∞ peak
//! searches, which need `G` and the slope `uᴴ (dG/dω) v` of `σ_max`: `eval_factored` and
//! `derivative_along` take `min(p, m)` solves (transposed ones when `p ≤ m`) and one more,
//! never the full `dG/dω` (`eval_with_derivative`, `2m` solves, kept as the reference of
//! the tests). A frequency at which `jωI − A` is numerically
//! singular (a pole on the imaginary axis) is [`LtiError::Singular`], never NaN.
//! Frequencies are parallelised with rayon.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::{Conj, Mat, MatRef, Par, Spec, c64};
use rayon::prelude::*;

use crate::{LtiError, StateSpace};

mod lu;
pub(crate) use lu::HessenbergLu;

/// Precomputed Hessenberg data for fast evaluation of `G(jω)` at many frequencies.
#[derive(Debug, Clone)]
pub struct FrequencyEvaluator {
    n: usize,
    m: usize,
    p: usize,
    /// `H` row-major (`n × n`), zero below the first subdiagonal.
    h: Vec<f64>,
    /// `QᵀB` row-major (`n × m`).
    qb: Vec<f64>,
    /// `CQ` row-major (`p × n`).
    cq: Vec<f64>,
    /// `D` (`p × m`).
    d: Mat<f64>,
    /// `‖H‖∞`, the scale of the singularity test.
    hnorm: f64,
}

/// `A = Q H Qᵀ` by faer's Householder reduction to upper Hessenberg form, with `QᵀB` and
/// `CQ` (the reflectors applied to `B` and `C`, `Q` never formed). Entries of `H` below its
/// subdiagonal are not referenced by the callers.
fn hessenberg_with(sys: &StateSpace) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    use faer::linalg::evd::hessenberg;
    use faer::linalg::householder as hh;
    let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    let mut a = sys.a().to_owned();
    let mut qb = sys.b().to_owned();
    let mut cq = sys.c().to_owned();
    if n < 3 {
        return (a, qb, cq); // already Hessenberg: Q = I
    }
    let par = Par::Seq;
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
    let mut factor = Mat::<f64>::zeros(bs, n - 1);
    let params: Spec<hessenberg::HessenbergParams, f64> = Spec::default();
    let mut mem = MemBuffer::new(StackReq::any_of(&[
        hessenberg::hessenberg_in_place_scratch::<f64>(n, bs, par, params),
        hh::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<f64>(
            n - 1,
            bs,
            m,
        ),
        hh::apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(n - 1, bs, p),
    ]));
    let stack = MemStack::new(&mut mem);
    hessenberg::hessenberg_in_place(a.as_mut(), factor.as_mut(), par, stack, params);
    let basis = a.as_ref().submatrix(1, 0, n - 1, n - 1);
    hh::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
        basis,
        factor.as_ref(),
        Conj::No,
        qb.as_mut().submatrix_mut(1, 0, n - 1, m),
        par,
        stack,
    );
    hh::apply_block_householder_sequence_on_the_right_in_place_with_conj(
        basis,
        factor.as_ref(),
        Conj::No,
        cq.as_mut().submatrix_mut(0, 1, p, n - 1),
        par,
        stack,
    );
    (a, qb, cq)
}

/// `G(jω)` at one frequency with the factors that give its directional derivatives
/// `uᴴ (dG/dω) v` for one more solve ([`FrequencyEvaluator::eval_factored`]).
#[derive(Debug, Clone)]
pub(crate) struct FactoredResponse {
    /// `G(jω)` (`p × m`).
    pub g: Mat<c64>,
    lu: HessenbergLu,
    /// `p ≤ m`: `Y = CQ (jωI − H)⁻¹`, row `i` at `[i n .. (i + 1) n]`;
    /// `p > m`: `X = (jωI − H)⁻¹ QᵀB`, row-major `n × m`.
    side: Vec<c64>,
    left: bool,
}

impl FrequencyEvaluator {
    /// `G(jω)` by `min(p, m)` solves with the Hessenberg factors of `jωI − H`, kept for
    /// [`Self::derivative_along`]. [`LtiError::Singular`] if `jω` is (numerically) a pole.
    pub(crate) fn eval_factored(&self, omega: f64) -> Result<FactoredResponse, LtiError> {
        let (n, m, p) = (self.n, self.m, self.p);
        let mut g = Mat::<c64>::from_fn(p, m, |i, j| c64::new(self.d[(i, j)], 0.0));
        if n == 0 {
            return Err(LtiError::InvalidArgument(
                "eval_factored of a static gain".into(),
            ));
        }
        let lu = self.factor(omega)?;
        let left = p <= m;
        let side = if left {
            // Yᵀ = (jωI − H)⁻ᵀ (CQ)ᵀ; G = D + Y QᵀB.
            let mut y: Vec<c64> = self.cq.iter().map(|&x| c64::new(x, 0.0)).collect();
            lu.solve_transpose_in_place(&mut y, p);
            for i in 0..p {
                let yi = &y[i * n..(i + 1) * n];
                for (k, &yik) in yi.iter().enumerate() {
                    let qb = &self.qb[k * m..(k + 1) * m];
                    for (c, &b) in qb.iter().enumerate() {
                        g[(i, c)] += yik * b;
                    }
                }
            }
            y
        } else {
            let mut x = self.qb_rhs();
            lu.solve_in_place(&mut x, m);
            g += self.apply_cq(&x, m);
            x
        };
        Ok(FactoredResponse { g, lu, side, left })
    }

    /// `uᴴ (dG/dω) v` at the frequency of `f`, with `dG/dω = −j C (jωI − A)⁻² B`: one more
    /// solve with a single right-hand side.
    pub(crate) fn derivative_along(&self, f: &FactoredResponse, u: &[c64], v: &[c64]) -> c64 {
        let (n, m, p) = (self.n, self.m, self.p);
        debug_assert!(u.len() == p && v.len() == m);
        // uᴴ dG v = −j w (jωI − H)⁻¹ r = −j zᵀ r with z = (jωI − H)⁻ᵀ wᵀ, where
        // p ≤ m: w = uᴴ Y, r = QᵀB v;   p > m: w = uᴴ CQ, r = X v.
        let mut z = vec![c64::new(0.0, 0.0); n];
        for (i, &ui) in u.iter().enumerate() {
            let uc = ui.conj();
            if f.left {
                for (zk, &y) in z.iter_mut().zip(&f.side[i * n..(i + 1) * n]) {
                    *zk += uc * y;
                }
            } else {
                for (zk, &c) in z.iter_mut().zip(&self.cq[i * n..(i + 1) * n]) {
                    *zk += uc * c;
                }
            }
        }
        f.lu.solve_transpose_in_place(&mut z, 1);
        let mut acc = c64::new(0.0, 0.0);
        for (k, &zk) in z.iter().enumerate() {
            let rk: c64 = if f.left {
                let qb = &self.qb[k * m..(k + 1) * m];
                qb.iter().zip(v).map(|(&b, &vc)| vc * b).sum()
            } else {
                let x = &f.side[k * m..(k + 1) * m];
                x.iter().zip(v).map(|(&x, &vc)| x * vc).sum()
            };
            acc += zk * rk;
        }
        acc * c64::new(0.0, -1.0)
    }

    /// Reduces `A` to Hessenberg form once and precomputes `QᵀB`, `CQ`.
    pub fn new(sys: &StateSpace) -> Result<Self, LtiError> {
        let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
        let (hm, qbm, cqm) = hessenberg_with(sys);
        let mut h = vec![0.0; n * n];
        let mut hnorm = 0.0_f64;
        for i in 0..n {
            let mut rs = 0.0;
            for j in i.saturating_sub(1)..n {
                h[i * n + j] = hm[(i, j)];
                rs += hm[(i, j)].abs();
            }
            hnorm = hnorm.max(rs);
        }
        let qb: Vec<f64> = (0..n * m)
            .map(|k| qbm[(k / m.max(1), k % m.max(1))])
            .collect();
        let cq: Vec<f64> = (0..p * n)
            .map(|k| cqm[(k / n.max(1), k % n.max(1))])
            .collect();
        if h.iter().chain(&qb).chain(&cq).any(|v| !v.is_finite()) {
            return Err(LtiError::NonFinite {
                context: "Hessenberg reduction of A".into(),
            });
        }
        Ok(Self {
            n,
            m,
            p,
            h,
            qb,
            cq,
            d: sys.d().to_owned(),
            hnorm,
        })
    }

    /// The evaluator of the sub-system from the selected inputs to the selected outputs
    /// (the same `A`: only `QᵀB`, `CQ` and `D` are cut, no new reduction).
    pub(crate) fn channels(&self, inputs: &[usize], outputs: &[usize]) -> Result<Self, LtiError> {
        if inputs.iter().any(|&j| j >= self.m) || outputs.iter().any(|&i| i >= self.p) {
            return Err(LtiError::InvalidArgument(format!(
                "channel selection out of range ({} inputs, {} outputs)",
                self.m, self.p
            )));
        }
        let (n, m, p) = (self.n, inputs.len(), outputs.len());
        let mut qb = vec![0.0; n * m];
        for i in 0..n {
            for (c, &j) in inputs.iter().enumerate() {
                qb[i * m + c] = self.qb[i * self.m + j];
            }
        }
        let mut cq = vec![0.0; p * n];
        for (r, &i) in outputs.iter().enumerate() {
            cq[r * n..(r + 1) * n].copy_from_slice(&self.cq[i * n..(i + 1) * n]);
        }
        Ok(Self {
            n,
            m,
            p,
            h: self.h.clone(),
            qb,
            cq,
            d: Mat::from_fn(p, m, |r, c| self.d[(outputs[r], inputs[c])]),
            hnorm: self.hnorm,
        })
    }

    /// Number of states.
    pub fn nstates(&self) -> usize {
        self.n
    }

    /// The feedthrough `D`.
    pub fn d(&self) -> MatRef<'_, f64> {
        self.d.as_ref()
    }

    /// Factorises `jωI − H`; [`LtiError::Singular`] if `jω` is (numerically) a pole.
    pub(crate) fn factor(&self, omega: f64) -> Result<HessenbergLu, LtiError> {
        HessenbergLu::new(&self.h, self.n, self.hnorm, omega)
    }

    /// `QᵀB` as a complex row-major right-hand side (`n × m`).
    pub(crate) fn qb_rhs(&self) -> Vec<c64> {
        self.qb.iter().map(|&x| c64::new(x, 0.0)).collect()
    }

    /// `CQ X` for a row-major `n × r` matrix `X`, as a `p × r` matrix.
    pub(crate) fn apply_cq(&self, x: &[c64], r: usize) -> Mat<c64> {
        let (n, p) = (self.n, self.p);
        let mut g = Mat::<c64>::zeros(p, r);
        for i in 0..p {
            for k in 0..n {
                let cik = self.cq[i * n + k];
                if cik != 0.0 {
                    for c in 0..r {
                        g[(i, c)] += x[k * r + c] * cik;
                    }
                }
            }
        }
        g
    }

    /// `G(jω)` (`p × m`), ω in rad/s.
    pub fn eval(&self, omega: f64) -> Result<Mat<c64>, LtiError> {
        if self.n == 0 {
            let (p, m) = (self.p, self.m);
            return Ok(Mat::<c64>::from_fn(p, m, |i, j| {
                c64::new(self.d[(i, j)], 0.0)
            }));
        }
        self.eval_streaming(omega)
    }

    /// `G(jω)` without storing the LU factors (the fast path of [`Self::eval`]).
    ///
    /// The row operations `E` of the Hessenberg LU (`E M = U`, `M = jωI − H`) are applied
    /// one step at a time; only one working row is kept, because at step `k` the pivot row
    /// is either the working row or row `k + 1` of `M`, read straight from `H`. Then
    /// `G − D = (CQ U⁻¹)(E QᵀB)`: the row vectors `W = CQ U⁻¹` are obtained by forward
    /// substitution as each row of `U` appears (`w_k = (cq_k − Σ_{i<k} w_i U_ik) / U_kk`,
    /// with the running sums updated from the new row), and `Z = E QᵀB` by applying the
    /// same row operations to `QᵀB`. Work `(1 + p) n² / 2` complex operations on O(pn)
    /// memory that stays in cache, split real/imaginary for vectorisation.
    fn eval_streaming(&self, omega: f64) -> Result<Mat<c64>, LtiError> {
        let (n, m, p) = (self.n, self.m, self.p);
        if !omega.is_finite() {
            return Err(LtiError::InvalidArgument(format!(
                "frequency response at non-finite ω = {omega}"
            )));
        }
        let tiny =
            4.0 * f64::EPSILON * (n as f64) * (self.hnorm + omega.abs()).max(f64::MIN_POSITIVE);
        let h = &self.h;
        // Working row (columns k..n used), running sums S (p × n), W (p × n), Z (n × m).
        let mut cur_re: Vec<f64> = h[..n].iter().map(|x| -x).collect();
        let mut cur_im = vec![0.0; n];
        cur_im[0] = omega;
        let mut s_re = vec![0.0; p * n];
        let mut s_im = vec![0.0; p * n];
        let mut w = vec![c64::new(0.0, 0.0); p * n];
        let mut z = vec![c64::new(0.0, 0.0); n * m];
        let mut zcur: Vec<c64> = self.qb[..m].iter().map(|&x| c64::new(x, 0.0)).collect();
        let singular = || LtiError::Singular {
            context: "resolvent (jωI − A)".into(),
            detail: format!("ω = {omega} rad/s is (numerically) a pole on the imaginary axis"),
        };
        for k in 0..n {
            let a = c64::new(cur_re[k], cur_im[k]);
            let last = k + 1 == n;
            // Subdiagonal entry M[k+1, k] = −H[k+1, k] (real).
            let b = if last { 0.0 } else { -h[(k + 1) * n + k] };
            let swap = !last && b.abs() > a.norm();
            let ukk = if swap { c64::new(b, 0.0) } else { a };
            if ukk.norm().is_nan() || ukk.norm() <= tiny {
                return Err(singular());
            }
            let inv = c64::new(1.0, 0.0) / ukk;
            for o in 0..p {
                let sk = c64::new(s_re[o * n + k], s_im[o * n + k]);
                w[o * n + k] = (c64::new(self.cq[o * n + k], 0.0) - sk) * inv;
            }
            if last {
                z[k * m..(k + 1) * m].copy_from_slice(&zcur);
                break;
            }
            let hrow = &h[(k + 1) * n..(k + 2) * n];
            let znxt = &self.qb[(k + 1) * m..(k + 2) * m];
            let (j0, dj) = (k + 1, k + 1); // first column updated; diagonal of row k+1
            if swap {
                // U row k = row k+1 of M (real except jω on its diagonal).
                let l = a / b;
                for (zi, &zn) in z[k * m..(k + 1) * m].iter_mut().zip(znxt) {
                    *zi = c64::new(zn, 0.0);
                }
                for (zc, &zn) in zcur.iter_mut().zip(znxt) {
                    *zc -= l * zn;
                }
                for o in 0..p {
                    let wo = w[o * n + k];
                    let (sr, si) = (
                        &mut s_re[o * n + j0..(o + 1) * n],
                        &mut s_im[o * n + j0..(o + 1) * n],
                    );
                    for ((r, i), &hv) in sr.iter_mut().zip(si.iter_mut()).zip(&hrow[j0..]) {
                        *r -= wo.re * hv;
                        *i -= wo.im * hv;
                    }
                    // the jω on the diagonal of row k+1
                    s_re[o * n + dj] -= wo.im * omega;
                    s_im[o * n + dj] += wo.re * omega;
                }
                // cur ← cur − l · nxt, nxt = −hrow + jω e_{k+1}.
                for ((cr, ci), &hv) in cur_re[j0..]
                    .iter_mut()
                    .zip(cur_im[j0..].iter_mut())
                    .zip(&hrow[j0..])
                {
                    *cr += l.re * hv;
                    *ci += l.im * hv;
                }
                cur_re[dj] += l.im * omega;
                cur_im[dj] -= l.re * omega;
            } else {
                // U row k = the working row; then cur ← nxt − l · cur.
                let l = c64::new(b, 0.0) * inv;
                z[k * m..(k + 1) * m].copy_from_slice(&zcur);
                for (zc, &zn) in zcur.iter_mut().zip(znxt) {
                    *zc = c64::new(zn, 0.0) - l * *zc;
                }
                for o in 0..p {
                    let wo = w[o * n + k];
                    let (sr, si) = (
                        &mut s_re[o * n + j0..(o + 1) * n],
                        &mut s_im[o * n + j0..(o + 1) * n],
                    );
                    for (((r, i), &ur), &ui) in sr
                        .iter_mut()
                        .zip(si.iter_mut())
                        .zip(&cur_re[j0..])
                        .zip(&cur_im[j0..])
                    {
                        *r += wo.re * ur - wo.im * ui;
                        *i += wo.re * ui + wo.im * ur;
                    }
                }
                for ((cr, ci), &hv) in cur_re[j0..]
                    .iter_mut()
                    .zip(cur_im[j0..].iter_mut())
                    .zip(&hrow[j0..])
                {
                    let (ur, ui) = (*cr, *ci);
                    *cr = -hv - (l.re * ur - l.im * ui);
                    *ci = -(l.re * ui + l.im * ur);
                }
                cur_im[dj] += omega;
            }
        }
        // G = D + W Z.
        let mut g = Mat::<c64>::from_fn(p, m, |i, j| c64::new(self.d[(i, j)], 0.0));
        for o in 0..p {
            for k in 0..n {
                let wk = w[o * n + k];
                for c in 0..m {
                    g[(o, c)] += wk * z[k * m + c];
                }
            }
        }
        Ok(g)
    }

    /// `G(jω)` and its derivative `dG/dω = −j C (jωI − A)⁻² B`.
    pub fn eval_with_derivative(&self, omega: f64) -> Result<(Mat<c64>, Mat<c64>), LtiError> {
        let (p, m) = (self.p, self.m);
        let mut g = Mat::<c64>::from_fn(p, m, |i, j| c64::new(self.d[(i, j)], 0.0));
        if self.n == 0 {
            return Ok((g, Mat::zeros(p, m)));
        }
        let lu = self.factor(omega)?;
        let mut x = self.qb_rhs();
        lu.solve_in_place(&mut x, m);
        g += self.apply_cq(&x, m);
        lu.solve_in_place(&mut x, m);
        let minus_j = c64::new(0.0, -1.0);
        let cy = self.apply_cq(&x, m);
        let dg = Mat::<c64>::from_fn(p, m, |i, j| cy[(i, j)] * minus_j);
        Ok((g, dg))
    }
}

/// `G(jω)` at every frequency of `omegas` (rad/s), in parallel over frequencies.
pub fn freqresp(sys: &StateSpace, omegas: &[f64]) -> Result<Vec<Mat<c64>>, LtiError> {
    let ev = FrequencyEvaluator::new(sys)?;
    omegas.par_iter().map(|&w| ev.eval(w)).collect()
}

/// The singular values of `G(jω)`, in descending order, at every frequency of `omegas`.
pub fn sigma(sys: &StateSpace, omegas: &[f64]) -> Result<Vec<Vec<f64>>, LtiError> {
    let ev = FrequencyEvaluator::new(sys)?;
    omegas
        .par_iter()
        .map(|&w| singular_values_desc(ev.eval(w)?.as_ref()))
        .collect()
}

/// The singular values of a complex matrix, descending.
pub(crate) fn singular_values_desc(g: MatRef<'_, c64>) -> Result<Vec<f64>, LtiError> {
    if g.nrows() == 0 || g.ncols() == 0 {
        return Ok(Vec::new());
    }
    let mut s = g.singular_values().map_err(|e| LtiError::Decomposition {
        algorithm: "singular values of G(jω)".into(),
        detail: format!("{e:?}"),
    })?;
    s.sort_by(|a, b| b.total_cmp(a));
    Ok(s)
}

/// `n` points logarithmically spaced from `10^start_exp` to `10^stop_exp` (inclusive).
pub fn logspace(start_exp: f64, stop_exp: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![10f64.powf(start_exp)],
        _ => (0..n)
            .map(|k| {
                let t = k as f64 / (n - 1) as f64;
                10f64.powf(start_exp + t * (stop_exp - start_exp))
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_system(n: usize, m: usize, p: usize) -> StateSpace {
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut a = Mat::from_fn(n, n, |_, _| rnd());
        for i in 0..n {
            a[(i, i)] -= 0.3 * (n as f64).sqrt();
        }
        let b = Mat::from_fn(n, m, |_, _| rnd());
        let c = Mat::from_fn(p, n, |_, _| rnd());
        let d = Mat::from_fn(p, m, |_, _| rnd());
        StateSpace::new(a, b, c, d).unwrap()
    }

    #[test]
    fn matches_dense_eval() {
        for (n, m, p) in [(1, 1, 1), (7, 2, 3), (40, 3, 2)] {
            let sys = test_system(n, m, p);
            let omegas = logspace(-2.0, 2.0, 37);
            let gs = freqresp(&sys, &omegas).unwrap();
            for (w, g) in omegas.iter().zip(&gs) {
                let r = sys.eval(c64::new(0.0, *w)).unwrap();
                let diff = (g - &r).norm_l2();
                assert!(diff <= 1e-10 * r.norm_l2(), "n = {n}, ω = {w}: {diff}");
            }
        }
    }

    /// The faer Hessenberg reduction with its reflectors applied to `B` and `C` (no `Q`
    /// formed) against the dense `C (jωI − A)⁻¹ B + D`, at every small order (the `n < 3`
    /// shortcut included) and on sparse, structured `A` (triangular blocks, zero columns
    /// below the subdiagonal, where a reflector is the identity).
    #[test]
    fn evaluator_matches_dense_at_every_small_order_and_on_sparse_matrices() {
        for n in 1..40 {
            for (m, p) in [(1, 1), (3, 2), (2, 5)] {
                let s0 = test_system(n, m, p);
                let keep = |i: usize, j: usize| {
                    i == j || (n % 2 == 0 && i < j) || (n % 3 == 0 && i == j + 2)
                };
                let a = Mat::from_fn(n, n, |i, j| if keep(i, j) { s0.a()[(i, j)] } else { 0.0 });
                for sys in [
                    s0.clone(),
                    StateSpace::new(a, s0.b().to_owned(), s0.c().to_owned(), s0.d().to_owned())
                        .unwrap(),
                ] {
                    let ev = FrequencyEvaluator::new(&sys).unwrap();
                    for w in [0.0, 0.3, 7.0] {
                        let g = ev.eval(w).unwrap();
                        let r = sys.eval(c64::new(0.0, w)).unwrap();
                        let diff = (&g - &r).norm_l2();
                        assert!(diff <= 1e-10 * r.norm_l2(), "n = {n}, ω = {w}: {diff}");
                    }
                }
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let sys = test_system(12, 2, 2);
        let ev = FrequencyEvaluator::new(&sys).unwrap();
        let (w, h) = (0.8, 1e-6);
        let (_, dg) = ev.eval_with_derivative(w).unwrap();
        let (gp, gm) = (ev.eval(w + h).unwrap(), ev.eval(w - h).unwrap());
        let fd = Mat::<c64>::from_fn(2, 2, |i, j| {
            (gp[(i, j)] - gm[(i, j)]) * c64::new(0.5 / h, 0.0)
        });
        assert!((&dg - &fd).norm_l2() <= 1e-6 * dg.norm_l2());
    }

    /// The factored response and its directional derivatives against `eval` and the full
    /// `dG/dω` of `eval_with_derivative`, on both sides (`p < m`, `p = m`, `p > m`).
    #[test]
    fn directional_derivative_matches_the_full_derivative() {
        for (n, m, p) in [(12, 5, 2), (9, 3, 3), (14, 2, 4), (1, 1, 1)] {
            let sys = test_system(n, m, p);
            let ev = FrequencyEvaluator::new(&sys).unwrap();
            for w in [0.0, 0.37, 3.1] {
                let f = ev.eval_factored(w).unwrap();
                let g = ev.eval(w).unwrap();
                assert!((&f.g - &g).norm_l2() <= 1e-12 * g.norm_l2(), "G, n = {n}");
                let (_, dg) = ev.eval_with_derivative(w).unwrap();
                let u: Vec<c64> = (0..p)
                    .map(|i| c64::new(0.3 + i as f64, -0.2 * i as f64))
                    .collect();
                let v: Vec<c64> = (0..m)
                    .map(|j| c64::new(1.0 - 0.1 * j as f64, 0.5))
                    .collect();
                let mut want = c64::new(0.0, 0.0);
                for i in 0..p {
                    for j in 0..m {
                        want += u[i].conj() * dg[(i, j)] * v[j];
                    }
                }
                let got = ev.derivative_along(&f, &u, &v);
                assert!(
                    (got - want).norm() <= 1e-11 * (1.0 + want.norm()),
                    "n = {n}, m = {m}, p = {p}, ω = {w}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn channel_cut_matches_the_dense_sub_system() {
        let sys = test_system(15, 4, 3);
        let (ins, outs) = ([3, 1], [2, 0]);
        let sub = StateSpace::new(
            sys.a().to_owned(),
            Mat::from_fn(15, 2, |i, j| sys.b()[(i, ins[j])]),
            Mat::from_fn(2, 15, |i, j| sys.c()[(outs[i], j)]),
            Mat::from_fn(2, 2, |i, j| sys.d()[(outs[i], ins[j])]),
        )
        .unwrap();
        let ev = FrequencyEvaluator::new(&sys)
            .unwrap()
            .channels(&ins, &outs)
            .unwrap();
        for w in [0.0, 0.3, 2.0, 40.0] {
            let (g, r) = (ev.eval(w).unwrap(), sub.eval(c64::new(0.0, w)).unwrap());
            let diff = (&g - &r).norm_l2();
            assert!(diff <= 1e-12 * r.norm_l2(), "ω = {w}: {diff}");
        }
        assert!(ev.d()[(0, 1)] == sys.d()[(2, 1)]);
        let bad = FrequencyEvaluator::new(&sys).unwrap().channels(&[4], &[0]);
        assert!(matches!(bad, Err(LtiError::InvalidArgument(_))));
    }

    #[test]
    fn pole_on_axis_is_singular() {
        // ẍ = −x: poles ±j.
        let sys = StateSpace::from_rows(
            &[vec![0.0, 1.0], vec![-1.0, 0.0]],
            &[vec![0.0], vec![1.0]],
            &[vec![1.0, 0.0]],
            &[vec![0.0]],
        )
        .unwrap();
        let r = freqresp(&sys, &[0.5, 1.0]);
        assert!(matches!(r, Err(LtiError::Singular { .. })));
        assert!(FrequencyEvaluator::new(&sys).unwrap().eval(0.5).is_ok());
    }

    #[test]
    fn static_gain_and_sigma() {
        let d = Mat::from_fn(2, 2, |i, j| if i == j { [3.0, 0.5][i] } else { 0.0 });
        let sys = StateSpace::static_gain(d).unwrap();
        let s = sigma(&sys, &[1.0, 10.0]).unwrap();
        for v in s {
            assert!((v[0] - 3.0).abs() < 1e-15 && (v[1] - 0.5).abs() < 1e-15);
        }
        let w = logspace(-1.0, 1.0, 3);
        assert!(
            (w[0] - 0.1).abs() < 1e-16 && (w[1] - 1.0).abs() < 1e-15 && (w[2] - 10.0).abs() < 1e-13
        );
    }
}
