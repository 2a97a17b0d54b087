//! The level-set test of the H∞ iteration: at a level `γ`, the frequencies `ω ≥ 0` at
//! which `γ` is a singular value of `G(jω)`.
//!
//! `γ` is a singular value of `G(jω) = C (jωI − A)⁻¹ B + D` iff there are `u, y` with
//! `G u = γ y`, `Gᴴ y = γ u`. With `x = (jωI − A)⁻¹ B u` and `z = (−jωI − Aᵀ)⁻¹ Cᵀ y`,
//! this is the linear pencil in `λ = jω`, acting on `(x, z, u, y)`:
//!
//! ```text
//!   λ x =  A x + B u                     0 = C x + D u − γ y
//!   λ z = −Aᵀ z − Cᵀ y                   0 = Bᵀ z + Dᵀ y − γ u
//! ```
//!
//! Two formulations of the same eigenvalue problem are used:
//! - **Hamiltonian** (default, fast): eliminating `(u, y)` through the `(m+p)` square
//!   matrix `K(γ) = [[D, −γI], [−γI, Dᵀ]]` gives the `2n × 2n` Hamiltonian
//!   `H(γ) = diag(A, −Aᵀ) − [[B, 0], [0, −Cᵀ]] K⁻¹ [[C, 0], [0, Bᵀ]]`. `K` is solved by an
//!   LU factorisation (never `R = γ²I − DᵀD` formed explicitly, which squares the
//!   condition number); the singular values of `K` are `γ ± σᵢ(D)`, so
//!   `cond(K) = (γ + σ_max(D)) / (γ − σ_max(D))`, and `H(γ)` is accurate as long as `γ`
//!   is not too close to `σ_max(D)`.
//! - **Extended pencil** (when `cond(K) > 10²`, i.e. `γ` within about 2 % of `σ_max(D)`,
//!   typically a flat peak just above the high-frequency gain; and whenever the Hamiltonian
//!   gives an odd number of crossings, which a stable system at a level above
//!   `σ_max(G(0))` and `σ_max(D)` cannot have): the `(2n+m+p)` pencil above, with
//!   no inversion at all, solved by faer's real QZ (eigenvalues only); the `m+p`
//!   infinite eigenvalues are discarded.
//!
//! Eigenvalues only are computed (no eigenvectors). An eigenvalue `λ` is taken as purely
//! imaginary when `|Re λ| ≤ τ |λ| + 10³ ε ‖H‖_F`: a relative test (the absolute tests of
//! some implementations misclassify when `‖H‖` is large, e.g. `n ≥ 100`), with an absolute
//! floor for eigenvalues near the origin. The test is deliberately generous (`τ = 10⁻⁶` by
//! default): a false positive only costs evaluations of `σ_max` at a few extra
//! frequencies, which the outer iteration rejects, whereas a false negative would miss a
//! peak. Beyond `τ`, up to `10⁻² |λ|`, an eigenvalue without a mirror partner `−λ̄` in the
//! spectrum is imaginary as well: the spectrum of a Hamiltonian is symmetric about the
//! axis, so an eigenvalue off it has its mirror, and one on it that rounding moved has none
//! (the crossings of a very flat peak).

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::ComputeEigenvectors;
use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Par, c64};

use crate::LtiError;

/// Above this condition number of `K(γ)` the extended pencil is used: the Hamiltonian's
/// eigenvalues lose about `cond(K)` in accuracy (at `cond(K) = 6.5e3`, S&P Example 2.11's
/// tuned loop had imaginary eigenvalues computed with real parts of 1e-6, and a peak was
/// missed).
const MAX_COND_K: f64 = 1e2;

