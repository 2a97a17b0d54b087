//! The eigenvalues of dense general matrices: the one route every module takes to faer's
//! QR algorithm.
//!
//! faer 0.24.4's blocked multishift QR (used from dimension 75 up) loops without end on
//! some matrices, inside its aggressive early deflation: a 141 × 141 FIREBall closed loop
//! (`tests/data/faer_aed_hang_141.txt`) never returns. Its unblocked Francis double-shift
//! QR solves the same matrix in 8 ms, stops after `30 · max(10, n)` iterations with an
//! error if it does not converge, and was only 15 % slower than the blocked code on the
//! 282 × 282 Hamiltonians of the same tuning. So the unblocked code is used at every size.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors, EvdParams};
use faer::{Auto, Mat, MatRef, Spec, c64};

use crate::LtiError;

/// faer's eigenvalue parameters with the blocked Schur code switched off.
fn params<T: faer::traits::ComplexField>() -> Spec<EvdParams, T> {
    let mut p: EvdParams = <EvdParams as Auto<T>>::auto();
    p.schur.blocking_threshold = usize::MAX;
    p.into()
}

fn decomposition(context: &str, e: evd::EvdError) -> LtiError {
    LtiError::Decomposition {
        algorithm: format!("eigenvalues ({context})"),
        detail: format!("{e:?}"),
    }
}

/// `(Re λ, Im λ, U)` of [`real_evd`].
type RealEvd = (Vec<f64>, Vec<f64>, Mat<f64>);

/// faer's real eigendecomposition: `(Re λ, Im λ)` in Schur order, and the real right
/// eigenvector matrix when `vectors` (a pair `a ± bj` stored as columns `u_k`, `u_{k+1}`
/// of the vectors `u_k ± j u_{k+1}`). `None` for an empty matrix.
fn real_evd(a: MatRef<'_, f64>, vectors: bool, context: &str) -> Result<Option<RealEvd>, LtiError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(None);
    }
    if !a.is_all_finite() {
        return Err(LtiError::NonFinite {
            context: format!("eigenvalues ({context})"),
        });
    }
    let par = faer::get_global_parallelism();
    let mut re = faer::diag::Diag::<f64>::zeros(n);
    let mut im = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(if vectors { n } else { 0 }, if vectors { n } else { 0 });
    let spec = params::<f64>();
    let want = if vectors {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let req = evd::evd_scratch::<f64>(n, ComputeEigenvectors::No, want, par, spec);
    let mut buf = MemBuffer::new(req);
    evd::evd_real(
        a,
        re.as_mut(),
        im.as_mut(),
        None,
        vectors.then(|| u.as_mut()),
        par,
        MemStack::new(&mut buf),
        spec,
    )
    .map_err(|e| decomposition(context, e))?;
    let re: Vec<f64> = re.column_vector().iter().copied().collect();
    let im: Vec<f64> = im.column_vector().iter().copied().collect();
    Ok(Some((re, im, u)))
}

/// Eigenvalues of a real square matrix, in the order of its real Schur form (complex
/// pairs are exact conjugates). `context` names the matrix in the error.
///
/// `A` is first balanced by a diagonal similarity of powers of two (exact; LAPACK `dgebal`'s
/// scaling, which `dgeev` and MATLAB's `eig` apply by default): a realisation whose states
/// differ in scale by decades has eigenvalues far more sensitive to rounding than the
/// balanced one (a closed loop with 1e11 next to 1e-6 put a pole at 575 rad/s in the wrong
/// half-plane by 0.3 without it).
pub fn real_eigenvalues(a: MatRef<'_, f64>, context: &str) -> Result<Vec<c64>, LtiError> {
    let a = balanced(a);
    Ok(real_evd(a.as_ref(), false, context)?
        .map(|(re, im, _)| re.iter().zip(&im).map(|(&r, &i)| c64::new(r, i)).collect())
        .unwrap_or_default())
}

/// `T⁻¹ A T` for the diagonal `T` of powers of two that makes each row's off-diagonal
/// 1-norm close to its column's ([`crate::scaling::balancing_scale`] of `A` alone, LAPACK
/// `dgebal`'s scaling without the permutations): same eigenvalues, exactly.
fn balanced(a: MatRef<'_, f64>) -> Mat<f64> {
    let n = a.nrows();
    let none = Mat::<f64>::zeros(n, 0);
    match crate::scaling::balancing_scale(a, none.as_ref(), none.transpose()) {
        Ok(t) => Mat::from_fn(n, n, |i, j| a[(i, j)] * t[j] / t[i]),
        Err(_) => a.to_owned(),
    }
}

