//! The constant multiplier of a frequency-domain inequality and where that inequality can
//! change sign over frequency: the imaginary-axis eigenvalues of its KYP Hamiltonian.
//!
//! For a stable real system `M = (A, B, C, D)` and a constant Hermitian multiplier
//! `Π = [[Q, S], [Sᴴ, R]]`, let `Φ(ω) = [M(jω); I]ᴴ Π [M(jω); I]`. With `u` an input
//! direction, `x = (jωI − A)⁻¹ B u` and `p` the adjoint state, `Φ(ω) u = 0` is the
//! eigenvalue problem `jω (x, p) = H (x, p)` of the Hamiltonian (KYP)
//!
//! ```text
//!   H = [[A − B R̃⁻¹ L,         −B R̃⁻¹ Bᵀ        ],
//!        [−Cᵀ Q C + Lᴴ R̃⁻¹ L,  −(A − B R̃⁻¹ L)ᴴ  ]],
//!   R̃ = Φ(∞) = Dᵀ Q D + Dᵀ S + Sᴴ D + R,   L = (Dᵀ Q + Sᴴ) C,
//! ```
//!
//! so (A having no imaginary eigenvalue) `det Φ(ω) = 0` exactly at the imaginary
//! eigenvalues `jω` of `H`. If `Φ(ω₀) < 0`, then `Φ < 0` on the whole open interval between
//! the nearest such frequencies below and above `ω₀` (an eigenvalue of `Φ` cannot change
//! sign without `Φ` being singular). The imaginary-axis test is generous (`|Re λ| ≤ τ|λ| +
//! 10³ ε ‖H‖_F`): a false crossing only shortens an interval. It spares only the
//! eigenvalues whose mirror `−λ̄` in the Hamiltonian's symmetric spectrum is another
//! eigenvalue, at frequencies where `Φ < 0` is checked directly: the pairs of a lightly
//! damped mode, which would otherwise cut every interval at the mode.

use nalgebra::Complex;

use super::RobustError;
use super::small::{CMat, eigenvalues, from_real, is_negative_definite, mul};
use crate::StateSpace;
use crate::norms::hamiltonian::mirrored;

/// A constant multiplier `Π = [[Q, S], [Sᴴ, R]]` on `(outputs, inputs)` of a system, in
/// normalised coordinates: the first `q` outputs of the system are premultiplied by `Lᴴ`
/// and its first `q` inputs postmultiplied by `L⁻ᴴ` (`D = L Lᴴ` the scaling of the Δ
/// channels), so that `Q`, `S`, `R` are of order one however the channels are scaled. With
/// `T_o = diag(Lᴴ, I)`, `T_i = diag(L⁻ᴴ, I)` and `M' = T_o M T_i`, the inequality
/// `[M'; I]ᴴ Π [M'; I] < 0` is `T_iᴴ ([M; I]ᴴ Π_orig [M; I]) T_i < 0`, a congruence.
#[derive(Debug, Clone, PartialEq)]
pub struct Multiplier {
    /// Weight of the (normalised) outputs (Hermitian).
    pub q: CMat,
    /// Cross term.
    pub s: CMat,
    /// Weight of the (normalised) inputs (Hermitian).
    pub r: CMat,
    /// `Lᴴ` (`q × q`, upper triangular), the normalisation of the Δ channels.
    pub lh: CMat,
    /// `L⁻ᴴ`.
    pub lh_inv: CMat,
}

impl Multiplier {
    /// `M' = T_o M T_i` (see the type documentation).
    pub fn normalise(&self, m: &CMat) -> CMat {
        let q = self.lh.nrows();
        let mut out = m.clone();
        let top = mul(&self.lh, false, &m.rows(0, q).into_owned(), false);
        out.rows_mut(0, q).copy_from(&top);
        let left = mul(&out.columns(0, q).into_owned(), false, &self.lh_inv, false);
        out.columns_mut(0, q).copy_from(&left);
        out
    }

    /// `Φ = M'ᴴ Q M' + M'ᴴ S + Sᴴ M' + R` at one frequency response value `M` (normalised
    /// first).
    pub fn phi(&self, m: &CMat) -> CMat {
        let m = self.normalise(m);
        let ms = mul(&m, true, &self.s, false);
        mul(&mul(&m, true, &self.q, false), false, &m, false) + &ms + ms.adjoint() + &self.r
    }
}