/// How far off the axis (relative to `|λ|`) a lone eigenvalue, one without a mirror partner
/// (see [`mirrored`]), is still taken as imaginary. On a very flat peak the crossings are
/// transversal but so shallow that rounding moves their eigenvalues far more than `τ`: on
/// the tuned loop of S&P Example 2.11 (σ_max within 10⁻⁵ of its peak over two decades),
/// the crossings at 0.0107 and 0.0650 rad/s of a level just above a second peak came out
/// with `|Re λ| / |λ|` of 9·10⁻⁴ and 1.5·10⁻⁴, and the higher peak between them was missed.
/// A genuine off-axis eigenvalue of a Hamiltonian comes with its mirror `−λ̄`, however close
/// to the axis (a lightly damped mode gives such a pair); an imaginary one is its own mirror.
const LONE_TAU: f64 = 1e-2;

/// Whether eigenvalue `i` of a Hamiltonian spectrum (symmetric about the imaginary axis)
/// has a mirror partner: another eigenvalue nearer to `−λ̄` than half of `|Re λ|` (a
/// quarter of the distance from `λ` to its mirror). An eigenvalue on the axis that rounding
/// moved off it has none.
pub(crate) fn mirrored(eigs: &[c64], i: usize) -> bool {
    let z = eigs[i];
    let mirror = -z.conj();
    eigs.iter()
        .enumerate()
        .any(|(j, &u)| j != i && (u - mirror).norm() < 0.5 * z.re.abs())
}

/// Up to this size nalgebra's Francis QR is faster than faer's (measured 2-3× at 12..64,
/// even at 128; faer's multishift QR with early deflation wins above).
const SMALL_EIG: usize = 100;

/// Eigenvalues of a real square matrix (no eigenvectors).
pub(crate) fn eigenvalues(m: &Mat<f64>, what: &str) -> Result<Vec<c64>, LtiError> {
    let n = m.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    if n <= SMALL_EIG {
        let mn = nalgebra::DMatrix::<f64>::from_fn(n, n, |i, j| m[(i, j)]);
        if let Some(schur) = nalgebra::linalg::Schur::try_new(mn, f64::EPSILON, 100 * n.max(10)) {
            return Ok(schur
                .complex_eigenvalues()
                .iter()
                .map(|z| c64::new(z.re, z.im))
                .collect());
        }
    }
    crate::eig::real_eigenvalues(m.as_ref(), what)
}

/// The data of the level-set test for one (equilibrated) system.
#[derive(Debug, Clone)]
pub(crate) struct LevelTest {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
    sigma_d: f64,
    /// Relative tolerance `τ` of the imaginary-axis test.
    tau: f64,
}

/// Which formulation a level test used (for diagnostics and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Formulation {
    Hamiltonian,
    ExtendedPencil,
}

impl LevelTest {
    pub(crate) fn new(
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        d: MatRef<'_, f64>,
        sigma_d: f64,
        tau: f64,
    ) -> Self {
        Self {
            a: a.to_owned(),
            b: b.to_owned(),
            c: c.to_owned(),
            d: d.to_owned(),
            sigma_d,
            tau,
        }
    }

    /// The frequencies `ω ≥ 0` (ascending, rad/s) where `γ > σ_max(D)` is a singular
    /// value of `G(jω)`, from the purely imaginary eigenvalues of `H(γ)`.
    pub(crate) fn crossings(&self, gamma: f64) -> Result<(Vec<f64>, Formulation), LtiError> {
        let cond_k = (gamma + self.sigma_d) / (gamma - self.sigma_d);
        if cond_k.is_finite() && cond_k > 0.0 && cond_k <= MAX_COND_K {
            let (e, s) = self.hamiltonian_eigenvalues(gamma)?;
            let omegas = self.imaginary(&e, s);
            // Every σᵢ(G(jω)) starts below γ at ω = 0 and ends below it at ∞ (the caller's
            // γ exceeds σ_max(G(0)) and σ_max(D)), so the crossings come in pairs: an odd
            // count means an eigenvalue pushed off the axis by rounding (near-tangent
            // crossings of a flat peak). The pencil settles it.
            if omegas.len().is_multiple_of(2) {
                return Ok((omegas, Formulation::Hamiltonian));
            }
        }
        let (e, s) = self.pencil_eigenvalues(gamma)?;
        Ok((self.imaginary(&e, s), Formulation::ExtendedPencil))
    }

