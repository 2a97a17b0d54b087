//! Continuous-time Lyapunov equations and the Gramians of stable systems.
//!
//! This module owns:
//! - [`lyap`]: the solution `X` of `A X + X Aᵀ + Q = 0` (note the sign: `+ Q`, as in
//!   MATLAB's `lyap(A, Q)`), by the Bartels–Stewart method on a real Schur form
//!   `A = U T Uᵀ` (nalgebra's real Schur decomposition, `T` upper quasi-triangular with
//!   1×1 and 2×2 diagonal blocks). The transformed equation `T Y + Y Tᵀ + Uᵀ Q U = 0` is
//!   solved block by block, from the bottom-right corner, each block being a 1×1, 2×2 or
//!   4×4 linear system solved by Gaussian elimination with complete pivoting; then
//!   `X = U Y Uᵀ`. When `Q` is symmetric the result is symmetrised exactly.
//! - [`controllability_gramian`] `P`: `A P + P Aᵀ + B Bᵀ = 0`, and
//!   [`observability_gramian`] `Q`: `Aᵀ Q + Q A + Cᵀ C = 0`, for stable systems only.
//!
//! The equation is singular when two eigenvalues of `A` satisfy `λi + λj = 0` (for
//! example an eigenvalue on the imaginary axis); that case is [`LtiError::Singular`].

use faer::{Mat, MatRef};
use nalgebra::DMatrix;

use crate::{LtiError, StateSpace};

/// Solves `A X + X Aᵀ + Q = 0` for `X` (Bartels–Stewart on the real Schur form of `A`).
///
/// `A` and `Q` must be square of the same size and finite. If `Q` is symmetric, `X` is
/// symmetric (symmetrised exactly). Fails with [`LtiError::Singular`] when `λi(A) + λj(A)`
/// is (numerically) zero for some pair of eigenvalues.
pub fn lyap(a: MatRef<'_, f64>, q: MatRef<'_, f64>) -> Result<Mat<f64>, LtiError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(LtiError::DimensionMismatch {
            context: "lyap: A".into(),
            expected: "a square matrix".into(),
            found: format!("{} × {}", a.nrows(), a.ncols()),
        });
    }
    if q.nrows() != n || q.ncols() != n {
        return Err(LtiError::DimensionMismatch {
            context: "lyap: Q".into(),
            expected: format!("{n} × {n} (as A)"),
            found: format!("{} × {}", q.nrows(), q.ncols()),
        });
    }
    for j in 0..n {
        for i in 0..n {
            if !a[(i, j)].is_finite() || !q[(i, j)].is_finite() {
                return Err(LtiError::NonFinite {
                    context: format!("lyap: A or Q at [{i}, {j}]"),
                });
            }
        }
    }
    if n == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    let (u, t) = real_schur(a)?;
    // F = Uᵀ Q U.
    let f = u.transpose() * q * &u;
    let y = solve_quasi_triangular(&t, &f)?;
    let mut x = &u * &y * u.transpose();
    let symmetric = (0..n).all(|j| (0..j).all(|i| q[(i, j)] == q[(j, i)]));
    if symmetric {
        for j in 0..n {
            for i in 0..j {
                let s = 0.5 * (x[(i, j)] + x[(j, i)]);
                x[(i, j)] = s;
                x[(j, i)] = s;
            }
        }
    }
    Ok(x)
}

/// The controllability Gramian `P` of a stable system: `A P + P Aᵀ + B Bᵀ = 0`.
///
/// Fails with [`LtiError::Unstable`] when some eigenvalue of `A` has a non-negative real
/// part.
pub fn controllability_gramian(sys: &StateSpace) -> Result<Mat<f64>, LtiError> {
    require_stable(sys.a(), "controllability Gramian")?;
    let bbt = sys.b() * sys.b().transpose();
    lyap(sys.a(), bbt.as_ref())
}

/// The observability Gramian `Q` of a stable system: `Aᵀ Q + Q A + Cᵀ C = 0`.
///
/// Fails with [`LtiError::Unstable`] when some eigenvalue of `A` has a non-negative real
/// part.
pub fn observability_gramian(sys: &StateSpace) -> Result<Mat<f64>, LtiError> {
    require_stable(sys.a(), "observability Gramian")?;
    let ctc = sys.c().transpose() * sys.c();
    lyap(sys.a().transpose(), ctc.as_ref())
}

