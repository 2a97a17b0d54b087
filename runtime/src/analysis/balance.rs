//! Balanced realisation, Hankel singular values and balanced truncation of a stable
//! [`StateSpace`], by the square-root method.
//!
//! With the Gramians of [`crate::lyapunov`] factored as `P = L_c L_cᵀ`, `Q = L_o L_oᵀ`
//! (the factors come from a symmetric eigendecomposition with negative rounding-level
//! eigenvalues clipped to 0, so semidefinite Gramians are fine), the SVD
//! `L_oᵀ L_c = U Σ Vᵀ` gives the Hankel singular values `σ₁ ≥ … ≥ σₙ` (the diagonal of
//! `Σ`) and the balancing transformation `T = L_c V Σ^{−1/2}`, `T⁻¹ = Σ^{−1/2} Uᵀ L_oᵀ`, in
//! which both Gramians equal `Σ`. Balanced truncation to order `r` keeps the first `r`
//! columns of `T` and rows of `T⁻¹` (no inverse of an ill-conditioned matrix is formed)
//! and `D` unchanged (truncation, not singular perturbation: the DC gain is not matched).
//! It satisfies `‖G − G_r‖∞ ≤ 2 Σ_{i>r} σᵢ`.
//!
//! Tolerance: a Hankel singular value `σᵢ ≤ n ε σ₁` is numerically zero; a balanced
//! realisation needs none (the system must be minimal, see [`minreal`](fn@crate::analysis::minreal)),
//! balanced truncation needs `σ_r` nonzero. Note that the Gramians carry rounding errors
//! of order `ε ‖P‖`, so the singular values of a non-minimal part typically come out near
//! `√ε σ₁`, not 0: prefer `minreal` before `balreal` on a model that may be non-minimal.

use faer::{Mat, MatRef, Side};

use super::{poles::spectral_abscissa, rebuild, svd_full};
use crate::lyapunov::{controllability_gramian, observability_gramian};
use crate::{LtiError, StateSpace};

/// A factor `L` with `W = L Lᵀ` of a symmetric positive semidefinite `W`.
fn psd_factor(w: MatRef<'_, f64>, context: &str) -> Result<Mat<f64>, LtiError> {
    let n = w.nrows();
    let sym = Mat::from_fn(n, n, |i, j| 0.5 * (w[(i, j)] + w[(j, i)]));
    let evd = sym
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| LtiError::Decomposition {
            algorithm: format!("symmetric eigendecomposition ({context})"),
            detail: format!("{e:?}"),
        })?;
    let s = evd.S().column_vector();
    let u = evd.U();
    Ok(Mat::from_fn(n, n, |i, j| u[(i, j)] * s[j].max(0.0).sqrt()))
}

/// `(L_c, L_o, U, σ, V)` of the square-root method for a stable system with `n > 0`.
struct SquareRoot {
    lc: Mat<f64>,
    lo: Mat<f64>,
    u: Mat<f64>,
    hsv: Vec<f64>,
    v: Mat<f64>,
}

fn square_root(sys: &StateSpace, context: &str) -> Result<SquareRoot, LtiError> {
    let abscissa = spectral_abscissa(sys)?;
    if abscissa >= 0.0 {
        return Err(LtiError::Unstable {
            context: context.to_string(),
            abscissa,
        });
    }
    let p = controllability_gramian(sys)?;
    let q = observability_gramian(sys)?;
    let lc = psd_factor(p.as_ref(), "controllability Gramian")?;
    let lo = psd_factor(q.as_ref(), "observability Gramian")?;
    let (u, hsv, v) = svd_full((lo.transpose() * &lc).as_ref(), "L_oᵀ L_c")?;
    Ok(SquareRoot { lc, lo, u, hsv, v })
}

/// The Hankel singular values of a stable system, nonincreasing (empty without states).
///
/// Fails with [`LtiError::Unstable`] when a pole has `Re λ ≥ 0`.
pub fn hankel_singular_values(sys: &StateSpace) -> Result<Vec<f64>, LtiError> {
    if sys.nstates() == 0 {
        return Ok(Vec::new());
    }
    Ok(square_root(sys, "hankel_singular_values")?.hsv)
}

/// The square-root truncation of `sys` to its first `r` balanced states.
fn truncate(sys: &StateSpace, sr: &SquareRoot, r: usize) -> Result<StateSpace, LtiError> {
    let n = sys.nstates();
    let isq: Vec<f64> = sr.hsv[..r].iter().map(|s| s.sqrt().recip()).collect();
    // T = L_c V_r Σ_r^{-1/2} (n × r), T_l = Σ_r^{-1/2} U_rᵀ L_oᵀ (r × n).
    let t = &sr.lc * Mat::from_fn(n, r, |i, j| sr.v[(i, j)] * isq[j]);
    let tl = Mat::from_fn(r, n, |i, j| sr.u[(j, i)] * isq[i]) * sr.lo.transpose();
    let a = &tl * sys.a() * &t;
    let b = &tl * sys.b();
    let c = sys.c() * &t;
    rebuild(sys, a, b, c, sys.d().to_owned())
}

fn zero_threshold(hsv: &[f64]) -> f64 {
    hsv.len() as f64 * f64::EPSILON * hsv.first().copied().unwrap_or(0.0)
}

