//! Invariant (transmission) zeros of a [`StateSpace`], square or not.
//!
//! The zeros are the finite `λ` where the system pencil
//! `S(λ) = [A − λI, B; C, D]` loses rank below its normal rank. Method (after
//! Emami-Naeini & Van Dooren, Automatica 18, 1982): orthogonal deflations remove the
//! structure that carries no finite zero until `D` is square and invertible, then the
//! zeros are the generalized eigenvalues of an `n_r × n_r` regular pencil.
//!
//! 1. *Row deflation* (`deflate_rows`): compress the rows of `D` by an SVD; the output
//!    rows with a zero `D` part, `C₂ x`, are compressed too, `C₂ V = [0, C₂₂]` with `C₂₂` of
//!    full column rank `ν`. In the coordinates `V`, the `ν` states seen by `C₂₂` are
//!    eliminated (a unimodular row operation on the pencil, never formed): the reduced
//!    system has `n − ν` states, the rows `[A₂₁, B₂]` become outputs. Repeat until `D` has
//!    full row rank.
//! 2. The same on the dual system `(Aᵀ, Cᵀ, Bᵀ, Dᵀ)`: afterwards `D` is square and
//!    invertible (row rank is preserved by the dual deflation).
//! 3. Compress the columns of `[C D] W = [0, D_f]` (SVD, `W` orthogonal); with
//!    `[A B] W = [A_f, ∗]` and `[I 0] W = [E_f, ∗]`, the zeros are the generalized
//!    eigenvalues of `(A_f, E_f)` (faer QZ). Eigenvalues with `|β| ≤ n_r ε ‖E_f‖_F` are
//!    infinite and dropped.
//!
//! Tolerance: every rank decision counts singular values above
//! `tol_rel · ‖[A B; C D]‖_F`, with `tol_rel = 10 (n + max(m, p)) ε` by default.
//!
//! The result contains the *invariant* zeros: for a non-minimal system they include the
//! decoupling zeros (uncontrollable or unobservable modes); apply
//! [`minreal`](fn@crate::analysis::minreal) first to get the transmission zeros only. Zeros are sorted
//! like poles (increasing `|λ|`, then `Im λ`).

use faer::diag::Diag;
use faer::{Mat, Par, c64};

use super::poles::by_frequency;
use super::{numerical_rank, svd_full};
use crate::{LtiError, StateSpace};

/// `(A, B, C, D)` as plain matrices while they are being deflated.
struct Quad {
    a: Mat<f64>,
    b: Mat<f64>,
    c: Mat<f64>,
    d: Mat<f64>,
}

impl Quad {
    fn dual(self) -> Self {
        Self {
            a: self.a.transpose().to_owned(),
            b: self.c.transpose().to_owned(),
            c: self.b.transpose().to_owned(),
            d: self.d.transpose().to_owned(),
        }
    }
}

fn vstack(top: faer::MatRef<'_, f64>, bottom: faer::MatRef<'_, f64>) -> Mat<f64> {
    let (r1, r2, c) = (top.nrows(), bottom.nrows(), top.ncols());
    debug_assert_eq!(c, bottom.ncols(), "vstack: equal column counts");
    Mat::from_fn(r1 + r2, c, |i, j| {
        if i < r1 {
            top[(i, j)]
        } else {
            bottom[(i - r1, j)]
        }
    })
}

fn hstack(left: faer::MatRef<'_, f64>, right: faer::MatRef<'_, f64>) -> Mat<f64> {
    vstack(left.transpose(), right.transpose())
        .transpose()
        .to_owned()
}

/// Step 1 of the module doc: deflates until `D` has full row rank, keeping the finite
/// zeros of the pencil.
fn deflate_rows(mut s: Quad, tol_abs: f64) -> Result<Quad, LtiError> {
    loop {
        let n = s.a.nrows();
        let p = s.c.nrows();
        if p == 0 {
            return Ok(s);
        }
        let (u, sv, _) = svd_full(s.d.as_ref(), "zeros: row compression of D")?;
        let rho = numerical_rank(&sv, tol_abs);
        if rho == p {
            return Ok(s);
        }
        let c = u.transpose() * &s.c;
        let d = u.transpose() * &s.d;
        let (c1, d1) = (c.subrows(0, rho), d.subrows(0, rho));
        let (_, sv2, v2) = svd_full(c.subrows(rho, p - rho), "zeros: compression of C₂")?;
        let nu = numerical_rank(&sv2, tol_abs);
        if nu == 0 {
            // The rows [C₂, D₂] are zero: they do not change the rank of the pencil.
            s.c = c1.to_owned();
            s.d = d1.to_owned();
            return Ok(s);
        }
        // T = [null space of C₂, dominant right singular vectors]: C₂ T = [0, C₂₂].
        let k = n - nu;
        let t = Mat::from_fn(n, n, |i, j| {
            if j < k {
                v2[(i, nu + j)]
            } else {
                v2[(i, j - k)]
            }
        });
        let at = t.transpose() * &s.a * &t;
        let bt = t.transpose() * &s.b;
        let c1t = c1 * &t;
        s = Quad {
            a: at.submatrix(0, 0, k, k).to_owned(),
            b: bt.subrows(0, k).to_owned(),
            c: vstack(at.submatrix(k, 0, nu, k), c1t.subcols(0, k)),
            d: vstack(bt.subrows(k, nu), d1),
        };
    }
}

