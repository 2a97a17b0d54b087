//! Removal of hidden poles at `s = 0`: modes of the null space of `A` that are
//! uncontrollable or unobservable (a floating chain's free yaw once the platform is held,
//! a free translation). They leave every transfer function unchanged but put a pole on the
//! imaginary axis, where an H∞ norm or a stability test would see it.
//!
//! Method: the structurally hidden states are dropped first ([`super::sminreal`], exact)
//! unless they carry a pole off zero in the closed right half-plane; the rest is
//! equilibrated ([`crate::scaling::equilibrate`]), then `A = U Σ Vᵀ`; the `r` singular
//! values below `tol · σ_max(A)` give the right null space `V₀` (`A V₀ ≈ 0`) and the left one `W₀` (`W₀ᵀ A ≈ 0`). When the zero
//! eigenvalue is semisimple (`W₀ᵀ V₀` invertible), `ker W₀ᵀ` is an invariant complement of
//! `span V₀`: with an orthonormal basis `N` of it and the oblique projector
//! `Π = I − V₀ (W₀ᵀ V₀)⁻¹ W₀ᵀ`, the system splits into `ȧ = 0·a + …` on `span V₀` and
//! `ḃ = NᵀAN b + NᵀΠB u` on `span N`. If `C V₀ ≈ 0` (unobservable) or `W₀ᵀ B ≈ 0`
//! (uncontrollable), `y = C N b + D u` exactly: the reduced system is
//! `(NᵀAN, NᵀΠB, CN, D)`. Otherwise nothing is removed (the pole is real and the norm is
//! infinite).

use faer::Mat;

use super::minreal::{keep_states, structurally_minimal_states};
use super::svd_full;
use crate::{LtiError, StateSpace};

fn max_abs(m: faer::MatRef<'_, f64>) -> f64 {
    let mut x: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            x = x.max(m[(i, j)].abs());
        }
    }
    x
}

/// Removes the uncontrollable or unobservable modes at `s = 0` (see the module
/// documentation); `tol` is relative to `σ_max(A)` (and to the largest entry of `B` and
/// `C` for the two tests). Returns the system and the number of states removed.
pub fn remove_hidden_zero_modes(
    sys: &StateSpace,
    tol: f64,
) -> Result<(StateSpace, usize), LtiError> {
    // Structurally hidden states go first (exact); the rank decisions below then work on
    // the rest, equilibrated, so that `tol` is relative to balanced entries.
    let (reduced, structural) = remove_structurally_hidden(sys, tol)?;
    let eq = crate::scaling::equilibrate(&reduced)?.system;
    let (out, r) = remove_numerically(&eq, tol)?;
    if r == 0 && structural == 0 {
        return Ok((sys.clone(), 0));
    }
    if r == 0 {
        return Ok((reduced, structural));
    }
    Ok((out, structural + r))
}

/// Drops the structurally hidden states of `sys` (those [`super::sminreal`] drops: not
/// reached from the inputs or not reaching the outputs through exact nonzero entries)
/// when they hide only poles in the open left half-plane or at zero (`|λ| ≤ √tol · ‖A‖`);
/// otherwise returns `sys`. Exact: every transfer function is unchanged. Returns the
/// system and the number of states dropped.
pub fn remove_structurally_hidden(
    sys: &StateSpace,
    tol: f64,
) -> Result<(StateSpace, usize), LtiError> {
    let keep = structurally_minimal_states(sys);
    if keep.len() == sys.nstates() || !hides_only_stable_or_zero_poles(sys, &keep, tol)? {
        return Ok((sys.clone(), 0));
    }
    Ok((keep_states(sys, &keep)?, sys.nstates() - keep.len()))
}

/// Whether the states outside `keep` (those [`super::sminreal`] drops) carry only poles in
/// the open left half-plane or at zero (`|λ| ≤ √tol · ‖A‖`). In the structural Kalman
/// ordering (reached and unseen, unreached and unseen, unreached and seen) `A` restricted
/// to them is block triangular, so its eigenvalues are exactly the hidden poles.
fn hides_only_stable_or_zero_poles(
    sys: &StateSpace,
    keep: &[usize],
    tol: f64,
) -> Result<bool, LtiError> {
    let mut kept = vec![false; sys.nstates()];
    for &i in keep {
        kept[i] = true;
    }
    let dropped: Vec<usize> = (0..sys.nstates()).filter(|&i| !kept[i]).collect();
    if dropped.is_empty() {
        return Ok(true);
    }
    let a = sys.a();
    let scale = a.norm_l2().max(f64::MIN_POSITIVE);
    let block = Mat::from_fn(dropped.len(), dropped.len(), |r, c| {
        a[(dropped[r], dropped[c])]
    });
    let eigs = crate::eig::real_eigenvalues(block.as_ref(), "the structurally hidden block")?;
    Ok(eigs
        .iter()
        .all(|z| z.re < -1e-12 * scale || z.norm() <= tol.sqrt() * scale))
}

