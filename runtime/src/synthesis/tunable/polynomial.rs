//! The polynomial side of a [`super::BlockKind::TransferFunction`] block: the stable
//! denominator as a product of quadratic and linear factors in `t = s + m` (each root in
//! `Re s < −m` by construction), its factor parameters from given roots, and the observable
//! companion realisation with its derivatives.

use faer::Mat;

use super::BlockMatrices;
use crate::synthesis::SynthesisError;

/// Descending-coefficient polynomial product.
fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.len() + q.len() - 1];
    for (i, &x) in p.iter().enumerate() {
        for (j, &y) in q.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

/// A factor of the stable denominator: `(t² + e₁ t + e₀)` or `(t + e)`, `t = s + m`.
#[derive(Debug, Clone, Copy)]
enum Factor {
    Quadratic,
    Linear,
}

fn factor_layout(n: usize) -> Vec<Factor> {
    let mut f = vec![Factor::Quadratic; n / 2];
    if n % 2 == 1 {
        f.push(Factor::Linear);
    }
    f
}

/// The monic denominator (descending, length `n + 1`) from the factor parameters `eta`
/// and its derivatives with respect to each of them.
pub(super) fn stable_denominator(eta: &[f64], margin: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = eta.len();
    let layout = factor_layout(n);
    let m = margin;
    // Each factor in s, and the derivative of the factor w.r.t. its own parameters.
    let mut factors: Vec<Vec<f64>> = Vec::new();
    let mut dfactors: Vec<Vec<(usize, Vec<f64>)>> = Vec::new();
    let mut k = 0;
    for f in &layout {
        match f {
            Factor::Quadratic => {
                let (e1, e0) = (eta[k].exp(), eta[k + 1].exp());
                factors.push(vec![1.0, 2.0 * m + e1, m * m + m * e1 + e0]);
                dfactors.push(vec![
                    (k, vec![0.0, e1, m * e1]),
                    (k + 1, vec![0.0, 0.0, e0]),
                ]);
                k += 2;
            }
            Factor::Linear => {
                let e = eta[k].exp();
                factors.push(vec![1.0, m + e]);
                dfactors.push(vec![(k, vec![0.0, e])]);
                k += 1;
            }
        }
    }
    let product = |skip: Option<usize>| -> Vec<f64> {
        factors
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != skip)
            .fold(vec![1.0], |acc, (_, f)| poly_mul(&acc, f))
    };
    let den = product(None);
    let mut dden = vec![vec![0.0; n + 1]; n];
    for (i, dl) in dfactors.iter().enumerate() {
        let rest = product(Some(i));
        for (param, df) in dl {
            let d = poly_mul(&rest, df);
            // d has length n + 1 (df has a leading zero, same length as the factor)
            dden[*param].copy_from_slice(&d[d.len() - (n + 1)..]);
        }
    }
    (den, dden)
}

/// Factor parameters `η` of a monic polynomial with the given roots (those not in
/// `Re s < −m` projected into it first).
pub(super) fn stable_factor_parameters(
    roots: &[faer::c64],
    margin: f64,
) -> Result<Vec<f64>, SynthesisError> {
    let n = roots.len();
    // Shifted roots ρ = r + m, projected to Re ρ ≤ −δ.
    let shifted: Vec<faer::c64> = roots
        .iter()
        .map(|r| {
            // Only a root violating the margin moves (to 1e-3 (1 + |r|) inside it): a
            // slow but admissible pole (a tuned controller's −2.3e-4) must stay put, or
            // re-tuning a tuned model would start from another controller.
            let mut rho = faer::c64::new(r.re + margin, r.im);
            if rho.re > -1e-12 * (1.0 + r.norm()) {
                rho.re = -1e-3 * (1.0 + r.norm());
            }
            rho
        })
        .collect();
    let mut complex: Vec<faer::c64> = shifted.iter().copied().filter(|z| z.im > 0.0).collect();
    complex.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
    let mut reals: Vec<f64> = shifted
        .iter()
        .filter(|z| z.im == 0.0)
        .map(|z| z.re)
        .collect();
    reals.sort_by(|x, y| y.total_cmp(x));
    let n_neg_imag = shifted.iter().filter(|z| z.im < 0.0).count();
    if n_neg_imag != complex.len() || 2 * complex.len() + reals.len() != n {
        return Err(SynthesisError::InvalidProblem(
            "transfer-function block: the roots of the initial denominator are not in conjugate pairs".into(),
        ));
    }
    let mut eta = Vec::with_capacity(n);
    let log_pos = |x: f64| x.max(1e-12).ln();
    for z in &complex {
        eta.push(log_pos(-2.0 * z.re));
        eta.push(log_pos(z.norm_sqr()));
    }
    let mut it = reals.chunks(2);
    for pair in it.by_ref() {
        if pair.len() == 2 {
            eta.push(log_pos(-(pair[0] + pair[1])));
            eta.push(log_pos(pair[0] * pair[1]));
        } else {
            eta.push(log_pos(-pair[0]));
        }
    }
    Ok(eta)
}

/// Roots of a polynomial (descending coefficients, non-zero leading one).
pub(super) fn roots(coeffs: &[f64]) -> Result<Vec<faer::c64>, SynthesisError> {
    let n = coeffs.len() - 1;
    if n == 0 {
        return Ok(Vec::new());
    }
    let lead = coeffs[0];
    let comp = Mat::<f64>::from_fn(n, n, |i, j| {
        if i == 0 {
            -coeffs[j + 1] / lead
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    Ok(crate::eig::real_eigenvalues(
        comp.as_ref(),
        "roots of a tunable denominator",
    )?)
}

/// Companion realisation of `num/den` (monic `den` of length `n + 1`, `num` of length
/// `n + 1`) and the derivatives w.r.t. each numerator coefficient and each `aᵢ`.
pub(super) fn companion(
    num: &[f64],
    den: &[f64],
) -> (BlockMatrices, Vec<BlockMatrices>, Vec<BlockMatrices>) {
    let n = den.len() - 1;
    let b0 = num[0];
    let mut m = BlockMatrices::zeros(n, 1, 1);
    for i in 0..n {
        m.a[(i, 0)] = -den[i + 1];
        if i + 1 < n {
            m.a[(i, i + 1)] = 1.0;
        }
        m.b[(i, 0)] = num[i + 1] - b0 * den[i + 1];
    }
    if n > 0 {
        m.c[(0, 0)] = 1.0;
    }
    m.d[(0, 0)] = b0;
    let mut dnum = Vec::with_capacity(n + 1);
    let mut d0 = BlockMatrices::zeros(n, 1, 1);
    d0.d[(0, 0)] = 1.0;
    for i in 0..n {
        d0.b[(i, 0)] = -den[i + 1];
    }
    dnum.push(d0);
    for k in 1..=n {
        let mut dk = BlockMatrices::zeros(n, 1, 1);
        dk.b[(k - 1, 0)] = 1.0;
        dnum.push(dk);
    }
    let mut dden = Vec::with_capacity(n);
    for k in 1..=n {
        let mut dk = BlockMatrices::zeros(n, 1, 1);
        dk.a[(k - 1, 0)] = -1.0;
        dk.b[(k - 1, 0)] = -b0;
        dden.push(dk);
    }
    (m, dnum, dden)
}
