//! D,G scalings of repeated real scalars (Fan–Tits–Doyle): their parametrisation, the
//! per-frequency bound objectives with their gradients, the multipliers a certificate
//! checks, and the plan of which scalings to optimise; the optimisers are in
//! [`super::bounds`].
//!
//! Structure: `Δ = diag(δ_b I_{r_b})` over the blocks `b` of [`RealBlocks`]; the scalings are
//! `D = diag(D_b)`, `D_b = L_b L_bᴴ` (`L_b` lower triangular with a positive diagonal
//! `exp(θ)`), and `G = diag(G_b)`, `G_b = L_b Ĝ_b L_bᴴ` with `Ĝ_b = Ĝ_bᴴ` (the congruence
//! makes `Ĝ` scale-free: the channels of a model can differ in scale by many decades, and `G`
//! must follow `D`); both commute with Δ. The parameter vector `θ` holds, per block, the `r²`
//! real parameters of `L_b` (log-diagonal, then the real and imaginary parts of the strictly
//! lower entries, row by row) followed by the `r²` of `Ĝ_b` (diagonal, then the strictly
//! lower entries).
//!
//! Bounds at one frequency (`N = M₁₁(jω)`, `M = M(jω)`):
//! - **Robust stability** ([`super::bounds::rs_mu_upper`]): `μ_Δ(N) ≤ β` when
//!   `Nᴴ D N + j(Nᴴ G − G N) − β² D ≤ 0`; for fixed `(D, G)` the least such `β²` is the
//!   largest eigenvalue of `L⁻¹ A L⁻ᴴ`, `A = Nᴴ D N + j(Nᴴ G − G N)`.
//! - **Worst-case gain** (skewed μ, [`super::bounds::wc_gain_upper`]): with the Δ box at size 1 and a full
//!   complex performance block, `sup_δ σ_max(F_u(M, Δ)) < γ` when
//!   `Φ₀ − γ² diag(0, I) < 0`, `Φ₀ = Mᴴ diag(D, I) M + j(terms in G) − diag(D, 0)`
//!   (the multiplier of the module [`super`] plus `|e|² − γ²|d|²`). Partitioning `Φ₀` along
//!   `(w, d)` as `[[P, Q], [Qᴴ, S]]`, the least `γ²` is `λ_max(S − Qᴴ P⁻¹ Q)` subject to
//!   `P < 0` (`P + η D < 0` with a small margin η in the optimiser, see [`super::bounds::wc_gain_upper`]).
//!
//! Both objectives are maximum eigenvalues of matrices affine in `(D, G)`, so their
//! derivative is a quadratic form `xᴴ dΦ x` in the top eigenvector: `Re tr(W_D dD) +
//! Re tr(W_G dG)` with `W_D = z zᴴ − c w wᴴ`, `W_G = j(w zᴴ − z wᴴ)` (`w` the Δ-output part
//! of `x`, `z` the Δ-input part of `M x`), chained through `D = L Lᴴ`, `G = L Ĝ Lᴴ`. They
//! are minimised ([`super::bounds`]) by BFGS (limited-memory beyond 1000 parameters) with a weak-Wolfe line
//! search, which copes with the non-smoothness of `λ_max` (Lewis–Overton); any `(D, G)`
//! gives a valid bound, so optimality affects only tightness. Diagonal scalings (one block
//! per channel, [`ScalingStructure`]) are a cheaper, more conservative choice for long
//! repeated blocks.

use nalgebra::Complex;

use super::RobustError;
use super::bounds::FrequencyBound;
use super::kyp::Multiplier;
use super::small::{CMat, CVec, J, cholesky, cholesky_solve, mul, top_eigen};
use crate::LtiError;

/// Which D,G scalings the upper bounds are optimised over.
///
/// Any `(D, G)` commuting with Δ gives a valid bound; the structure only trades tightness
/// against cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ScalingStructure {
    /// Full Hermitian blocks `D_b`, `G_b` on each repeated scalar (`Σ 2 r_b²` parameters):
    /// the tightest bound.
    Full,
    /// Diagonal `D` and `G` (`2q` parameters): each channel its own scaling. Valid, as a
    /// diagonal matrix commutes with `δ_b I`, and cheap for long repeated blocks, but more
    /// conservative than [`ScalingStructure::Full`].
    Diagonal,
    /// Full scalings when they have at most [`FULL_SCALING_LIMIT`] parameters; beyond, a
    /// diagonal pass first at each frequency, and the full scalings (started from it) only
    /// where the diagonal bound is not good enough (the default).
    #[default]
    Auto,
}