/// The spectral abscissa `max Re λ(A)` (`-∞` for an empty matrix).
pub(crate) fn spectral_abscissa(a: MatRef<'_, f64>) -> Result<f64, LtiError> {
    if a.nrows() == 0 {
        return Ok(f64::NEG_INFINITY);
    }
    let ev = crate::eig::real_eigenvalues(a, "A")?;
    Ok(ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
}

fn require_stable(a: MatRef<'_, f64>, context: &str) -> Result<(), LtiError> {
    let abscissa = spectral_abscissa(a)?;
    if abscissa >= 0.0 {
        return Err(LtiError::Unstable {
            context: context.into(),
            abscissa,
        });
    }
    Ok(())
}

/// Real Schur form `A = U T Uᵀ` via nalgebra; returns `(U, T)` with the part of `T` below
/// its first subdiagonal set to zero.
fn real_schur(a: MatRef<'_, f64>) -> Result<(Mat<f64>, Mat<f64>), LtiError> {
    let n = a.nrows();
    let m = DMatrix::<f64>::from_fn(n, n, |i, j| a[(i, j)]);
    let schur =
        nalgebra::linalg::Schur::try_new(m, f64::EPSILON, 1000 * n.max(10)).ok_or_else(|| {
            LtiError::Decomposition {
                algorithm: "real Schur decomposition (nalgebra)".into(),
                detail: "QR iteration did not converge".into(),
            }
        })?;
    let (un, tn) = schur.unpack();
    let u = Mat::<f64>::from_fn(n, n, |i, j| un[(i, j)]);
    let t = Mat::<f64>::from_fn(n, n, |i, j| if i > j + 1 { 0.0 } else { tn[(i, j)] });
    Ok((u, t))
}

/// The diagonal blocks of a quasi-triangular `T`: `(start, size)` with size 1 or 2.
fn diagonal_blocks(t: &Mat<f64>) -> Result<Vec<(usize, usize)>, LtiError> {
    let n = t.nrows();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        if i + 1 < n && t[(i + 1, i)] != 0.0 {
            if i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
                return Err(LtiError::Decomposition {
                    algorithm: "real Schur decomposition (nalgebra)".into(),
                    detail: format!("two consecutive non-zero subdiagonal entries at {i}"),
                });
            }
            blocks.push((i, 2));
            i += 2;
        } else {
            blocks.push((i, 1));
            i += 1;
        }
    }
    Ok(blocks)
}