    /// The frequencies `ω ≥ 0` of the (numerically) imaginary eigenvalues, ascending: those
    /// within `τ|λ| + 10³ ε scale` of the axis, and those within `LONE_TAU |λ|` of it that
    /// have no mirror partner ([`mirrored`]).
    fn imaginary(&self, eigs: &[c64], scale: f64) -> Vec<f64> {
        let abs_floor = 1e3 * f64::EPSILON * scale;
        let mut omegas: Vec<f64> = (0..eigs.len())
            .filter(|&i| {
                let z = eigs[i];
                z.re.is_finite()
                    && z.im.is_finite()
                    && z.im >= 0.0
                    && (z.re.abs() <= self.tau * z.norm() + abs_floor
                        || (z.re.abs() <= LONE_TAU * z.norm() && !mirrored(eigs, i)))
            })
            .map(|i| eigs[i].im)
            .collect();
        omegas.sort_by(f64::total_cmp);
        omegas.dedup();
        omegas
    }

    /// Eigenvalues of the `2n × 2n` Hamiltonian `H(γ)` and `‖H‖_F`.
    fn hamiltonian_eigenvalues(&self, gamma: f64) -> Result<(Vec<c64>, f64), LtiError> {
        let n = self.a.nrows();
        let (p, m) = (self.d.nrows(), self.d.ncols());
        let q = p + m;
        // K = [[D, −γI_p], [−γI_m, Dᵀ]] acting on (u, y).
        let k = Mat::<f64>::from_fn(q, q, |i, j| match (i < p, j < m) {
            (true, true) => self.d[(i, j)],
            (true, false) => {
                if j - m == i {
                    -gamma
                } else {
                    0.0
                }
            }
            (false, true) => {
                if i - p == j {
                    -gamma
                } else {
                    0.0
                }
            }
            (false, false) => self.d[(j - m, i - p)],
        });
        // W = K⁻¹ [[C, 0], [0, Bᵀ]] (q × 2n).
        let rhs = Mat::<f64>::from_fn(q, 2 * n, |i, j| match (i < p, j < n) {
            (true, true) => self.c[(i, j)],
            (false, false) => self.b[(j - n, i - p)],
            _ => 0.0,
        });
        let w = k.partial_piv_lu().solve(&rhs);
        // H = diag(A, −Aᵀ) − [[B, 0], [0, −Cᵀ]] W.
        let e = Mat::<f64>::from_fn(2 * n, q, |i, j| match (i < n, j < m) {
            (true, true) => self.b[(i, j)],
            (false, false) => -self.c[(j - m, i - n)],
            _ => 0.0,
        });
        let mut h = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => self.a[(i, j)],
            (false, false) => -self.a[(j - n, i - n)],
            _ => 0.0,
        });
        h -= &e * &w;
        let scale = h.norm_l2();
        if !scale.is_finite() {
            return Err(LtiError::NonFinite {
                context: format!("Hamiltonian at level γ = {gamma}"),
            });
        }
        let eigs = eigenvalues(&h, &format!("the Hamiltonian at γ = {gamma}"))?;
        Ok((eigs, scale))
    }

    /// Finite eigenvalues of the `(2n+m+p)` extended pencil and its Frobenius norm.
    fn pencil_eigenvalues(&self, gamma: f64) -> Result<(Vec<c64>, f64), LtiError> {
        let n = self.a.nrows();
        let (p, m) = (self.d.nrows(), self.d.ncols());
        let dim = 2 * n + m + p;
        let (xo, zo, uo, yo) = (0, n, 2 * n, 2 * n + m);
        let mut mm = Mat::<f64>::zeros(dim, dim);
        for i in 0..n {
            for j in 0..n {
                mm[(xo + i, xo + j)] = self.a[(i, j)];
                mm[(zo + i, zo + j)] = -self.a[(j, i)];
            }
            for j in 0..m {
                mm[(xo + i, uo + j)] = self.b[(i, j)];
                // Row block 4 (Bᵀ z): rows 2n+p.., columns z.
                mm[(2 * n + p + j, zo + i)] = self.b[(i, j)];
            }
            for k in 0..p {
                mm[(zo + i, yo + k)] = -self.c[(k, i)];
                mm[(2 * n + k, xo + i)] = self.c[(k, i)];
            }
        }
        for k in 0..p {
            for j in 0..m {
                mm[(2 * n + k, uo + j)] = self.d[(k, j)];
                mm[(2 * n + p + j, yo + k)] = self.d[(k, j)];
            }
            mm[(2 * n + k, yo + k)] = -gamma;
        }
        for j in 0..m {
            mm[(2 * n + p + j, uo + j)] = -gamma;
        }
        let mut nn = Mat::<f64>::zeros(dim, dim);
        for i in 0..2 * n {
            nn[(i, i)] = 1.0;
        }
        let scale = mm.norm_l2();
        let mut s_re = Diag::<f64>::zeros(dim);
        let mut s_im = Diag::<f64>::zeros(dim);
        let mut beta = Diag::<f64>::zeros(dim);
        let par = Par::Seq;
        let mut buf = MemBuffer::new(faer::linalg::gevd::gevd_scratch::<f64>(
            dim,
            ComputeEigenvectors::No,
            ComputeEigenvectors::No,
            par,
            Default::default(),
        ));
        faer::linalg::gevd::gevd_real(
            mm.as_mut(),
            nn.as_mut(),
            s_re.as_mut(),
            s_im.as_mut(),
            beta.as_mut(),
            None,
            None,
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|err| LtiError::Decomposition {
            algorithm: "QZ of the extended Hamiltonian pencil".into(),
            detail: format!("{err:?} at γ = {gamma}"),
        })?;
        let (s_re, s_im, beta) = (
            s_re.column_vector(),
            s_im.column_vector(),
            beta.column_vector(),
        );
        let eigs = (0..dim)
            .filter_map(|i| {
                let alpha = c64::new(s_re[i], s_im[i]);
                let b = beta[i];
                // Infinite eigenvalues: |α / β| beyond ‖M‖ / (10³ ε).
                (b.abs() * scale > 1e3 * f64::EPSILON * alpha.norm()).then(|| alpha / b)
            })
            .collect();
        Ok((eigs, scale))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::StateSpace;
    use crate::freqresp::FrequencyEvaluator;

    #[test]
    fn both_formulations_find_the_same_crossings() {
        // A resonance at 2 rad/s on top of a feedthrough 0.5.
        let sys = StateSpace::from_rows(
            &[vec![0.0, 1.0], vec![-4.0, -0.4]],
            &[vec![0.0], vec![4.0]],
            &[vec![1.0, 0.0]],
            &[vec![0.5]],
        )
        .unwrap();
        let test = LevelTest::new(sys.a(), sys.b(), sys.c(), sys.d(), 0.5, 1e-6);
        let ev = FrequencyEvaluator::new(&sys).unwrap();
        let gamma = 3.0;
        let pick = |eigs: Vec<c64>| {
            let mut w: Vec<f64> = eigs
                .iter()
                .filter(|z| z.im >= 0.0 && z.re.abs() <= 1e-8 * z.norm())
                .map(|z| z.im)
                .collect();
            w.sort_by(f64::total_cmp);
            w
        };
        let (h, _) = test.hamiltonian_eigenvalues(gamma).unwrap();
        let (p, _) = test.pencil_eigenvalues(gamma).unwrap();
        let (wh, wp) = (pick(h), pick(p));
        assert_eq!(wh.len(), 2);
        assert_eq!(wp.len(), 2);
        for (a, b) in wh.iter().zip(&wp) {
            assert!((a - b).abs() <= 1e-10 * a);
            // γ is a singular value of G(jω) there.
            let g = ev.eval(*a).unwrap()[(0, 0)].norm();
            assert!((g - gamma).abs() <= 1e-9 * gamma, "{g}");
        }
        // Just above σ_max(D) the pencil is used and still finds the crossing at high ω.
        let (w, form) = test.crossings(0.5 * (1.0 + 1e-6)).unwrap();
        assert_eq!(form, Formulation::ExtendedPencil);
        assert!(!w.is_empty());
    }
}