/// The balanced realisation of a stable minimal system and its Hankel singular values
/// (nonincreasing); both Gramians of the result equal `diag(σ)`.
///
/// Fails with [`LtiError::Unstable`] when a pole has `Re λ ≥ 0`, and with
/// [`LtiError::Singular`] when a Hankel singular value is numerically zero (a non-minimal
/// system: use [`minreal`](fn@crate::analysis::minreal) or [`balred`]). Input and output names are
/// kept; the balanced states are named `x1..xn`. A system without states is returned as
/// is.
pub fn balreal(sys: &StateSpace) -> Result<(StateSpace, Vec<f64>), LtiError> {
    let n = sys.nstates();
    if n == 0 {
        return Ok((sys.clone(), Vec::new()));
    }
    let sr = square_root(sys, "balreal")?;
    let smin = sr.hsv[n - 1];
    if smin <= zero_threshold(&sr.hsv) {
        return Err(LtiError::Singular {
            context: "balreal".into(),
            detail: format!(
                "Hankel singular value σ{n} = {smin:e} is numerically zero (σ1 = {:e}): the \
                 system is not minimal; apply minreal first or use balred",
                sr.hsv[0]
            ),
        });
    }
    let bal = truncate(sys, &sr, n)?;
    Ok((bal, sr.hsv))
}

/// Balanced truncation of a stable system to `order` states (see the module doc):
/// `‖G − G_r‖∞ ≤ 2 Σ_{i>order} σᵢ` with the values of [`hankel_singular_values`].
///
/// `order = 0` gives the static gain `D`; `order = n` the balanced realisation. Fails with
/// [`LtiError::InvalidArgument`] when `order > n` or when `σ_order` is numerically zero
/// (the requested order exceeds the minimal one), and with [`LtiError::Unstable`] for an
/// unstable system. If `σ_order = σ_order+1` the reduced model may lose asymptotic
/// stability; choose the order at a gap of the Hankel singular values.
pub fn balred(sys: &StateSpace, order: usize) -> Result<StateSpace, LtiError> {
    let n = sys.nstates();
    if order > n {
        return Err(LtiError::InvalidArgument(format!(
            "balred: order {order} exceeds the number of states {n}"
        )));
    }
    if n == 0 {
        return Ok(sys.clone());
    }
    let sr = square_root(sys, "balred")?;
    if order > 0 && sr.hsv[order - 1] <= zero_threshold(&sr.hsv) {
        let nonzero = sr
            .hsv
            .iter()
            .take_while(|&&s| s > zero_threshold(&sr.hsv))
            .count();
        return Err(LtiError::InvalidArgument(format!(
            "balred: order {order} exceeds the number {nonzero} of numerically nonzero \
             Hankel singular values"
        )));
    }
    truncate(sys, &sr, order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_hsv_and_balanced_form() {
        // G(s) = 3 / (s + 2) as A = −2, B = 1, C = 3: P = 1/4, Q = 9/4, σ = 3/4.
        let g = StateSpace::from_rows(&[vec![-2.0]], &[vec![1.0]], &[vec![3.0]], &[vec![0.0]])
            .expect("valid system");
        let (bal, hsv) = balreal(&g).expect("stable and minimal");
        assert_eq!(hsv.len(), 1);
        assert!((hsv[0] - 0.75).abs() < 1e-15);
        assert!((bal.a()[(0, 0)] + 2.0).abs() < 1e-14);
        // Balanced: |B| = |C| = √(2 · 2 · σ) = √3.
        assert!((bal.b()[(0, 0)].abs() - 3.0_f64.sqrt()).abs() < 1e-14);
        assert!((bal.c()[(0, 0)].abs() - 3.0_f64.sqrt()).abs() < 1e-14);
        let r0 = balred(&g, 0).expect("order 0");
        assert_eq!(r0.nstates(), 0);
        assert!(matches!(balred(&g, 2), Err(LtiError::InvalidArgument(_))));
    }

    #[test]
    fn rejects_unstable_and_non_minimal() {
        let unstable =
            StateSpace::from_rows(&[vec![0.5]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]])
                .expect("valid system");
        assert!(matches!(balreal(&unstable), Err(LtiError::Unstable { .. })));
        assert!(matches!(
            balred(&unstable, 1),
            Err(LtiError::Unstable { .. })
        ));
        // Second state uncontrollable: σ₂ = 0 exactly (B has no component on it and A is
        // diagonal, so P is exactly diag(1/2, 0)).
        let nm = StateSpace::from_rows(
            &[vec![-1.0, 0.0], vec![0.0, -2.0]],
            &[vec![1.0], vec![0.0]],
            &[vec![1.0, 1.0]],
            &[vec![0.0]],
        )
        .expect("valid system");
        assert!(matches!(balreal(&nm), Err(LtiError::Singular { .. })));
        assert!(matches!(balred(&nm, 2), Err(LtiError::InvalidArgument(_))));
        let r = balred(&nm, 1).expect("order 1 is the minimal order");
        assert_eq!(r.nstates(), 1);
        assert!((r.a()[(0, 0)] + 1.0).abs() < 1e-14);
    }
}