/// Eigenvalues and right eigenvectors of a real square matrix: `(λ, V)` with
/// `A V[:, k] = λ_k V[:, k]` (complex; a conjugate pair has conjugate vectors, each of unit
/// 2-norm as faer normalises them). `context` names the matrix in the error.
pub fn real_eigen(a: MatRef<'_, f64>, context: &str) -> Result<(Vec<c64>, Mat<c64>), LtiError> {
    let Some((re, im, u)) = real_evd(a, true, context)? else {
        return Ok((Vec::new(), Mat::zeros(0, 0)));
    };
    let n = re.len();
    let mut values = vec![c64::new(0.0, 0.0); n];
    let mut v = Mat::<c64>::zeros(n, n);
    let mut k = 0;
    while k < n {
        let (r, i) = (re[k], im[k]);
        if i == 0.0 || k + 1 == n {
            values[k] = c64::new(r, i);
            for row in 0..n {
                v[(row, k)] = c64::new(u[(row, k)], 0.0);
            }
            k += 1;
        } else {
            values[k] = c64::new(r, i);
            values[k + 1] = c64::new(r, -i);
            for row in 0..n {
                v[(row, k)] = c64::new(u[(row, k)], u[(row, k + 1)]);
                v[(row, k + 1)] = c64::new(u[(row, k)], -u[(row, k + 1)]);
            }
            k += 2;
        }
    }
    Ok((values, v))
}

/// One eigenvalue `λ` of a real square matrix `A` with its right eigenvector `x`
/// (`A x = λ x`), its left eigenvector `w` (`wᵀ A = λ wᵀ`: the eigenvector of `Aᵀ` whose
/// eigenvalue is nearest `λ`) and `wᵀ x`, near zero for a defective eigenvalue. So
/// `∂λ = wᵀ ∂A x / (wᵀ x)`.
#[derive(Debug, Clone)]
pub struct EigenTriple {
    /// The eigenvalue `λ`.
    pub value: c64,
    /// The right eigenvector `x`.
    pub right: faer::Col<c64>,
    /// The left eigenvector `w`.
    pub left: faer::Col<c64>,
    /// `wᵀ x` (no conjugation).
    pub dot: c64,
}

/// The eigenvalue of `a` that `pick` chooses from all of them (by index, from
/// [`real_eigenvalues`]; `None`: none), as an [`EigenTriple`]. `context` names the matrix
/// in the error.
///
/// The eigenvectors come from two steps of inverse iteration with one complex LU
/// factorisation of `A − λI` (its solves and its transposed solves), accepted when both
/// residuals `‖A x − λ x‖`, `‖Aᵀ w − λ w‖` are below `10⁻¹⁰ ‖A‖_F` for unit vectors
/// (3.9 ms on a 157-state closed loop, of which 3.1 ms for the eigenvalues). The fallback
/// is the two full eigendecompositions with vectors, of `A` and of `Aᵀ` (13.4 ms there).
pub fn eigen_triple(
    a: MatRef<'_, f64>,
    context: &str,
    pick: impl FnOnce(&[c64]) -> Option<usize>,
) -> Result<Option<EigenTriple>, LtiError> {
    let s = real_eigenvalues(a, context)?;
    let Some(k) = pick(&s) else {
        return Ok(None);
    };
    let value = s[k];
    if let Some(t) = inverse_iteration(a, value) {
        return Ok(Some(t));
    }
    decomposition_triple(a, context, value)
}

/// The nearest eigenvalue to `value` of `a` with its vectors, from the full
/// eigendecompositions of `A` and `Aᵀ`.
fn decomposition_triple(
    a: MatRef<'_, f64>,
    context: &str,
    value: c64,
) -> Result<Option<EigenTriple>, LtiError> {
    let nearest = |s: &[c64]| {
        (0..s.len()).min_by(|&i, &j| (s[i] - value).norm().total_cmp(&(s[j] - value).norm()))
    };
    let (s, u) = real_eigen(a, context)?;
    let Some(k) = nearest(&s) else {
        return Ok(None);
    };
    let (st, ut) = real_eigen(a.transpose(), context)?;
    let Some(kt) = nearest(&st) else {
        return Ok(None);
    };
    let (right, left) = (u.col(k).to_owned(), ut.col(kt).to_owned());
    let dot = (0..right.nrows()).map(|i| left[i] * right[i]).sum();
    Ok(Some(EigenTriple {
        value: s[k],
        right,
        left,
        dot,
    }))
}