/// Solves `T Y + Y Tᵀ + F = 0` with `T` upper quasi-triangular.
fn solve_quasi_triangular(t: &Mat<f64>, f: &Mat<f64>) -> Result<Mat<f64>, LtiError> {
    let n = t.nrows();
    let blocks = diagonal_blocks(t)?;
    let tscale = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .map(|(i, j)| t[(i, j)].abs())
        .fold(0.0_f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let mut y = Mat::<f64>::zeros(n, n);
    for &(k0, bk) in blocks.iter().rev() {
        for &(l0, bl) in blocks.iter().rev() {
            // R = −F_kl − Σ_{i>k} T_ki Y_il − Σ_{j>l} Y_kj T_ljᵀ.
            let mut r = [[0.0_f64; 2]; 2];
            for (a, row) in r.iter_mut().enumerate().take(bk) {
                for (b, v) in row.iter_mut().enumerate().take(bl) {
                    let (ri, cj) = (k0 + a, l0 + b);
                    let mut s = -f[(ri, cj)];
                    for i in (k0 + bk)..n {
                        s -= t[(ri, i)] * y[(i, cj)];
                    }
                    for j in (l0 + bl)..n {
                        s -= y[(ri, j)] * t[(cj, j)];
                    }
                    *v = s;
                }
            }
            // Small system: T_kk Y + Y T_llᵀ = R, unknowns vec(Y) column-major.
            let dim = bk * bl;
            let mut mat = [[0.0_f64; 4]; 4];
            let mut rhs = [0.0_f64; 4];
            for b in 0..bl {
                for a in 0..bk {
                    let row = a + bk * b;
                    rhs[row] = r[a][b];
                    // (T_kk Y)_ab = Σ_c T_kk[a, c] Y[c, b].
                    for c in 0..bk {
                        mat[row][c + bk * b] += t[(k0 + a, k0 + c)];
                    }
                    // (Y T_llᵀ)_ab = Σ_c Y[a, c] T_ll[b, c].
                    for c in 0..bl {
                        mat[row][a + bk * c] += t[(l0 + b, l0 + c)];
                    }
                }
            }
            let sol = solve_small(&mut mat, &mut rhs, dim, 8.0 * f64::EPSILON * tscale)
                .ok_or_else(|| LtiError::Singular {
                    context: "Lyapunov equation A X + X Aᵀ + Q = 0".into(),
                    detail: format!(
                        "λi + λj ≈ 0 for eigenvalues of A in Schur blocks at {k0} and {l0}"
                    ),
                })?;
            for b in 0..bl {
                for a in 0..bk {
                    y[(k0 + a, l0 + b)] = sol[a + bk * b];
                }
            }
        }
    }
    Ok(y)
}

/// Gaussian elimination with complete pivoting on a `dim × dim` system (dim ≤ 4).
/// Returns `None` when a pivot falls below `tiny`.
#[allow(clippy::needless_range_loop)] // dense index arithmetic on a tiny system
fn solve_small(
    mat: &mut [[f64; 4]; 4],
    rhs: &mut [f64; 4],
    dim: usize,
    tiny: f64,
) -> Option<[f64; 4]> {
    let mut perm = [0usize, 1, 2, 3];
    for k in 0..dim {
        let (mut pi, mut pj, mut best) = (k, k, -1.0);
        for i in k..dim {
            for j in k..dim {
                if mat[i][j].abs() > best {
                    best = mat[i][j].abs();
                    pi = i;
                    pj = j;
                }
            }
        }
        if best.is_nan() || best <= tiny {
            return None;
        }
        mat.swap(k, pi);
        rhs.swap(k, pi);
        if pj != k {
            for row in mat.iter_mut() {
                row.swap(k, pj);
            }
            perm.swap(k, pj);
        }
        for i in (k + 1)..dim {
            let factor = mat[i][k] / mat[k][k];
            for j in k..dim {
                mat[i][j] -= factor * mat[k][j];
            }
            rhs[i] -= factor * rhs[k];
        }
    }
    let mut z = [0.0_f64; 4];
    for k in (0..dim).rev() {
        let mut s = rhs[k];
        for j in (k + 1)..dim {
            s -= mat[k][j] * z[j];
        }
        z[k] = s / mat[k][k];
    }
    let mut x = [0.0_f64; 4];
    for k in 0..dim {
        x[perm[k]] = z[k];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual(a: &Mat<f64>, x: &Mat<f64>, q: &Mat<f64>) -> f64 {
        let r = a * x + x * a.transpose() + q;
        r.norm_l2() / (2.0 * a.norm_l2() * x.norm_l2() + q.norm_l2())
    }

    fn pseudo_random(n: usize, seed: u64) -> Mat<f64> {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        Mat::from_fn(n, n, |_, _| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
    }

    #[test]
    fn scalar_closed_form() {
        // a x + x a + q = 0 → x = −q / (2a).
        let a = Mat::from_fn(1, 1, |_, _| -3.0);
        let q = Mat::from_fn(1, 1, |_, _| 2.0);
        let x = lyap(a.as_ref(), q.as_ref()).unwrap();
        assert!((x[(0, 0)] - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn random_stable_residual_small() {
        for (n, seed) in [(2, 1), (5, 2), (17, 3), (60, 4), (200, 5)] {
            let mut a = pseudo_random(n, seed);
            for i in 0..n {
                a[(i, i)] -= 0.5 * n as f64; // shift to the left half plane
            }
            let g = pseudo_random(n, seed + 100);
            let q = &g * g.transpose();
            let x = lyap(a.as_ref(), q.as_ref()).unwrap();
            assert!(residual(&a, &x, &q) < 1e-13, "n = {n}");
            for j in 0..n {
                for i in 0..n {
                    assert_eq!(x[(i, j)], x[(j, i)]);
                }
            }
        }
    }

    #[test]
    fn complex_eigenvalues_and_nonsymmetric_q() {
        // Lightly damped oscillators (2×2 Schur blocks) and a non-symmetric Q.
        let n = 8;
        let mut a = Mat::<f64>::zeros(n, n);
        for k in 0..n / 2 {
            let w = 1.0 + k as f64;
            a[(2 * k, 2 * k)] = -1e-3 * w;
            a[(2 * k, 2 * k + 1)] = w;
            a[(2 * k + 1, 2 * k)] = -w;
            a[(2 * k + 1, 2 * k + 1)] = -1e-3 * w;
        }
        let v = pseudo_random(n, 9);
        let mut vv = v.clone();
        for i in 0..n {
            vv[(i, i)] += 2.0;
        }
        let vinv = {
            use faer::linalg::solvers::DenseSolveCore;
            vv.partial_piv_lu().inverse()
        };
        let a = &vv * &a * &vinv;
        let q = pseudo_random(n, 10);
        let x = lyap(a.as_ref(), q.as_ref()).unwrap();
        assert!(residual(&a, &x, &q) < 1e-11, "{}", residual(&a, &x, &q));
    }

    #[test]
    fn singular_equation_is_typed() {
        // Eigenvalues ±1: λ1 + λ2 = 0.
        let a = Mat::from_fn(2, 2, |i, j| {
            if i == j {
                if i == 0 { 1.0 } else { -1.0 }
            } else {
                0.0
            }
        });
        let q = Mat::<f64>::identity(2, 2);
        assert!(matches!(
            lyap(a.as_ref(), q.as_ref()),
            Err(LtiError::Singular { .. })
        ));
    }

    #[test]
    fn gramians_of_first_order_system() {
        // 1/(s + a): P = 1/(2a), Q = 1/(2a).
        let sys =
            StateSpace::from_rows(&[vec![-2.0]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        let p = controllability_gramian(&sys).unwrap();
        let q = observability_gramian(&sys).unwrap();
        assert!((p[(0, 0)] - 0.25).abs() < 1e-15);
        assert!((q[(0, 0)] - 0.25).abs() < 1e-15);
        let unstable =
            StateSpace::from_rows(&[vec![0.5]], &[vec![1.0]], &[vec![1.0]], &[vec![0.0]]).unwrap();
        assert!(matches!(
            controllability_gramian(&unstable),
            Err(LtiError::Unstable { .. })
        ));
    }
}
