//! Small dense complex matrices (sizes of the Δ channels or of a Hamiltonian): conversions
//! and the Hermitian kernels that the scalings and certificates use, on nalgebra.

use faer::{MatRef, c64};
use nalgebra::{Complex, DMatrix, DVector};

use crate::LtiError;

/// A small complex matrix.
pub type CMat = DMatrix<Complex<f64>>;
/// A small complex vector.
pub(crate) type CVec = DVector<Complex<f64>>;

pub(crate) const J: Complex<f64> = Complex::new(0.0, 1.0);

pub(crate) fn from_faer(m: MatRef<'_, c64>) -> CMat {
    CMat::from_fn(m.nrows(), m.ncols(), |i, j| {
        Complex::new(m[(i, j)].re, m[(i, j)].im)
    })
}

pub(crate) fn from_real(m: MatRef<'_, f64>) -> CMat {
    CMat::from_fn(m.nrows(), m.ncols(), |i, j| Complex::new(m[(i, j)], 0.0))
}

/// A zero-copy faer view of a nalgebra complex matrix (both store `num_complex`'s
/// `Complex<f64>` in column-major order).
pub(crate) fn view(m: &CMat) -> MatRef<'_, c64> {
    MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols())
}

/// `op(a) · op(b)` (`op` the adjoint when the flag is set) by faer's matrix product: the
/// scalings' objectives multiply matrices of the size of Δ (over a hundred channels on
/// FIREBall), where nalgebra's generic complex product was the bottleneck.
pub(crate) fn mul(a: &CMat, adjoint_a: bool, b: &CMat, adjoint_b: bool) -> CMat {
    use faer::linalg::matmul::matmul;
    let (va, vb) = (view(a), view(b));
    let r = if adjoint_a { a.ncols() } else { a.nrows() };
    let c = if adjoint_b { b.nrows() } else { b.ncols() };
    let mut out = CMat::zeros(r, c);
    let dst = faer::MatMut::from_column_major_slice_mut(out.as_mut_slice(), r, c);
    let (one, acc, par) = (c64::new(1.0, 0.0), faer::Accum::Replace, faer::Par::Seq);
    match (adjoint_a, adjoint_b) {
        (false, false) => matmul(dst, acc, va, vb, one, par),
        (true, false) => matmul(dst, acc, va.adjoint(), vb, one, par),
        (false, true) => matmul(dst, acc, va, vb.adjoint(), one, par),
        (true, true) => matmul(dst, acc, va.adjoint(), vb.adjoint(), one, par),
    }
    out
}

/// `(H + Hᴴ)/2`, to remove rounding asymmetry before a Hermitian eigensolver.
pub(crate) fn hermitian_part(h: &CMat) -> CMat {
    (h + h.adjoint()) * Complex::new(0.5, 0.0)
}

/// The largest eigenvalue of a Hermitian matrix and a unit eigenvector.
pub(crate) fn top_eigen(h: &CMat) -> Result<(f64, CVec), LtiError> {
    let n = h.nrows();
    if n == 0 {
        return Ok((f64::NEG_INFINITY, CVec::zeros(0)));
    }
    let hs = hermitian_part(h);
    if hs.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(LtiError::NonFinite {
            context: "Hermitian matrix of a μ bound".into(),
        });
    }
    let eig = view(&hs)
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|e| LtiError::Decomposition {
            algorithm: "Hermitian eigendecomposition".into(),
            detail: format!("{e:?} ({n} × {n})"),
        })?;
    let sv = eig.S().column_vector();
    let (k, lam) = (0..n).fold((0, f64::NEG_INFINITY), |acc, k| {
        let l = faer::traits::math_utils::real(&sv[k]);
        if l > acc.1 { (k, l) } else { acc }
    });
    let u = eig.U().col(k);
    Ok((lam, CVec::from_fn(n, |i, _| u[i])))
}

/// The Cholesky factor `L` (lower triangular, positive real diagonal) of a Hermitian
/// positive definite matrix, `None` when a pivot is not positive. (nalgebra's complex
/// Cholesky takes complex square roots of negative pivots, so it cannot test definiteness.)
pub(crate) fn cholesky(h: &CMat) -> Option<CMat> {
    let n = h.nrows();
    let mut l = CMat::zeros(n, n);
    for j in 0..n {
        let mut d = h[(j, j)].re;
        for k in 0..j {
            d -= l[(j, k)].norm_sqr();
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let ljj = d.sqrt();
        l[(j, j)] = Complex::new(ljj, 0.0);
        for i in j + 1..n {
            let mut s = h[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)].conj();
            }
            l[(i, j)] = s / ljj;
        }
    }
    Some(l)
}

/// `X = (L Lᴴ)⁻¹ B` from the factor of [`cholesky`].
pub(crate) fn cholesky_solve(l: &CMat, b: &CMat) -> Option<CMat> {
    let y = l.solve_lower_triangular(b)?;
    l.adjoint().solve_upper_triangular(&y)
}

/// True when the Hermitian matrix `h` is negative definite (Cholesky of `−h`).
pub(crate) fn is_negative_definite(h: &CMat) -> bool {
    cholesky(&-hermitian_part(h)).is_some()
}

/// Parlett–Reinsch balancing: a diagonal similarity by powers of 2 (exact) that makes the
/// off-diagonal row and column 1-norms of each index comparable, so that the eigenvalues
/// of a badly scaled matrix are computed to the accuracy its conditioning allows.
pub(crate) fn balance(h: &mut CMat) {
    let n = h.nrows();
    const RADIX: f64 = 2.0;
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += h[(j, i)].norm();
                    r += h[(i, j)].norm();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let (mut f, s) = (1.0, c + r);
            let (mut cc, mut rr) = (c, r);
            while cc < rr / RADIX {
                f *= RADIX;
                cc *= RADIX;
                rr /= RADIX;
            }
            while cc >= rr * RADIX {
                f /= RADIX;
                cc /= RADIX;
                rr *= RADIX;
            }
            if cc + rr < 0.95 * s {
                converged = false;
                for j in 0..n {
                    h[(i, j)] /= f;
                    h[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}

/// The eigenvalues of a general complex matrix (balanced, then faer's QR algorithm).
pub(crate) fn eigenvalues(h: &CMat, what: &str) -> Result<Vec<Complex<f64>>, LtiError> {
    let n = h.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut h = h.clone();
    balance(&mut h);
    let m = faer::Mat::<c64>::from_fn(n, n, |i, j| c64::new(h[(i, j)].re, h[(i, j)].im));
    let e = crate::eig::complex_eigenvalues(m.as_ref(), what)?;
    Ok(e.into_iter().map(|z| Complex::new(z.re, z.im)).collect())
}

/// A seeded random `r × c` complex matrix, real and imaginary parts uniform in
/// `[−0.5, 0.5)` (a linear congruential generator: the same seed, the same matrix), for
/// the tests of the scalings and bounds.
#[cfg(test)]
pub(crate) fn rand_cmat(r: usize, c: usize, seed: &mut u64) -> CMat {
    let mut rnd = || {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    CMat::from_fn(r, c, |_, _| Complex::new(rnd(), rnd()))
}