/// Right and left eigenvectors of `a` for its (computed) eigenvalue `value` by inverse
/// iteration ([`eigen_triple`]); `None` when a solve is not finite or a residual is too
/// large.
fn inverse_iteration(a: MatRef<'_, f64>, value: c64) -> Option<EigenTriple> {
    use faer::linalg::solvers::Solve;
    let n = a.nrows();
    let scale = a.norm_l2();
    if n == 0 || !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let shifted = Mat::<c64>::from_fn(n, n, |i, j| {
        let v = c64::new(a[(i, j)], 0.0);
        if i == j { v - value } else { v }
    });
    let lu = shifted.partial_piv_lu();
    // A start vector with no special structure, so that it has a component along the
    // wanted eigenvector.
    let start = Mat::<c64>::from_fn(n, 1, |i, _| {
        c64::new(1.0 + ((i * 7919) % 17) as f64 / 17.0, 0.0)
    });
    let unit = |mut v: Mat<c64>| -> Option<Mat<c64>> {
        let norm = v.norm_l2();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        v *= faer::Scale(c64::new(1.0 / norm, 0.0));
        Some(v)
    };
    let (mut x, mut w) = (start.clone(), start);
    for _ in 0..2 {
        x = unit(lu.solve(&x))?;
        w = unit(lu.solve_transpose(&w))?;
    }
    let residual = |m: MatRef<'_, f64>, v: &Mat<c64>| -> f64 {
        (0..n)
            .map(|i| {
                let av: c64 = (0..n).map(|j| v[(j, 0)] * m[(i, j)]).sum();
                (av - value * v[(i, 0)]).norm_sqr()
            })
            .sum::<f64>()
            .sqrt()
    };
    let tol = 1e-10 * scale;
    if residual(a, &x) > tol || residual(a.transpose(), &w) > tol {
        return None;
    }
    let right = x.col(0).to_owned();
    let left = w.col(0).to_owned();
    let dot = (0..n).map(|i| left[i] * right[i]).sum();
    Some(EigenTriple {
        value,
        right,
        left,
        dot,
    })
}