/// The generalized eigenvalues `αᵢ / βᵢ` of a real square pencil `(A, E)`, as `(α, β)`
/// (real QZ, no eigenvectors: faer 0.24's `generalized_eigen` always computes
/// eigenvectors, and its workspace for them is too small, a panic).
fn generalized_eigenvalues(
    mut a: Mat<f64>,
    mut e: Mat<f64>,
) -> Result<(Vec<c64>, Vec<f64>), LtiError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::ComputeEigenvectors;
    use faer::linalg::gevd::{gevd_real, gevd_scratch};
    let n = a.nrows();
    let (mut re, mut im, mut beta) = (Diag::zeros(n), Diag::zeros(n), Diag::zeros(n));
    let no = ComputeEigenvectors::No;
    let scratch = gevd_scratch::<f64>(n, no, no, Par::Seq, Default::default());
    gevd_real(
        a.as_mut(),
        e.as_mut(),
        re.as_mut(),
        im.as_mut(),
        beta.as_mut(),
        None,
        None,
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .map_err(|err| LtiError::Decomposition {
        algorithm: "QZ (zeros)".into(),
        detail: format!("{err:?}"),
    })?;
    let (re, im, beta) = (re.column_vector(), im.column_vector(), beta.column_vector());
    // A complex pair occupies (k, k + 1) with Im > 0 first. faer 0.24's real QZ returns a
    // β for the second member that does not match its α (LAPACK's DHGEQZ sets BETA(ILAST)
    // = B2A, faer B1A), so the second member is taken as the conjugate of the first.
    let (mut alpha, mut betas) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut k = 0;
    while k < n {
        let first = c64::new(re[k], im[k]);
        alpha.push(first);
        betas.push(beta[k]);
        if im[k] != 0.0 && k + 1 < n {
            alpha.push(first.conj());
            betas.push(beta[k]);
            k += 2;
        } else {
            k += 1;
        }
    }
    Ok((alpha, betas))
}

/// The default relative rank tolerance of [`zeros`] for a system with `n` states,
/// `m` inputs and `p` outputs: `10 (n + max(m, p)) ε`.
pub fn zeros_default_tol(n: usize, m: usize, p: usize) -> f64 {
    10.0 * (n + m.max(p)) as f64 * f64::EPSILON
}