/// Largest number of full-scaling parameters [`ScalingStructure::Auto`] optimises directly
/// (about a 20-fold repeated block): beyond it one full optimisation costs seconds (the
/// BFGS matrix has `n²` entries), and a certificate needs hundreds of them.
pub const FULL_SCALING_LIMIT: usize = 800;

/// The scalings a bound problem optimises, per [`ScalingStructure`]: the full blocks, and
/// for a large [`ScalingStructure::Auto`] problem the diagonal blocks of a first pass. A
/// parameter vector's layout is told by its length (`2q` diagonal, `Σ 2 r_b²` full; equal
/// only when every block is scalar, where both are the same).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ScalingPlan {
    full: RealBlocks,
    diagonal: Option<RealBlocks>,
}

impl ScalingPlan {
    pub(crate) fn new(blocks: RealBlocks, structure: ScalingStructure) -> Self {
        let diagonal = RealBlocks {
            blocks: (0..blocks.q).map(|j| (j, 1)).collect(),
            q: blocks.q,
        };
        match structure {
            ScalingStructure::Full => Self {
                full: blocks,
                diagonal: None,
            },
            ScalingStructure::Diagonal => Self {
                full: diagonal,
                diagonal: None,
            },
            ScalingStructure::Auto if blocks.nparams() <= FULL_SCALING_LIMIT => Self {
                full: blocks,
                diagonal: None,
            },
            ScalingStructure::Auto => Self {
                full: blocks,
                diagonal: Some(diagonal),
            },
        }
    }

    /// The blocks of a parameter vector's layout.
    pub(crate) fn blocks_of(&self, theta: &[f64]) -> &RealBlocks {
        match &self.diagonal {
            Some(d) if theta.len() == d.nparams() => d,
            _ => &self.full,
        }
    }

    /// The bound `bound(blocks, warm, target)` of the plan: with a diagonal pass, the full
    /// scalings run (from the diagonal result, or from a warm start of the full layout) only
    /// when that pass is infinite or above `target` (or when `target` is 0: minimise fully),
    /// and the better bound is kept. `abandon` (`∞`: never) is a value beyond which a bound
    /// is of no use to the caller: a diagonal pass above it (or infinite) is returned as it
    /// stands, without the full pass; a full-layout warm start then waits for the diagonal
    /// pass, which starts cold.
    pub(crate) fn bound<F>(
        &self,
        warm: Option<&[f64]>,
        target: f64,
        abandon: f64,
        bound: F,
    ) -> Result<Option<FrequencyBound>, RobustError>
    where
        F: Fn(&RealBlocks, Option<&[f64]>, f64) -> Result<Option<FrequencyBound>, RobustError>,
    {
        let Some(diag) = &self.diagonal else {
            return bound(&self.full, warm, target);
        };
        let full_warm = warm.filter(|w| w.len() == self.full.nparams());
        if full_warm.is_some() && abandon.is_infinite() {
            return bound(&self.full, full_warm, target);
        }
        let first = bound(diag, warm.filter(|w| w.len() == diag.nparams()), target)?;
        if let Some(b) = &first
            && ((target > 0.0 && b.value <= target) || b.value > abandon)
        {
            return Ok(first);
        }
        if first.is_none() && abandon.is_finite() {
            return Ok(None);
        }
        let start = match full_warm {
            Some(w) => Some(w.to_vec()),
            None => first.as_ref().map(|b| self.full.embed_diagonal(&b.theta)),
        };
        let second = bound(&self.full, start.as_deref(), target)?;
        Ok(match (first, second) {
            (Some(a), Some(b)) => Some(if b.value <= a.value { b } else { a }),
            (a, b) => b.or(a),
        })
    }
}

/// Half the range of the balanced start's `|ln d|` (the optimiser's range is 30).
const LOG_LIMIT_START: f64 = 14.0;

/// The repeated real scalar blocks of Δ: `(offset, size)` of each parameter's channels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RealBlocks {
    blocks: Vec<(usize, usize)>,
    q: usize,
}

