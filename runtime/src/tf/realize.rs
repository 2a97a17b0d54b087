//! Realisation of a SISO rational function as a balanced observable companion form.

use faer::Mat;

use super::Polynomial;
use crate::LtiError;

/// The four matrices `(A, B, C, D)` of a realisation.
pub(crate) type Quad = (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>);

/// Realises `num(s) / den(s)` (descending coefficients, `den` non-zero).
///
/// 1. Normalise the denominator to monic: `s^n + a₁ s^{n-1} + … + aₙ`, and split off
///    the feedthrough `d = b₀` so that the strictly proper rest is `r₁ s^{n-1} + … + rₙ`.
/// 2. Observable companion form: `A[i][0] = −a_{i+1}`, `A[i][i+1] = 1`, `B[i] = r_{i+1}`,
///    `C = e₁ᵀ`, `D = d`.
/// 3. Diagonal similarity by powers of two ([`balance`]): exact in floating point, it only
///    equalises row and column norms so that coefficients spanning many decades do not
///    wreck the conditioning of `sI − A`.
///
/// `context` names the function in an [`LtiError::Improper`].
pub(crate) fn realise(num: &Polynomial, den: &Polynomial, context: &str) -> Result<Quad, LtiError> {
    let Some(n) = den.degree() else {
        return Err(LtiError::InvalidArgument(format!(
            "{context}: zero denominator"
        )));
    };
    if let Some(nd) = num.degree()
        && nd > n
    {
        return Err(LtiError::Improper {
            context: context.to_string(),
            num_degree: nd,
            den_degree: n,
        });
    }
    let lead = den.leading();
    // Ascending-index view in descending powers: a[k] multiplies s^{n-k}, a[0] = 1.
    let a: Vec<f64> = (0..=n).map(|k| den.coeff_of_power(n - k) / lead).collect();
    let b: Vec<f64> = (0..=n).map(|k| num.coeff_of_power(n - k) / lead).collect();
    let d = b[0];
    let mut am = Mat::<f64>::zeros(n, n);
    let mut bm = Mat::<f64>::zeros(n, 1);
    let mut cm = Mat::<f64>::zeros(1, n);
    for i in 0..n {
        am[(i, 0)] = -a[i + 1];
        if i + 1 < n {
            am[(i, i + 1)] = 1.0;
        }
        bm[(i, 0)] = b[i + 1] - d * a[i + 1];
    }
    if n > 0 {
        cm[(0, 0)] = 1.0;
    }
    let dm = Mat::from_fn(1, 1, |_, _| d);
    balance(&mut am, &mut bm, &mut cm);
    Ok((am, bm, cm, dm))
}

/// Diagonal balancing by powers of two (Parlett–Reinsch, as LAPACK `dgebal` without the
/// permutation step), applied to the state coordinates of `(A, B, C)`: with `T = diag(t)`,
/// `A ← T⁻¹ A T`, `B ← T⁻¹ B`, `C ← C T`. State `i`'s "row norm" is the off-diagonal 1-norm
/// of row `i` of `[A B]`, its "column norm" that of column `i` of `[A; C]`. Scalings are
/// powers of two, so the transfer function is unchanged bit for bit apart from the
/// subsequent arithmetic.
pub(crate) fn balance(a: &mut Mat<f64>, b: &mut Mat<f64>, c: &mut Mat<f64>) {
    const RADIX: f64 = 2.0;
    const MAX_SWEEPS: usize = 200;
    let n = a.nrows();
    for _ in 0..MAX_SWEEPS {
        let mut converged = true;
        for i in 0..n {
            let mut col = 0.0;
            let mut row = 0.0;
            for j in 0..n {
                if j != i {
                    col += a[(j, i)].abs();
                    row += a[(i, j)].abs();
                }
            }
            for k in 0..c.nrows() {
                col += c[(k, i)].abs();
            }
            for k in 0..b.ncols() {
                row += b[(i, k)].abs();
            }
            if col == 0.0 || row == 0.0 {
                continue;
            }
            let total = col + row;
            let mut f = 1.0;
            let mut cs = col;
            let g = row / RADIX;
            while cs < g && f < 1e150 {
                f *= RADIX;
                cs *= RADIX * RADIX;
            }
            let g = row * RADIX;
            while cs >= g && f > 1e-150 {
                f /= RADIX;
                cs /= RADIX * RADIX;
            }
            if (cs + row) / f < 0.95 * total {
                converged = false;
                for j in 0..n {
                    a[(j, i)] *= f;
                    a[(i, j)] /= f;
                }
                for k in 0..c.nrows() {
                    c[(k, i)] *= f;
                }
                for k in 0..b.ncols() {
                    b[(i, k)] /= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}