/// The invariant zeros of `sys` (see the module doc), sorted by increasing `|λ|`.
///
/// `tol` is the relative rank tolerance (`None`: [`zeros_default_tol`]); it must be finite
/// and nonnegative. A system without states has no finite zeros.
pub fn zeros(sys: &StateSpace, tol: Option<f64>) -> Result<Vec<c64>, LtiError> {
    let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    let tol_rel = match tol {
        None => zeros_default_tol(n, m, p),
        Some(t) if t.is_finite() && t >= 0.0 => t,
        Some(t) => {
            return Err(LtiError::InvalidArgument(format!(
                "zeros: the rank tolerance must be finite and nonnegative, got {t}"
            )));
        }
    };
    if n == 0 {
        return Ok(Vec::new());
    }
    let norm = [sys.a(), sys.b(), sys.c(), sys.d()]
        .iter()
        .map(|x| x.norm_l2().powi(2))
        .sum::<f64>()
        .sqrt();
    let tol_abs = tol_rel * norm;
    let quad = Quad {
        a: sys.a().to_owned(),
        b: sys.b().to_owned(),
        c: sys.c().to_owned(),
        d: sys.d().to_owned(),
    };
    let r = deflate_rows(quad, tol_abs)?;
    let r = deflate_rows(r.dual(), tol_abs)?.dual();
    let (nr, mr, pr) = (r.a.nrows(), r.b.ncols(), r.c.nrows());
    if nr == 0 {
        return Ok(Vec::new());
    }
    if mr != pr {
        return Err(LtiError::Decomposition {
            algorithm: "zeros: pencil deflation".into(),
            detail: format!(
                "inconsistent rank decisions: reduced D is {pr} × {mr}, not square \
                 (try another tolerance than {tol_rel:e})"
            ),
        });
    }
    // Step 3: [C D] has rank pr (D is invertible), so the last nr right singular vectors
    // span its null space: they are the first block column of W in the module doc.
    let (_, _, w) = svd_full(hstack(r.c.as_ref(), r.d.as_ref()).as_ref(), "zeros: [C D]")?;
    let null = Mat::from_fn(nr + mr, nr, |i, j| w[(i, pr + j)]);
    let af = hstack(r.a.as_ref(), r.b.as_ref()) * &null;
    let ef = null.subrows(0, nr).to_owned();
    let (alpha, beta) = generalized_eigenvalues(af, ef.clone())?;
    let beta_tol = nr as f64 * f64::EPSILON * ef.norm_l2();
    let mut z: Vec<c64> = alpha
        .into_iter()
        .zip(beta)
        .filter(|&(_, b)| b.abs() > beta_tol)
        .map(|(a, b)| a / b)
        .filter(|z| z.re.is_finite() && z.im.is_finite())
        .collect();
    z.sort_by(by_frequency);
    Ok(z)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Controllable canonical form of `num(s) / den(s)`, coefficients in increasing powers,
    /// `den` monic of degree `n`, `num` of degree `< n`, plus a feedthrough `d`.
    fn companion(num: &[f64], den: &[f64], d: f64) -> StateSpace {
        let n = den.len() - 1;
        let a = Mat::from_fn(n, n, |i, j| {
            if i + 1 == n {
                -den[j]
            } else if j == i + 1 {
                1.0
            } else {
                0.0
            }
        });
        let b = Mat::from_fn(n, 1, |i, _| if i + 1 == n { 1.0 } else { 0.0 });
        let c = Mat::from_fn(1, n, |_, j| num.get(j).copied().unwrap_or(0.0));
        StateSpace::new(a, b, c, Mat::from_fn(1, 1, |_, _| d)).expect("valid companion form")
    }

    fn assert_zeros(got: &[c64], expected: &[c64], tol: f64) {
        assert_eq!(
            got.len(),
            expected.len(),
            "got {got:?}, expected {expected:?}"
        );
        let mut left: Vec<c64> = expected.to_vec();
        for z in got {
            let (k, dist) = left
                .iter()
                .enumerate()
                .map(|(k, e)| (k, (*e - *z).norm()))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .expect("as many expected zeros as computed ones");
            assert!(dist <= tol, "zero {z:?} is not among {expected:?}");
            left.remove(k);
        }
    }

    fn re(x: f64) -> c64 {
        c64::new(x, 0.0)
    }

    #[test]
    fn siso_companion_zeros() {
        // (s + 1)(s − 3) / ((s + 2)(s + 4)(s + 5)), den = s³ + 11 s² + 38 s + 40.
        let g = companion(&[-3.0, -2.0, 1.0], &[40.0, 38.0, 11.0, 1.0], 0.0);
        assert_zeros(
            &zeros(&g, None).expect("zeros"),
            &[re(-1.0), re(3.0)],
            1e-12,
        );
        // Complex pair s² + 2 s + 5 (zeros −1 ± 2i) over (s + 1)⁴; relative degree 2.
        let g = companion(&[5.0, 2.0, 1.0], &[1.0, 4.0, 6.0, 4.0, 1.0], 0.0);
        let z = zeros(&g, None).expect("zeros");
        assert_zeros(&z, &[c64::new(-1.0, -2.0), c64::new(-1.0, 2.0)], 1e-11);
        assert!(z[0].im < 0.0, "sorted with negative imaginary part first");
        // Biproper: (s + 2)/(s + 1) = 1 + 1/(s + 1).
        let g = companion(&[1.0], &[1.0, 1.0], 1.0);
        assert_zeros(&zeros(&g, None).expect("zeros"), &[re(-2.0)], 1e-14);
        // No zeros: 1 / (s + 1)³.
        let g = companion(&[1.0], &[1.0, 3.0, 3.0, 1.0], 0.0);
        assert_eq!(zeros(&g, None), Ok(Vec::new()));
    }

    #[test]
    fn zeros_at_the_origin() {
        // s / (s + 1)², and s² / ((s + 1)(s + 2)(s + 3)).
        let g = companion(&[0.0, 1.0], &[1.0, 2.0, 1.0], 0.0);
        assert_zeros(&zeros(&g, None).expect("zeros"), &[re(0.0)], 1e-13);
        let g = companion(&[0.0, 0.0, 1.0], &[6.0, 11.0, 6.0, 1.0], 0.0);
        assert_zeros(&zeros(&g, None).expect("zeros"), &[re(0.0), re(0.0)], 1e-7);
    }

    #[test]
    fn mimo_square_zero() {
        // G(s) = [1, 1; 1 + 2s, 2] / (0.2 s² + 1.2 s + 1) = 5 N(s) / (s² + 6 s + 5):
        // block companion form with N(s) = N₀ + N₁ s; det G ∝ 1 − 2 s, zero at 0.5.
        let n0 = [[5.0, 5.0], [5.0, 10.0]];
        let n1 = [[0.0, 0.0], [10.0, 0.0]];
        let a = Mat::from_fn(4, 4, |i, j| match (i, j) {
            (0, 2) | (1, 3) => 1.0,
            (2, 0) | (3, 1) => -5.0,
            (2, 2) | (3, 3) => -6.0,
            _ => 0.0,
        });
        let b = Mat::from_fn(4, 2, |i, j| if i == j + 2 { 1.0 } else { 0.0 });
        let c = Mat::from_fn(2, 4, |i, j| if j < 2 { n0[i][j] } else { n1[i][j - 2] });
        let g = StateSpace::new(a, b, c, Mat::zeros(2, 2)).expect("valid system");
        let s = c64::new(0.3, 0.7);
        let gs = g.eval(s).expect("not a pole");
        let den = c64::new(1.0, 0.0) / (s * s * 0.2 + s * 1.2 + 1.0);
        assert!((gs[(1, 0)] - (s * 2.0 + 1.0) * den).norm() < 1e-13);
        assert_zeros(&zeros(&g, None).expect("zeros"), &[re(0.5)], 1e-12);
    }

    #[test]
    fn non_square_systems() {
        // [1/(s + 1); 1/(s + 2)]: no common zero.
        let a = Mat::from_fn(2, 2, |i, j| if i == j { -(i as f64) - 1.0 } else { 0.0 });
        let g = StateSpace::new(
            a.clone(),
            Mat::ones(2, 1),
            Mat::identity(2, 2),
            Mat::zeros(2, 1),
        )
        .expect("valid system");
        assert_eq!(zeros(&g, None), Ok(Vec::new()));
        // Its transpose (one output, two inputs): no zero either.
        let gt = StateSpace::new(a, Mat::identity(2, 2), Mat::ones(1, 2), Mat::zeros(1, 2))
            .expect("valid system");
        assert_eq!(zeros(&gt, None), Ok(Vec::new()));
        // [(s − 1)/(s + 2); (s − 1)/(s + 3)] = [1 − 3/(s + 2); 1 − 4/(s + 3)]: zero at 1.
        let a = Mat::from_fn(2, 2, |i, j| if i == j { -(i as f64) - 2.0 } else { 0.0 });
        let c = Mat::from_fn(2, 2, |i, j| if i == j { -(i as f64) - 3.0 } else { 0.0 });
        let g = StateSpace::new(a, Mat::ones(2, 1), c, Mat::ones(2, 1)).expect("valid system");
        assert_zeros(&zeros(&g, None).expect("zeros"), &[re(1.0)], 1e-13);
    }

    #[test]
    fn decoupling_zero_and_arguments() {
        // Mode −2 is uncontrollable: an invariant (input-decoupling) zero.
        let g = StateSpace::from_rows(
            &[vec![-1.0, 0.0], vec![0.0, -2.0]],
            &[vec![1.0], vec![0.0]],
            &[vec![1.0, 1.0]],
            &[vec![0.0]],
        )
        .expect("valid system");
        assert_zeros(&zeros(&g, None).expect("zeros"), &[re(-2.0)], 1e-13);
        assert!(matches!(
            zeros(&g, Some(-1.0)),
            Err(LtiError::InvalidArgument(_))
        ));
        let gain = StateSpace::static_gain(Mat::ones(2, 3)).expect("valid gain");
        assert_eq!(zeros(&gain, None), Ok(Vec::new()));
    }

    #[test]
    fn degenerate_shapes() {
        let a = Mat::from_fn(2, 2, |i, j| [[-1.0, 1.0], [0.0, -3.0]][i][j]);
        let sys = |b: Mat<f64>, c: Mat<f64>| {
            let d = Mat::zeros(c.nrows(), b.ncols());
            StateSpace::new(a.clone(), b, c, d).expect("valid system")
        };
        // No inputs, observable: [A − λI; C] has full column rank everywhere.
        assert_eq!(
            zeros(&sys(Mat::zeros(2, 0), Mat::ones(1, 2)), None),
            Ok(Vec::new())
        );
        // No outputs: [A − λI, B] loses rank at the uncontrollable mode −3 (B = e₁ does
        // not reach x₂).
        let b = Mat::from_fn(2, 1, |i, _| if i == 0 { 1.0 } else { 0.0 });
        assert_zeros(
            &zeros(&sys(b, Mat::zeros(0, 2)), None).expect("zeros"),
            &[re(-3.0)],
            1e-13,
        );
        // Neither: the zeros of A − λI are the eigenvalues of A.
        let z = zeros(&sys(Mat::zeros(2, 0), Mat::zeros(0, 2)), None).expect("zeros");
        assert_zeros(&z, &[re(-1.0), re(-3.0)], 1e-13);
    }
}