/// Eigenvalues of a complex square matrix. `context` names the matrix in the error.
pub fn complex_eigenvalues(a: MatRef<'_, c64>, context: &str) -> Result<Vec<c64>, LtiError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    if !a.is_all_finite() {
        return Err(LtiError::NonFinite {
            context: format!("eigenvalues ({context})"),
        });
    }
    let par = faer::get_global_parallelism();
    let mut s = faer::diag::Diag::<c64>::zeros(n);
    let spec = params::<c64>();
    let req = evd::evd_scratch::<c64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::No,
        par,
        spec,
    );
    let mut buf = MemBuffer::new(req);
    evd::evd_cplx(
        a,
        s.as_mut(),
        None,
        None,
        par,
        MemStack::new(&mut buf),
        spec,
    )
    .map_err(|e| decomposition(context, e))?;
    Ok(s.column_vector().iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn real_and_complex_agree_with_closed_forms() {
        // Rotation-plus-decay blocks: eigenvalues −1 ± 2j and −3.
        let a = Mat::<f64>::from_fn(3, 3, |i, j| {
            [[-1.0, 2.0, 0.0], [-2.0, -1.0, 0.0], [0.0, 0.0, -3.0]][i][j]
        });
        let mut e = real_eigenvalues(a.as_ref(), "test").unwrap();
        e.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
        let want = [
            c64::new(-3.0, 0.0),
            c64::new(-1.0, -2.0),
            c64::new(-1.0, 2.0),
        ];
        for (z, w) in e.iter().zip(want) {
            assert!((z - w).norm() < 1e-12, "{z:?} vs {w:?}");
        }
        let ac = Mat::<c64>::from_fn(2, 2, |i, j| {
            [
                [c64::new(1.0, 1.0), c64::new(0.0, 0.0)],
                [c64::new(5.0, 0.0), c64::new(-2.0, 0.5)],
            ][i][j]
        });
        let mut ec = complex_eigenvalues(ac.as_ref(), "test").unwrap();
        ec.sort_by(|x, y| x.re.total_cmp(&y.re));
        assert!((ec[0] - c64::new(-2.0, 0.5)).norm() < 1e-12);
        assert!((ec[1] - c64::new(1.0, 1.0)).norm() < 1e-12);
    }

    /// The companion matrix of `Π (s − λ_k)`, its states scaled by powers of two from
    /// `2^-40` to `2^40` (an exact similarity): balancing recovers the eigenvalues to the
    /// accuracy of the unscaled matrix.
    #[test]
    fn badly_scaled_matrix_is_balanced_first() {
        let lam = [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0];
        let n = lam.len();
        // Monic polynomial coefficients, descending.
        let mut p = vec![1.0];
        for &l in &lam {
            let mut q = vec![0.0; p.len() + 1];
            for (i, &c) in p.iter().enumerate() {
                q[i] += c;
                q[i + 1] -= c * l;
            }
            p = q;
        }
        let companion = Mat::from_fn(n, n, |i, j| {
            if i == 0 {
                -p[j + 1]
            } else if j + 1 == i {
                1.0
            } else {
                0.0
            }
        });
        let t: Vec<f64> = (0..n).map(|i| 2f64.powi(16 * i as i32 - 40)).collect();
        let scaled = Mat::from_fn(n, n, |i, j| companion[(i, j)] * t[j] / t[i]);
        let mut want = real_eigenvalues(companion.as_ref(), "companion").unwrap();
        let mut got = real_eigenvalues(scaled.as_ref(), "scaled").unwrap();
        let key = |z: &c64| z.re;
        want.sort_by(|a, b| key(a).total_cmp(&key(b)));
        got.sort_by(|a, b| key(a).total_cmp(&key(b)));
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).norm() <= 1e-9 * w.norm(), "{g} vs {w}");
        }
    }

    #[test]
    fn eigenvectors_satisfy_the_eigen_equation() {
        let a = Mat::<f64>::from_fn(4, 4, |i, j| {
            [
                [-1.0, 2.0, 0.3, 0.0],
                [-2.0, -1.0, 0.0, 0.7],
                [0.1, 0.0, -3.0, 1.0],
                [0.0, 0.4, -1.0, -3.5],
            ][i][j]
        });
        let (l, v) = real_eigen(a.as_ref(), "test").unwrap();
        let ac = Mat::<c64>::from_fn(4, 4, |i, j| c64::new(a[(i, j)], 0.0));
        for k in 0..4 {
            let av = &ac * v.col(k);
            let res: f64 = (0..4).map(|i| (av[i] - l[k] * v[(i, k)]).norm()).sum();
            assert!(res < 1e-12, "eigenpair {k}: residual {res}");
            assert!(v.col(k).norm_l2() > 0.5);
        }
    }

    /// The triple of inverse iteration against the full decompositions, and the eigenvalue
    /// derivative `wᵀ E x / wᵀ x` it gives against a central difference of the eigenvalues
    /// of `A + h E`.
    #[test]
    fn inverse_iteration_gives_the_eigenvalue_derivative() {
        let n = 12;
        let a = Mat::<f64>::from_fn(n, n, |i, j| {
            let x = ((i * 31 + j * 17) % 23) as f64 / 23.0 - 0.5;
            if i == j { x - 2.0 + 0.3 * i as f64 } else { x }
        });
        let e = Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 11) % 7) as f64 / 7.0 - 0.4);
        // The rightmost eigenvalue, then the one of largest imaginary part (complex).
        for by_imag in [false, true] {
            let key = |z: &c64| if by_imag { z.im } else { z.re };
            let pick = |s: &[c64]| (0..s.len()).max_by(|&i, &j| key(&s[i]).total_cmp(&key(&s[j])));
            let t = eigen_triple(a.as_ref(), "test", pick).unwrap().unwrap();
            assert!(!by_imag || t.value.im > 0.1, "{}", t.value);
            let full = decomposition_triple(a.as_ref(), "test", t.value)
                .unwrap()
                .unwrap();
            assert!(inverse_iteration(a.as_ref(), t.value).is_some());
            let deriv = |t: &EigenTriple| -> c64 {
                let mut s = c64::new(0.0, 0.0);
                for i in 0..n {
                    for j in 0..n {
                        s += t.left[i] * t.right[j] * e[(i, j)];
                    }
                }
                s / t.dot
            };
            let h = 1e-6;
            let value_at = |sign: f64| -> c64 {
                let m = Mat::from_fn(n, n, |i, j| a[(i, j)] + sign * h * e[(i, j)]);
                let s = real_eigenvalues(m.as_ref(), "test").unwrap();
                s[(0..s.len())
                    .min_by(|&i, &j| (s[i] - t.value).norm().total_cmp(&(s[j] - t.value).norm()))
                    .unwrap()]
            };
            let fd = (value_at(1.0) - value_at(-1.0)) / (2.0 * h);
            let (di, df) = (deriv(&t), deriv(&full));
            assert!((di - fd).norm() <= 1e-6 * (1.0 + fd.norm()), "{di} vs {fd}");
            assert!((di - df).norm() <= 1e-9 * (1.0 + df.norm()), "{di} vs {df}");
        }
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let mut a = Mat::<f64>::identity(3, 3);
        a[(1, 2)] = f64::NAN;
        assert!(matches!(
            real_eigenvalues(a.as_ref(), "test"),
            Err(LtiError::NonFinite { .. })
        ));
    }
}