/// Relative tolerance of the imaginary-axis test: generous, since a near-tangency of `Φ`
/// gives a nearly double, ill-conditioned pair of imaginary eigenvalues that rounding
/// pushes off the axis; a false crossing only shortens an interval.
const TAU: f64 = 1e-2;

/// The frequencies `ω ≥ 0` (ascending) at which `Φ(ω)` may be singular (every eigenvalue of
/// the Hamiltonian near the imaginary axis), for a system whose `A` has no imaginary
/// eigenvalue; `None` when `Φ(∞)` is singular (no Hamiltonian).
pub fn crossings(sys: &StateSpace, mult: &Multiplier) -> Result<Option<Vec<f64>>, RobustError> {
    let n = sys.nstates();
    let (m_in, p_out) = (sys.ninputs(), sys.noutputs());
    let q = mult.lh.nrows();
    let a = from_real(sys.a());
    // B' = B T_i, C' = T_o C, D' = T_o D T_i.
    let mut b = from_real(sys.b());
    let bq = b.columns(0, q) * &mult.lh_inv;
    b.columns_mut(0, q).copy_from(&bq);
    let mut c = from_real(sys.c());
    let cq = &mult.lh * c.rows(0, q);
    c.rows_mut(0, q).copy_from(&cq);
    let d = mult.normalise(&from_real(sys.d()));
    // The normalisation can spread the scales of B and C over many decades: balance the
    // states again (diagonal powers of 2 on |A|, |B'|, |C'|; exact in floating point).
    let modulus =
        |m: &CMat| faer::Mat::<f64>::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].norm());
    let t = crate::scaling::balancing_scale(sys.a(), modulus(&b).as_ref(), modulus(&c).as_ref())?;
    let mut a = a;
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] *= t[j] / t[i];
        }
        for j in 0..m_in {
            b[(i, j)] /= t[i];
        }
    }
    for k in 0..p_out {
        for j in 0..n {
            c[(k, j)] *= t[j];
        }
    }
    debug_assert_eq!((d.nrows(), d.ncols()), (p_out, m_in));
    let ds = d.adjoint() * &mult.s;
    let rt = d.adjoint() * &mult.q * &d + &ds + ds.adjoint() + &mult.r;
    if n == 0 {
        return Ok(Some(Vec::new()));
    }
    // Φ < 0 at ω, from the normalised M'(jω) = C'(jωI − A)⁻¹B' + D' (balanced states).
    let negative_at = |omega: f64| -> bool {
        let shifted = CMat::from_fn(n, n, |i, j| {
            let diag = if i == j {
                Complex::new(0.0, omega)
            } else {
                Complex::new(0.0, 0.0)
            };
            diag - a[(i, j)]
        });
        let Some(x) = shifted.lu().solve(&b) else {
            return false;
        };
        let m = &c * x + &d;
        let ms = mul(&m, true, &mult.s, false);
        let phi =
            mul(&mul(&m, true, &mult.q, false), false, &m, false) + &ms + ms.adjoint() + &mult.r;
        is_negative_definite(&phi)
    };
    let l = (d.adjoint() * &mult.q + mult.s.adjoint()) * &c;
    // 1. The extended pencil (no inversion of R̃, which is ill-conditioned when the level is
    //    close to the bound at ω = ∞): λ E (x, p, u) = P (x, p, u) with
    //    P = [[A, 0, B], [−Cᴴ Q C, −Aᴴ, −Lᴴ], [L, Bᴴ, R̃]], E = diag(I, I, 0).
    let dim = 2 * n + m_in;
    let mut pm = CMat::zeros(dim, dim);
    pm.view_mut((0, 0), (n, n)).copy_from(&a);
    pm.view_mut((0, 2 * n), (n, m_in)).copy_from(&b);
    pm.view_mut((n, 0), (n, n))
        .copy_from(&(-(c.adjoint() * &mult.q * &c)));
    pm.view_mut((n, n), (n, n)).copy_from(&(-a.adjoint()));
    pm.view_mut((n, 2 * n), (n, m_in))
        .copy_from(&(-l.adjoint()));
    pm.view_mut((2 * n, 0), (m_in, n)).copy_from(&l);
    pm.view_mut((2 * n, n), (m_in, n)).copy_from(&b.adjoint());
    pm.view_mut((2 * n, 2 * n), (m_in, m_in)).copy_from(&rt);
    let pscale = pm.norm();
    if !pscale.is_finite() {
        return Err(RobustError::Lti(crate::LtiError::NonFinite {
            context: "pencil of a frequency-domain inequality".into(),
        }));
    }
    let mut w = Vec::new();
    let pf = faer::Mat::<faer::c64>::from_fn(dim, dim, |i, j| {
        faer::c64::new(pm[(i, j)].re, pm[(i, j)].im)
    });
    let ef = faer::Mat::<faer::c64>::from_fn(dim, dim, |i, j| {
        faer::c64::new(if i == j && i < 2 * n { 1.0 } else { 0.0 }, 0.0)
    });
    let gev = pf.generalized_eigen(&ef).map_err(|e| {
        RobustError::Lti(crate::LtiError::Decomposition {
            algorithm: "QZ of the pencil of a frequency-domain inequality".into(),
            detail: format!("{e:?}"),
        })
    })?;
    let (sa, sb) = (gev.S_a().column_vector(), gev.S_b().column_vector());
    let pfloor = 1e3 * f64::EPSILON * pscale;
    let finite: Vec<Complex<f64>> = (0..dim)
        .filter_map(|k| {
            let (al, be) = (
                Complex::new(sa[k].re, sa[k].im),
                Complex::new(sb[k].re, sb[k].im),
            );
            // Infinite eigenvalues: |α/β| beyond ‖P‖/(10³ ε).
            (be.norm() * pscale > 1e3 * f64::EPSILON * al.norm() && be.norm() > 0.0)
                .then(|| al / be)
        })
        .collect();
    w.extend(axis_candidates(&finite, pfloor, |z| {
        negative_at(z.im.abs())
    }));
    // 2. The Hamiltonian, when R̃ is invertible: the union of both candidate lists is kept.
    let Some(rinv) = rt.clone().try_inverse() else {
        w.sort_by(f64::total_cmp);
        return Ok(Some(w));
    };
    let x1 = &rinv * &l;
    let x2 = &rinv * b.adjoint();
    let h11 = &a - &b * &x1;
    let h12 = -(&b * &x2);
    let h21 = -(c.adjoint() * &mult.q * &c) + l.adjoint() * &x1;
    let h22 = -h11.adjoint();
    let mut h = CMat::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(&h11);
    h.view_mut((0, n), (n, n)).copy_from(&h12);
    h.view_mut((n, 0), (n, n)).copy_from(&h21);
    h.view_mut((n, n), (n, n)).copy_from(&h22);
    let scale = h.norm();
    if !scale.is_finite() {
        return Err(RobustError::Lti(crate::LtiError::NonFinite {
            context: "Hamiltonian of a frequency-domain inequality".into(),
        }));
    }
    let eigs = eigenvalues(&h, "the Hamiltonian of a frequency-domain inequality")?;
    let floor = 1e3 * f64::EPSILON * scale;
    w.extend(axis_candidates(&eigs, floor, |z| negative_at(z.im.abs())));
    // The eigenvalues of H are accurate to about ε‖H‖ in absolute terms, which is poor for
    // the small ones when the dynamics span many decades (‖H‖ ~ (fastest mode)²): also take
    // those of H⁻¹ (`1/λ`, accurate to about ε‖H⁻¹‖ for `1/λ`, i.e. relatively for small
    // λ), and keep the union of both candidate lists.
    match h.clone().try_inverse() {
        Some(hinv) => {
            let iscale = hinv.norm();
            if iscale.is_finite() {
                let ieigs = eigenvalues(&hinv, "the inverse Hamiltonian")?;
                let ifloor = 1e3 * f64::EPSILON * iscale;
                let nonzero: Vec<Complex<f64>> =
                    ieigs.iter().filter(|z| z.norm() > 0.0).copied().collect();
                let unit = Complex::new(1.0, 0.0);
                for i in axis_indices(&nonzero, ifloor, |z| negative_at((unit / z).im.abs())) {
                    let im = (unit / nonzero[i]).im;
                    if im >= -floor {
                        w.push(im.max(0.0));
                    }
                }
            } else {
                w.push(0.0);
            }
        }
        None => w.push(0.0),
    }
    w.sort_by(f64::total_cmp);
    Ok(Some(w))
}