/// The SVD-based removal of the module documentation, on an equilibrated system.
fn remove_numerically(sys: &StateSpace, tol: f64) -> Result<(StateSpace, usize), LtiError> {
    let n = sys.nstates();
    if n == 0 {
        return Ok((sys.clone(), 0));
    }
    let (u, s, v) = svd_full(sys.a(), "hidden zero modes: A")?;
    let smax = s.first().copied().unwrap_or(0.0);
    let r = s.iter().filter(|&&x| x <= tol * smax).count();
    if r == 0 || r == n {
        return Ok((sys.clone(), 0));
    }
    let k = n - r;
    let v0 = v.subcols(k, r).to_owned();
    let w0 = u.subcols(k, r).to_owned();
    let nb = u.subcols(0, k).to_owned();
    let cv = sys.c() * &v0;
    let wb = w0.transpose() * sys.b();
    let unobservable = max_abs(cv.as_ref()) <= tol.sqrt() * max_abs(sys.c()).max(f64::MIN_POSITIVE);
    let uncontrollable =
        max_abs(wb.as_ref()) <= tol.sqrt() * max_abs(sys.b()).max(f64::MIN_POSITIVE);
    if !(unobservable || uncontrollable) {
        return Ok((sys.clone(), 0));
    }
    // (W₀ᵀ V₀)⁻¹ W₀ᵀ B by an SVD solve (small r × r).
    let g = w0.transpose() * &v0;
    let (gu, gs, gv) = svd_full(g.as_ref(), "hidden zero modes: W₀ᵀV₀")?;
    if gs.last().copied().unwrap_or(0.0) <= 1e-8 * gs.first().copied().unwrap_or(1.0) {
        // A Jordan block at zero: no invariant complement to split along.
        return Ok((sys.clone(), 0));
    }
    let ginv = Mat::from_fn(r, r, |i, j| {
        (0..r).map(|l| gv[(i, l)] * gu[(j, l)] / gs[l]).sum::<f64>()
    });
    let proj_b = sys.b() - &v0 * (&ginv * &wb);
    let a_r = nb.transpose() * sys.a() * &nb;
    let b_r = nb.transpose() * &proj_b;
    let c_r = sys.c() * &nb;
    let reduced = StateSpace::new(a_r, b_r, c_r, sys.d().to_owned())?
        .with_inputs(sys.inputs().iter().cloned())?
        .with_outputs(sys.outputs().iter().cloned())?;
    Ok((reduced, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::freqresp::freqresp;
    use faer::linalg::solvers::DenseSolveCore;

    /// A stable second-order system plus two unobservable integrators (one driven, one
    /// not), mixed by a similarity: the reduced system has the same
    /// frequency response, no pole at zero and two states less.
    #[test]
    fn removes_hidden_integrators_and_keeps_the_response() {
        let a = Mat::from_fn(4, 4, |i, j| match (i, j) {
            (0, 1) => 1.0,
            (1, 0) => -4.0,
            (1, 1) => -0.4,
            _ => 0.0,
        });
        // state 2: an integrator driven by u, not seen; state 3: neither driven nor seen.
        let b = Mat::from_fn(4, 1, |i, _| [0.0, 1.0, 1.0, 0.0][i]);
        let c = Mat::from_fn(1, 4, |_, j| [1.0, 0.0, 0.0, 0.0][j]);
        let t = Mat::from_fn(4, 4, |i, j| {
            if i == j {
                2.0
            } else {
                ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.6
            }
        });
        let tinv = t.as_ref().partial_piv_lu().inverse();
        let sys = StateSpace::new(&tinv * &a * &t, &tinv * &b, &c * &t, Mat::zeros(1, 1)).unwrap();
        let (red, removed) = remove_hidden_zero_modes(&sys, 1e-10).unwrap();
        assert_eq!(removed, 2);
        assert_eq!(red.nstates(), 2);
        let w = [0.1, 1.0, 2.0, 10.0];
        let (f0, f1) = (freqresp(&sys, &w).unwrap(), freqresp(&red, &w).unwrap());
        for (x, y) in f0.iter().zip(&f1) {
            let (x, y) = (x[(0, 0)], y[(0, 0)]);
            assert!((x - y).norm() <= 1e-12 * x.norm(), "{x:?} vs {y:?}");
        }
        // The exact response: 1/(s² + 0.4 s + 4).
        let s = faer::c64::new(0.0, 1.0);
        let exact = (s * s + s * 0.4 + faer::c64::new(4.0, 0.0)).inv();
        assert!((f1[1][(0, 0)] - exact).norm() < 1e-12);
    }

    /// An integrator that is both seen and driven stays.
    #[test]
    fn keeps_a_visible_integrator() {
        let sys = StateSpace::new(
            Mat::zeros(1, 1),
            Mat::from_fn(1, 1, |_, _| 1.0),
            Mat::from_fn(1, 1, |_, _| 1.0),
            Mat::zeros(1, 1),
        )
        .unwrap();
        let sys2 = crate::interconnect::append(
            &sys,
            &StateSpace::new(
                Mat::from_fn(1, 1, |_, _| -1.0),
                Mat::from_fn(1, 1, |_, _| 1.0),
                Mat::from_fn(1, 1, |_, _| 1.0),
                Mat::zeros(1, 1),
            )
            .unwrap(),
        )
        .unwrap();
        let (red, removed) = remove_hidden_zero_modes(&sys2, 1e-10).unwrap();
        assert_eq!(removed, 0);
        assert_eq!(red.nstates(), 2);
    }

    /// A structurally hidden unstable pole stays (hiding it would certify an unstable loop);
    /// a structurally hidden stable one and an undriven integrator go.
    #[test]
    fn structural_removal_never_hides_an_unstable_pole() {
        let sys = |p: f64| {
            StateSpace::from_rows(
                &[vec![-1.0, 0.0, 0.0], vec![0.0, p, 0.0], vec![0.0, 0.0, 0.0]],
                &[vec![1.0], vec![0.0], vec![0.0]],
                &[vec![1.0, 1.0, 1.0]],
                &[vec![0.0]],
            )
            .expect("valid system")
        };
        let (red, removed) = remove_hidden_zero_modes(&sys(2.0), 1e-15).unwrap();
        assert_eq!(removed, 1, "only the integrator goes");
        let poles = crate::analysis::poles(&red).unwrap();
        assert!(
            poles.iter().any(|z| (z.re - 2.0).abs() < 1e-12),
            "{poles:?}"
        );
        let (red, removed) = remove_hidden_zero_modes(&sys(-2.0), 1e-15).unwrap();
        assert_eq!(removed, 2);
        assert_eq!(red.nstates(), 1);
        assert!((red.a()[(0, 0)] + 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_stable_structurally_hidden_oscillation_goes_an_unstable_one_stays() {
        // State 0 is seen; states 1, 2 form an oscillation ±j·0.0173 (damping `-sigma`) that
        // no input reaches.
        let sys = |sigma: f64| {
            StateSpace::from_rows(
                &[
                    vec![-1.0, 0.5, 0.0],
                    vec![0.0, -sigma, 0.0173],
                    vec![0.0, -0.0173, -sigma],
                ],
                &[vec![1.0], vec![0.0], vec![0.0]],
                &[vec![1.0, 1.0, 0.0]],
                &[vec![0.0]],
            )
            .expect("valid system")
        };
        let (red, removed) = remove_structurally_hidden(&sys(0.03), 1e-15).unwrap();
        assert_eq!((removed, red.nstates()), (2, 1));
        let s = faer::c64::new(0.0, 0.7);
        let (g0, g1) = (
            sys(0.03).eval(s).unwrap()[(0, 0)],
            red.eval(s).unwrap()[(0, 0)],
        );
        assert!((g0 - g1).norm() < 1e-15, "{g0} {g1}");
        let (_, removed) = remove_structurally_hidden(&sys(-0.03), 1e-15).unwrap();
        assert_eq!(removed, 0, "an unstable hidden mode is kept");
    }
}
