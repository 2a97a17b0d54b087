//! Structural analysis of a [`StateSpace`]: poles and stability ([`poles`](mod@poles)),
//! transmission zeros ([`zeros`](mod@zeros)), minimal realisation
//! ([`minreal`](mod@minreal)) and balanced realisation and truncation ([`balance`]),
//! plus the state-coordinate change [`similarity_transform`].
//!
//! Conventions shared by the submodules:
//! - Every reduction is orthogonal (SVD based); the only non-orthogonal transformations
//!   are the balancing one and an explicit [`similarity_transform`].
//! - Rank decisions compare singular values with an *absolute* threshold
//!   `tol_rel · ‖M‖_F`, where `M` is the whole matrix the reduction works on (the system
//!   pencil for zeros, `[A B]` or `[Aᵀ Cᵀ]` for the staircase). Each function documents its
//!   default `tol_rel`; a caller may pass its own (`Option<f64>`, `None` = default).
//! - Results keep the input and output names of the system; the states of a transformed or
//!   reduced system get the generic names `x1..xk` (a new state is a mix of the old ones).
//!   [`minreal()`] returns the system unchanged (names included) when it removes nothing.
//! - Systems should be reasonably scaled (see [`crate::scaling`]) before rank decisions.

pub mod balance;
pub mod hidden;
pub mod minreal;
pub mod poles;
pub mod zeros;

pub use balance::{balreal, balred, hankel_singular_values};
pub use hidden::{remove_hidden_zero_modes, remove_structurally_hidden};
pub use minreal::{minreal, minreal_default_tol, sminreal};
pub use poles::{ModalInfo, is_stable, modal_info, poles, spectral_abscissa};
pub use zeros::{zeros, zeros_default_tol};

use faer::{Mat, MatRef, c64};

use crate::{LtiError, StateSpace};

/// The system in the coordinates `x = T z`: `(T⁻¹ A T, T⁻¹ B, C T, D)`.
///
/// Input and output names are kept; the new states are named `x1..xn`. Fails with
/// [`LtiError::DimensionMismatch`] when `T` is not `n × n` and with [`LtiError::Singular`]
/// when `T` is numerically singular (reciprocal 2-norm condition number ≤ `n · ε`).
pub fn similarity_transform(sys: &StateSpace, t: MatRef<'_, f64>) -> Result<StateSpace, LtiError> {
    use faer::linalg::solvers::Solve;
    let n = sys.nstates();
    if t.nrows() != n || t.ncols() != n {
        return Err(LtiError::DimensionMismatch {
            context: "similarity_transform: T".into(),
            expected: format!("{n} × {n} (states × states)"),
            found: format!("{} × {}", t.nrows(), t.ncols()),
        });
    }
    check_finite(t, "similarity_transform: T")?;
    if n == 0 {
        return Ok(sys.clone());
    }
    let s = singular_values(t, "similarity_transform: SVD of T")?;
    let (smax, smin) = (s[0], s[n - 1]);
    if smin <= n as f64 * f64::EPSILON * smax {
        return Err(LtiError::Singular {
            context: "similarity_transform".into(),
            detail: format!("T is numerically singular (σ_min = {smin:e}, σ_max = {smax:e})"),
        });
    }
    let lu = t.partial_piv_lu();
    let at = sys.a() * t;
    let a = lu.solve(&at);
    let b = lu.solve(sys.b());
    let c = sys.c() * t;
    rebuild(sys, a, b, c, sys.d().to_owned())
}

/// A new system with the names of the inputs and outputs of `like` and generic states.
pub(crate) fn rebuild(
    like: &StateSpace,
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
) -> Result<StateSpace, LtiError> {
    StateSpace::new(a, b, c, d)?
        .with_inputs(like.inputs().iter().cloned())?
        .with_outputs(like.outputs().iter().cloned())
}

pub(crate) fn check_finite(m: MatRef<'_, f64>, context: &str) -> Result<(), LtiError> {
    let finite = (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()));
    if finite {
        Ok(())
    } else {
        Err(LtiError::NonFinite {
            context: context.to_string(),
        })
    }
}

/// `(U, s, V)` of a full SVD.
pub(crate) type SvdParts = (Mat<f64>, Vec<f64>, Mat<f64>);

/// Full SVD `M = U diag(s) Vᵀ` (`U` is `r × r`, `V` is `c × c`, `s` nonincreasing), also
/// for matrices with a zero dimension.
pub(crate) fn svd_full(m: MatRef<'_, f64>, context: &str) -> Result<SvdParts, LtiError> {
    let (r, c) = (m.nrows(), m.ncols());
    if r == 0 || c == 0 {
        return Ok((Mat::identity(r, r), Vec::new(), Mat::identity(c, c)));
    }
    let svd = m.svd().map_err(|e| LtiError::Decomposition {
        algorithm: format!("SVD ({context})"),
        detail: format!("{e:?}"),
    })?;
    let s = svd.S().column_vector().iter().copied().collect();
    Ok((svd.U().to_owned(), s, svd.V().to_owned()))
}

/// Singular values, nonincreasing (empty for a matrix with a zero dimension).
pub(crate) fn singular_values(m: MatRef<'_, f64>, context: &str) -> Result<Vec<f64>, LtiError> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Ok(Vec::new());
    }
    m.singular_values().map_err(|e| LtiError::Decomposition {
        algorithm: format!("SVD ({context})"),
        detail: format!("{e:?}"),
    })
}

/// Number of singular values strictly above the absolute threshold `tol_abs`.
pub(crate) fn numerical_rank(s: &[f64], tol_abs: f64) -> usize {
    s.iter().take_while(|&&x| x > tol_abs).count()
}

/// Eigenvalues of a real square matrix (complex pairs are exact conjugates).
pub(crate) fn eigenvalues(a: MatRef<'_, f64>, context: &str) -> Result<Vec<c64>, LtiError> {
    crate::eig::real_eigenvalues(a, context)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn similarity_transform_keeps_response_and_names() {
        let sys = StateSpace::from_rows(
            &[vec![-1.0, 2.0], vec![0.0, -3.0]],
            &[vec![1.0], vec![1.0]],
            &[vec![1.0, 0.5]],
            &[vec![0.25]],
        )
        .and_then(|s| s.with_inputs(["torque"]))
        .and_then(|s| s.with_outputs(["angle"]))
        .expect("valid test system");
        let t = Mat::from_fn(2, 2, |i, j| [[2.0, 1.0], [0.5, 3.0]][i][j]);
        let st = similarity_transform(&sys, t.as_ref()).expect("T is invertible");
        assert_eq!(st.inputs(), sys.inputs());
        assert_eq!(st.outputs(), sys.outputs());
        for w in [0.0, 0.3, 2.0, 10.0] {
            let s = c64::new(0.0, w);
            let g0 = sys.eval(s).expect("not a pole");
            let g1 = st.eval(s).expect("not a pole");
            assert!((g0[(0, 0)] - g1[(0, 0)]).norm() < 1e-13 * g0[(0, 0)].norm().max(1.0));
        }
        let sing = Mat::from_fn(2, 2, |i, _| i as f64);
        assert!(matches!(
            similarity_transform(&sys, sing.as_ref()),
            Err(LtiError::Singular { .. })
        ));
        let wrong = Mat::<f64>::identity(3, 3);
        assert!(matches!(
            similarity_transform(&sys, wrong.as_ref()),
            Err(LtiError::DimensionMismatch { .. })
        ));
    }
}