impl RealBlocks {
    /// The blocks of a Δ whose channel `j` carries parameter `channels[j]` (contiguous).
    pub fn from_channels(channels: &[usize]) -> Self {
        let mut blocks: Vec<(usize, usize)> = Vec::new();
        for (j, &c) in channels.iter().enumerate() {
            match blocks.last_mut() {
                Some((o, r)) if channels[*o] == c => *r += 1,
                _ => blocks.push((j, 1)),
            }
        }
        Self {
            blocks,
            q: channels.len(),
        }
    }

    /// The parameter vector of these blocks with the same `D` and `G` as the diagonal
    /// scalings `diag` (layout of one block per channel): diagonal `L` and `Ĝ`.
    pub(crate) fn embed_diagonal(&self, diag: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.nparams()];
        let mut idx = 0;
        for &(o, r) in &self.blocks {
            for k in 0..r {
                out[idx + k] = diag[2 * (o + k)];
                out[idx + r * r + k] = diag[2 * (o + k) + 1];
            }
            idx += 2 * r * r;
        }
        out
    }

    /// A start for the optimiser: the diagonal `L = diag(d)` (Ĝ = 0) that balances the
    /// moduli of `N` (Osborne's iteration on `|N|` with the diagonal left out, as LAPACK's
    /// `gebal` does for a matrix, to make the off-diagonal row and column norms of
    /// `diag(d) |N| diag(d)⁻¹` equal; a channel coupled one way only is brought to the
    /// typical norm of the others), `θ = ln d` normalised to `θ₀ = 0`. `D = I` is a poor
    /// start when the channels differ in scale by decades (an LFR with a `1e10` entry next to
    /// `0.1`): the bound `σ_max(diag(d) N diag(d)⁻¹)` there is set by the scale, not by μ.
    pub(crate) fn balanced_start(&self, n: &CMat) -> Vec<f64> {
        let q = self.q;
        let a: Vec<Vec<f64>> = (0..q)
            .map(|i| {
                (0..q)
                    .map(|j| if i == j { 0.0 } else { n[(i, j)].norm() })
                    .collect()
            })
            .collect();
        let mut d = vec![1.0_f64; q];
        let norms = |d: &[f64], i: usize| {
            let row: f64 = (0..q).map(|j| a[i][j] / d[j]).sum::<f64>() * d[i];
            let col: f64 = (0..q).map(|j| a[j][i] * d[j]).sum::<f64>() / d[i];
            (row, col)
        };
        for _ in 0..100 {
            // The balanced norm of the channels coupled both ways: the scale to which a
            // channel coupled one way only (a zero row or column) is brought.
            let coupled: Vec<f64> = (0..q)
                .map(|i| norms(&d, i))
                .filter(|&(r, c)| r > 0.0 && c > 0.0 && r.is_finite() && c.is_finite())
                .map(|(r, c)| (r * c).sqrt())
                .collect();
            let typical = if coupled.is_empty() {
                1.0
            } else {
                coupled.iter().sum::<f64>() / coupled.len() as f64
            };
            let mut changed = false;
            for i in 0..q {
                let (row, col) = norms(&d, i);
                if !row.is_finite() || !col.is_finite() || (row == 0.0 && col == 0.0) {
                    continue;
                }
                // Scaling d_i by f multiplies the row by f and divides the column by f.
                let f = if row == 0.0 {
                    col / typical
                } else if col == 0.0 {
                    typical / row
                } else {
                    (col / row).sqrt()
                };
                let limit = LOG_LIMIT_START.exp();
                let next = (d[i] * f).clamp(1.0 / limit, limit);
                if (next / d[i] - 1.0).abs() > 1e-3 {
                    d[i] = next;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let t0 = d[0].ln();
        let mut out = vec![0.0; self.nparams()];
        let mut idx = 0;
        for &(o, r) in &self.blocks {
            for k in 0..r {
                out[idx + k] =
                    (d[o + k].ln() - t0).clamp(-2.0 * LOG_LIMIT_START, 2.0 * LOG_LIMIT_START);
            }
            idx += 2 * r * r;
        }
        out
    }

    /// Number of Δ channels `q`.
    pub fn q(&self) -> usize {
        self.q
    }

    /// `(offset, size)` of each block.
    pub fn blocks(&self) -> &[(usize, usize)] {
        &self.blocks
    }

    /// Length of θ: `Σ 2 r_b²`.
    pub fn nparams(&self) -> usize {
        self.blocks.iter().map(|&(_, r)| 2 * r * r).sum()
    }

    /// `(L, D = L Lᴴ, G = L Ĝ Lᴴ)` of a parameter vector.
    pub fn assemble(&self, theta: &[f64]) -> (CMat, CMat, CMat) {
        let q = self.q;
        let mut l = CMat::zeros(q, q);
        let mut g = CMat::zeros(q, q);
        let mut idx = 0;
        for &(o, r) in &self.blocks {
            for k in 0..r {
                l[(o + k, o + k)] = Complex::new(theta[idx].exp(), 0.0);
                idx += 1;
            }
            for k in 0..r {
                for m in 0..k {
                    l[(o + k, o + m)] = Complex::new(theta[idx], theta[idx + 1]);
                    idx += 2;
                }
            }
            for k in 0..r {
                g[(o + k, o + k)] = Complex::new(theta[idx], 0.0);
                idx += 1;
            }
            for k in 0..r {
                for m in 0..k {
                    let z = Complex::new(theta[idx], theta[idx + 1]);
                    g[(o + k, o + m)] = z;
                    g[(o + m, o + k)] = z.conj();
                    idx += 2;
                }
            }
        }
        // D = L Lᴴ and G = L Ĝ Lᴴ are block diagonal like L: block by block.
        let mut d = CMat::zeros(q, q);
        let mut gs = CMat::zeros(q, q);
        for &(o, r) in &self.blocks {
            let lb = l.view((o, o), (r, r));
            d.view_mut((o, o), (r, r)).copy_from(&(lb * lb.adjoint()));
            let gb = lb * g.view((o, o), (r, r)) * lb.adjoint();
            gs.view_mut((o, o), (r, r)).copy_from(&gb);
        }
        (l, d, gs)
    }

    /// `Lᴴ X` for the block-diagonal `L` of the scalings (`X` with `q` rows).
    fn lh_mul(&self, l: &CMat, x: &CMat) -> CMat {
        let mut out = x.clone();
        for &(o, r) in &self.blocks {
            if r == 1 {
                let f = l[(o, o)].re;
                out.row_mut(o).iter_mut().for_each(|z| *z *= f);
            } else {
                let rows = l.view((o, o), (r, r)).adjoint() * x.rows(o, r);
                out.rows_mut(o, r).copy_from(&rows);
            }
        }
        out
    }

    /// `X L⁻ᴴ` on the first `q` columns of `X` (the others unchanged).
    fn mul_lh_inv(&self, x: &CMat, l: &CMat) -> Option<CMat> {
        let mut out = x.clone();
        for &(o, r) in &self.blocks {
            if r == 1 {
                let f = 1.0 / l[(o, o)].re;
                out.column_mut(o).iter_mut().for_each(|z| *z *= f);
            } else {
                // X_b L_b⁻ᴴ = (L_b⁻¹ X_bᴴ)ᴴ.
                let lb = l.view((o, o), (r, r)).into_owned();
                let cols = lb.solve_lower_triangular(&x.columns(o, r).adjoint())?;
                out.columns_mut(o, r).copy_from(&cols.adjoint());
            }
        }
        Some(out)
    }

    /// `L⁻ᴴ v` for a vector of the `q` channels.
    fn lh_inv_vec(&self, l: &CMat, v: &CVec) -> Option<CVec> {
        let mut out = v.clone();
        for &(o, r) in &self.blocks {
            let lb = l.view((o, o), (r, r)).into_owned();
            let x = lb
                .adjoint()
                .solve_upper_triangular(&v.rows(o, r).into_owned())?;
            out.rows_mut(o, r).copy_from(&x);
        }
        Some(out)
    }

    /// `Ĝ X` for the block-diagonal `Ĝ` (`X` with `q` rows).
    fn gh_mul(&self, gh: &CMat, x: &CMat) -> CMat {
        let mut out = CMat::zeros(x.nrows(), x.ncols());
        for &(o, r) in &self.blocks {
            let rows = gh.view((o, o), (r, r)) * x.rows(o, r);
            out.rows_mut(o, r).copy_from(&rows);
        }
        out
    }

    /// `Ĝ` of a parameter vector (`G = L Ĝ Lᴴ`).
    fn g_hat(&self, theta: &[f64]) -> CMat {
        let q = self.q;
        let mut g = CMat::zeros(q, q);
        let mut idx = 0;
        for &(o, r) in &self.blocks {
            idx += r * r;
            for k in 0..r {
                g[(o + k, o + k)] = Complex::new(theta[idx], 0.0);
                idx += 1;
            }
            for k in 0..r {
                for m in 0..k {
                    let z = Complex::new(theta[idx], theta[idx + 1]);
                    g[(o + k, o + m)] = z;
                    g[(o + m, o + k)] = z.conj();
                    idx += 2;
                }
            }
        }
        g
    }

    /// Indices in θ of the log-diagonal entries of `L`.
    pub(crate) fn log_diagonal(&self) -> Vec<usize> {
        let mut out = Vec::new();
        let mut idx = 0;
        for &(_, r) in &self.blocks {
            out.extend(idx..idx + r);
            idx += 2 * r * r;
        }
        out
    }

    /// False where θ leaves the numerically meaningful range (log-diagonal of `L` within
    /// ±30, other entries within ±1e8).
    fn in_range(&self, theta: &[f64]) -> bool {
        let mut idx = 0;
        for &(_, r) in &self.blocks {
            if theta[idx..idx + r]
                .iter()
                .any(|t| t.abs().is_nan() || t.abs() > 30.0)
            {
                return false;
            }
            if theta[idx + r..idx + 2 * r * r]
                .iter()
                .any(|t| t.abs().is_nan() || t.abs() > 1e8)
            {
                return false;
            }
            idx += 2 * r * r;
        }
        true
    }

    /// The parameter vector of `c·(D, G)` given that of `(D, G)`.
    pub fn scaled(&self, theta: &[f64], c: f64) -> Vec<f64> {
        let mut out = theta.to_vec();
        let (lc, sc) = (0.5 * c.ln(), c.sqrt());
        let mut idx = 0;
        for &(_, r) in &self.blocks {
            for v in &mut out[idx..idx + r] {
                *v += lc;
            }
            for v in &mut out[idx + r..idx + r * r] {
                *v *= sc;
            }
            // Ĝ is unchanged: G = L Ĝ Lᴴ scales with L Lᴴ.
            idx += 2 * r * r;
        }
        out
    }

    /// `∂/∂θ` of `Re tr(W_D dD) + Re tr(W_G dG)` (Hermitian `W_D`, `W_G`, only their
    /// diagonal blocks matter). With `D = L Lᴴ`, `G = L Ĝ Lᴴ`: the `L` part is
    /// `2 Re tr(Y dL)`, `Y = Lᴴ W_D + Ĝ Lᴴ W_G`, the `Ĝ` part `Re tr(Lᴴ W_G L dĜ)`.
    fn chain(&self, theta: &[f64], l: &CMat, wd: &CMat, wg: &CMat) -> Vec<f64> {
        let gh = self.g_hat(theta);
        let mut grad = vec![0.0; self.nparams()];
        let mut idx = 0;
        for &(o, r) in &self.blocks {
            // Only the diagonal blocks of Lᴴ W_G and Lᴴ W_G L enter (L is block diagonal).
            let lb = l.view((o, o), (r, r));
            let ghb = gh.view((o, o), (r, r));
            let lhwg = lb.adjoint() * wg.view((o, o), (r, r));
            let wgb = &lhwg * lb;
            let y = lb.adjoint() * wd.view((o, o), (r, r)) + ghb * &lhwg;
            for k in 0..r {
                grad[idx] = 2.0 * y[(k, k)].re * lb[(k, k)].re;
                idx += 1;
            }
            for k in 0..r {
                for m in 0..k {
                    grad[idx] = 2.0 * y[(m, k)].re;
                    grad[idx + 1] = -2.0 * y[(m, k)].im;
                    idx += 2;
                }
            }
            for k in 0..r {
                grad[idx] = wgb[(k, k)].re;
                idx += 1;
            }
            for k in 0..r {
                for m in 0..k {
                    grad[idx] = 2.0 * wgb[(k, m)].re;
                    grad[idx + 1] = 2.0 * wgb[(k, m)].im;
                    idx += 2;
                }
            }
        }
        grad
    }

    /// Robust-stability objective `β²(θ)` and its gradient at `N = M₁₁(jω)`.
    pub(crate) fn rs_objective(
        &self,
        n: &CMat,
        theta: &[f64],
    ) -> Result<Option<(f64, Vec<f64>)>, RobustError> {
        if !self.in_range(theta) {
            return Ok(None);
        }
        // L⁻¹ (Nᴴ D N + j(Nᴴ G − G N)) L⁻ᴴ = N'ᴴ N' + j(N'ᴴ Ĝ − Ĝ N'), N' = Lᴴ N L⁻ᴴ:
        // block-diagonal products and one dense one.
        let (l, _, _) = self.assemble(theta);
        let gh = self.g_hat(theta);
        let np = self
            .mul_lh_inv(&self.lh_mul(&l, n), &l)
            .ok_or_else(|| singular("L of the D scaling"))?;
        let x = self.gh_mul(&gh, &np).adjoint(); // N'ᴴ Ĝ
        let h = mul(&np, true, &np, false) + (&x - x.adjoint()) * J;
        if !finite(&h) {
            return Ok(None);
        }
        let (lam, u) = top_eigen(&h)?;
        let v = self
            .lh_inv_vec(&l, &u)
            .ok_or_else(|| singular("Lᴴ of the D scaling"))?;
        let z = n * &v;
        let wd = &z * z.adjoint() - &v * v.adjoint() * Complex::new(lam, 0.0);
        let wg = (&v * z.adjoint() - &z * v.adjoint()) * J;
        Ok(Some((lam, self.chain(theta, &l, &wd, &wg))))
    }

    /// Worst-case-gain objective `γ²(θ)` and its gradient; `None` where `P ≮ 0`.
    ///
    /// Computed in the coordinates normalised by `T_i = diag(L⁻ᴴ, I)`: with
    /// `M' = diag(Lᴴ, I) M T_i`, `T_iᴴ Φ₀ T_i = M'ᴴ M' + K' + K'ᴴ − (1 − η) diag(I, 0)`,
    /// `K' = [M'₁ᴴ Ĝ j, 0]` (`M'₁` the first `q` rows), a congruence that keeps the
    /// definiteness of `P` and the Schur complement `S − Qᴴ P⁻¹ Q`.
    pub(crate) fn wc_objective(
        &self,
        m: &CMat,
        theta: &[f64],
    ) -> Result<Option<(f64, Vec<f64>)>, RobustError> {
        let q = self.q;
        let (pt, mt) = m.shape();
        let mi = mt - q;
        if !self.in_range(theta) {
            return Ok(None);
        }
        let (l, _, _) = self.assemble(theta);
        let gh = self.g_hat(theta);
        let mut mp = m.clone();
        let top = self.lh_mul(&l, &m.rows(0, q).into_owned());
        mp.rows_mut(0, q).copy_from(&top);
        let mp = self
            .mul_lh_inv(&mp, &l)
            .ok_or_else(|| singular("L of the D scaling"))?;
        let mut phi = mul(&mp, true, &mp, false);
        let k = self.gh_mul(&gh, &mp.rows(0, q).into_owned()).adjoint() * J; // M'₁ᴴ Ĝ j
        for i in 0..mt {
            for jc in 0..q {
                phi[(i, jc)] += k[(i, jc)];
                phi[(jc, i)] += k[(i, jc)].conj();
            }
        }
        for i in 0..q {
            phi[(i, i)] -= Complex::new(1.0 - WC_MARGIN, 0.0);
        }
        debug_assert_eq!(pt, mp.nrows());
        let p = phi.view((0, 0), (q, q)).into_owned();
        let qb = phi.view((0, q), (q, mi)).into_owned();
        let sb = phi.view((q, q), (mi, mi)).into_owned();
        let Some(chol) = cholesky(&-super::small::hermitian_part(&p)) else {
            return Ok(None);
        };
        let Some(y) = cholesky_solve(&chol, &qb) else {
            return Ok(None);
        };
        let y = -y; // P'⁻¹ Q'
        let t = &sb - qb.adjoint() * &y;
        if !finite(&t) {
            return Ok(None);
        }
        let (lam, v) = top_eigen(&t)?;
        // The top vector back in the original coordinates: x = T_i (−P'⁻¹ Q' v, v).
        let w = self
            .lh_inv_vec(&l, &(-(&y * &v)))
            .ok_or_else(|| singular("Lᴴ of the D scaling"))?;
        let mut x = CVec::zeros(q + mi);
        x.rows_mut(0, q).copy_from(&w);
        x.rows_mut(q, mi).copy_from(&v);
        let zf = m * &x;
        let z = zf.rows(0, q).into_owned();
        let wd = &z * z.adjoint() - &w * w.adjoint() * Complex::new(1.0 - WC_MARGIN, 0.0);
        let wg = (&w * z.adjoint() - &z * w.adjoint()) * J;
        Ok(Some((lam, self.chain(theta, &l, &wd, &wg))))
    }

    /// `Lᴴ` and `L⁻ᴴ` of a parameter vector, and `Ĝ`.
    fn normalisation(&self, theta: &[f64]) -> (CMat, CMat, CMat) {
        let (l, _, _) = self.assemble(theta);
        let q = self.q;
        let lh = l.adjoint();
        let lh_inv = lh
            .solve_upper_triangular(&CMat::identity(q, q))
            .unwrap_or_else(|| CMat::identity(q, q));
        (lh, lh_inv, self.g_hat(theta))
    }

    /// The robust-stability multiplier at level β, normalised by `L`: `Q = I`, `S = jĜ`,
    /// `R = −β² I` (the original `Q = D`, `S = jG`, `R = −β² D`).
    pub fn rs_multiplier(&self, theta: &[f64], beta: f64) -> Multiplier {
        let q = self.q;
        let (lh, lh_inv, gh) = self.normalisation(theta);
        Multiplier {
            q: CMat::identity(q, q),
            s: gh * J,
            r: CMat::identity(q, q) * Complex::new(-beta * beta, 0.0),
            lh,
            lh_inv,
        }
    }

    /// The worst-case-gain multiplier at level γ for `p` outputs and `m` inputs, normalised
    /// by `L`: `Q = I`, `S = [[jĜ, 0], [0, 0]]`, `R = diag(−I, −γ² I_m)` (the original
    /// `Q = diag(D, I_p)`, `S = [[jG, 0], [0, 0]]`, `R = diag(−D, −γ² I_m)`).
    pub fn wc_multiplier(&self, theta: &[f64], gamma: f64, p: usize, m: usize) -> Multiplier {
        let q = self.q;
        let (lh, lh_inv, gh) = self.normalisation(theta);
        let mut s = CMat::zeros(q + p, q + m);
        s.view_mut((0, 0), (q, q)).copy_from(&(gh * J));
        let mut r = CMat::identity(q + m, q + m) * Complex::new(-gamma * gamma, 0.0);
        r.view_mut((0, 0), (q, q))
            .copy_from(&(-CMat::identity(q, q)));
        Multiplier {
            q: CMat::identity(q + p, q + p),
            s,
            r,
            lh,
            lh_inv,
        }
    }
}

/// Margin `η` of the Δ block of the worst-case-gain inequality: the objective uses
/// `P + η D` in place of `P` (so `P ≤ −η D` at any feasible point). This keeps the optimiser
/// off the boundary `P → 0`, where the certificate's inequality would be lost to rounding,
/// at the price of a bound conservative by about `η` relative.
const WC_MARGIN: f64 = 1e-4;

fn finite(m: &CMat) -> bool {
    m.iter().all(|z| z.re.is_finite() && z.im.is_finite())
}

pub(super) fn singular(what: &str) -> RobustError {
    RobustError::Lti(LtiError::Singular {
        context: "μ scalings".into(),
        detail: format!("{what} is singular"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robust::bounds::rs_mu_upper;
    use crate::robust::small::rand_cmat;

    #[test]
    fn objective_gradients_match_finite_differences() {
        let mut seed = 3;
        let blocks = RealBlocks::from_channels(&[0, 1, 1, 2]);
        assert_eq!(blocks.blocks(), &[(0, 1), (1, 2), (3, 1)]);
        let n = rand_cmat(4, 4, &mut seed);
        let np = blocks.nparams();
        let th: Vec<f64> = (0..np).map(|i| 0.1 * ((i * 7 % 5) as f64 - 2.0)).collect();
        let (f0, g) = blocks.rs_objective(&n, &th).unwrap().unwrap();
        let h = 1e-6;
        for i in 0..np {
            let mut tp = th.clone();
            tp[i] += h;
            let mut tm = th.clone();
            tm[i] -= h;
            let fd = (blocks.rs_objective(&n, &tp).unwrap().unwrap().0
                - blocks.rs_objective(&n, &tm).unwrap().unwrap().0)
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-5 * (1.0 + f0.abs()),
                "rs θ{i}: {fd} vs {}",
                g[i]
            );
        }
        // Worst-case objective at a feasible point (a small M₁₁ keeps P < 0).
        let mut m = rand_cmat(5, 6, &mut seed);
        for i in 0..4 {
            for j in 0..4 {
                m[(i, j)] *= 0.2;
            }
        }
        let (f0, g) = blocks.wc_objective(&m, &th).unwrap().expect("feasible");
        for i in 0..np {
            let mut tp = th.clone();
            tp[i] += h;
            let mut tm = th.clone();
            tm[i] -= h;
            let fp = blocks.wc_objective(&m, &tp).unwrap().unwrap().0;
            let fm = blocks.wc_objective(&m, &tm).unwrap().unwrap().0;
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-5 * (1.0 + f0.abs()),
                "wc θ{i}: {fd} vs {}",
                g[i]
            );
        }
    }

    #[test]
    fn diagonal_scalings_embed_and_bound_from_above() {
        let mut seed = 11;
        let full = RealBlocks::from_channels(&[0, 0, 0, 1, 1]);
        let plan_d = ScalingPlan::new(full.clone(), ScalingStructure::Diagonal);
        let diag = plan_d.blocks_of(&[]).clone();
        assert_eq!(diag.nparams(), 10);
        // The embedding keeps D and G.
        let th: Vec<f64> = (0..10).map(|i| 0.3 * ((i * 5 % 7) as f64 - 3.0)).collect();
        let (_, d1, g1) = diag.assemble(&th);
        let (_, d2, g2) = full.assemble(&full.embed_diagonal(&th));
        assert!((d1 - d2).norm() < 1e-14 && (g1 - g2).norm() < 1e-14);
        // A real N with the real eigenvalue 0.8 for the common δ: μ ≥ 0.8 (δ = 1/0.8 on
        // every block makes I − NΔ singular).
        let x = CMat::from_fn(5, 5, |i, j| {
            let r = rand_cmat(1, 1, &mut seed)[(0, 0)].re;
            Complex::new(if i == j { 1.0 } else { 0.0 } + 0.3 * r, 0.0)
        });
        let lam = CMat::from_fn(5, 5, |i, j| {
            let v = [0.8, -0.3, 0.1, 0.5, -0.6];
            Complex::new(if i == j { v[i] } else { 0.0 }, 0.0)
        });
        let n = &x * lam * x.clone().try_inverse().unwrap();
        let bf = rs_mu_upper(&full, &n, None, 0.0).unwrap().value;
        let bd = rs_mu_upper(&diag, &n, None, 0.0).unwrap().value;
        assert!(bf >= 0.8 - 1e-6, "full {bf}");
        assert!(bd >= bf - 1e-6, "diagonal {bd} below full {bf}");
        // The automatic plan of a small problem is the full one; a diagonal pass that meets
        // its target is kept as it is.
        let auto = ScalingPlan::new(full.clone(), ScalingStructure::Auto);
        assert_eq!(auto.blocks_of(&[0.0; 10]), &full);
        let two = ScalingPlan {
            full: full.clone(),
            diagonal: Some(diag.clone()),
        };
        let kept = two
            .bound(None, bd * 1.01, f64::INFINITY, |b, w, t| {
                rs_mu_upper(b, &n, w, t).map(Some)
            })
            .unwrap()
            .unwrap();
        assert_eq!(kept.theta.len(), 10);
        let refined = two
            .bound(None, 0.0, f64::INFINITY, |b, w, t| {
                rs_mu_upper(b, &n, w, t).map(Some)
            })
            .unwrap()
            .unwrap();
        assert_eq!(refined.theta.len(), full.nparams());
        assert!(refined.value <= bd + 1e-9 && refined.value >= 0.8 - 1e-6);
        // A diagonal pass above the abandon level is returned without the full pass, even
        // from a full-layout warm start; below it, the full pass runs from that start.
        let abandoned = two
            .bound(Some(&refined.theta), 0.0, 0.5 * bd, |b, w, t| {
                rs_mu_upper(b, &n, w, t).map(Some)
            })
            .unwrap()
            .unwrap();
        assert_eq!(abandoned.theta.len(), 10);
        assert!((abandoned.value - bd).abs() <= 1e-6 * bd);
        let resumed = two
            .bound(Some(&refined.theta), 0.0, 2.0 * bd, |b, w, t| {
                rs_mu_upper(b, &n, w, t).map(Some)
            })
            .unwrap()
            .unwrap();
        assert_eq!(resumed.theta.len(), full.nparams());
        assert!(resumed.value <= refined.value * (1.0 + 1e-6));
    }
}