/// The eigenvalues of a Hamiltonian spectrum (symmetric about the imaginary axis: `λ` and
/// `−λ̄`) that may be imaginary: those within `TAU |λ| + floor` of the axis, except a `λ`
/// clearly off it (beyond `floor`) whose mirror `−λ̄` is another eigenvalue, nearer to it
/// than a quarter of the distance `2|Re λ|` from `λ` to the mirror, and at whose frequency
/// `negative_at(λ)` confirms `Φ < 0`. An imaginary eigenvalue that rounding pushed off the
/// axis has no such partner (its mirror is itself); a genuine off-axis pair has one, however
/// close to the axis (a lightly damped mode of the system gives such a pair, whose damping
/// can be far below `TAU`). Two close crossings whose computed eigenvalues rounding spread
/// into a mirror-like pair enclose a band where `Φ` is not negative: the check at the
/// pair's frequency keeps them. Indices into `eigs`.
fn axis_indices<F>(eigs: &[Complex<f64>], floor: f64, negative_at: F) -> Vec<usize>
where
    F: Fn(Complex<f64>) -> bool,
{
    (0..eigs.len())
        .filter(|&i| {
            let z = eigs[i];
            if z.re.abs() > TAU * z.norm() + floor {
                return false;
            }
            if z.re.abs() <= floor {
                return true;
            }
            !(mirrored(eigs, i) && negative_at(z))
        })
        .collect()
}

/// The candidate crossing frequencies `|Im λ|` (`Im λ ≥ −floor`) of [`axis_indices`].
fn axis_candidates<F>(eigs: &[Complex<f64>], floor: f64, negative_at: F) -> Vec<f64>
where
    F: Fn(Complex<f64>) -> bool,
{
    axis_indices(eigs, floor, negative_at)
        .into_iter()
        .map(|i| eigs[i].im)
        .filter(|&im| im >= -floor)
        .map(|im| im.max(0.0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex<f64> {
        Complex::new(re, im)
    }

    #[test]
    fn a_lightly_damped_mirrored_pair_is_no_crossing_but_a_lone_near_axis_eigenvalue_is() {
        // A mode of ζ = 0.005 at 0.27 rad/s and its Hamiltonian mirror: off the axis,
        // however far below TAU its damping is.
        let (s, w) = (0.005 * 0.27, 0.27);
        let pair = [c(-s, w), c(s, w), c(-3.0, 1.0), c(3.0, 1.0)];
        assert!(axis_candidates(&pair, 1e-12, |_| true).is_empty());
        // The same pair where Φ is not negative at its frequency (two close crossings
        // spread by rounding): kept.
        assert_eq!(axis_candidates(&pair, 1e-12, |z| z.im != w).len(), 2);
        // An imaginary eigenvalue that rounding pushed off the axis has no partner.
        let lone = [c(1e-6, 2.0), c(-3.0, 1.0), c(3.0, 1.0)];
        assert_eq!(axis_candidates(&lone, 1e-12, |_| true), vec![2.0]);
        // Exactly on the axis (within the floor), even next to its mirror image.
        let on = [c(1e-14, 0.5), c(-1e-14, 0.5)];
        assert_eq!(axis_candidates(&on, 1e-12, |_| true), vec![0.5, 0.5]);
        // A double imaginary eigenvalue split along the axis by rounding: both kept.
        let split = [c(2e-7, 1.0), c(-2e-7, 1.0 + 1e-6)];
        assert_eq!(axis_candidates(&split, 1e-12, |_| true).len(), 2);
        // Beyond TAU: no candidate, paired or not.
        assert!(axis_candidates(&[c(0.1, 1.0)], 1e-12, |_| true).is_empty());
    }
}
