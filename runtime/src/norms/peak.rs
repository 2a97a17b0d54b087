//! The largest singular value `σ_max(G(jω))`, its derivative in ω, and the local
//! maximisation of `σ_max` used to raise the lower bound of the H∞ level-set method and to
//! refine the peak frequency.
//!
//! For a simple largest singular value with singular vectors `G v = σ u`,
//! `dσ/dω = Re(uᴴ (dG/dω) v)` with `dG/dω = −j C (jωI − A)⁻² B`. The local maximiser
//! brackets a sign change of `dσ/dω` and finds it by a safeguarded secant (Illinois)
//! iteration to a relative bracket width of 1e-12, so the peak frequency is accurate far
//! beyond what a golden-section search on `σ` values alone gives (`√ε` relative). The point
//! returned is always one where `σ_max` was actually evaluated, so the value is an
//! attained lower bound of the norm.

use faer::{Col, Mat, MatRef, c64};

use crate::LtiError;
use crate::freqresp::FrequencyEvaluator;

/// nalgebra's SVD of a small complex matrix (≈3× cheaper than faer's at 3 × 3).
fn small_svd(
    g: MatRef<'_, c64>,
    vectors: bool,
) -> Option<nalgebra::SVD<nalgebra::Complex<f64>, nalgebra::Dyn, nalgebra::Dyn>> {
    let gn = nalgebra::DMatrix::<nalgebra::Complex<f64>>::from_fn(g.nrows(), g.ncols(), |i, j| {
        nalgebra::Complex::new(g[(i, j)].re, g[(i, j)].im)
    });
    nalgebra::linalg::SVD::try_new(gn, vectors, vectors, f64::EPSILON, 1000)
}

fn index_of_max(s: impl Iterator<Item = f64>) -> (usize, f64) {
    s.enumerate().fold(
        (0, f64::NEG_INFINITY),
        |acc, (k, v)| if v > acc.1 { (k, v) } else { acc },
    )
}

/// The largest singular value of a complex matrix with its singular vectors
/// (`G v = σ u`, `‖u‖ = ‖v‖ = 1`).
pub(crate) fn top_triplet(g: MatRef<'_, c64>) -> Result<(f64, Col<c64>, Col<c64>), LtiError> {
    let (p, m) = (g.nrows(), g.ncols());
    if p == 0 || m == 0 {
        return Ok((0.0, Col::zeros(p), Col::zeros(m)));
    }
    if let Some(svd) = small_svd(g, true)
        && let (Some(u), Some(vt)) = (&svd.u, &svd.v_t)
    {
        let (k, s) = index_of_max(svd.singular_values.iter().copied());
        if s.is_finite() {
            // V = (Vᴴ)ᴴ: column k of V is the conjugate of row k of Vᴴ.
            let uc = Col::<c64>::from_fn(p, |i| c64::new(u[(i, k)].re, u[(i, k)].im));
            let vc = Col::<c64>::from_fn(m, |i| c64::new(vt[(k, i)].re, -vt[(k, i)].im));
            return Ok((s, uc, vc));
        }
    }
    let svd = g.svd().map_err(|e| LtiError::Decomposition {
        algorithm: "SVD of G(jω)".into(),
        detail: format!("{e:?}"),
    })?;
    let sv = svd.S().column_vector();
    let (k, s) = index_of_max((0..sv.nrows()).map(|i| sv[i].re));
    Ok((s, svd.U().col(k).to_owned(), svd.V().col(k).to_owned()))
}

/// `σ_max(G(jω))` only (no vectors).
pub(crate) fn sigma_max(ev: &FrequencyEvaluator, omega: f64) -> Result<f64, LtiError> {
    let g = if omega.is_infinite() {
        Mat::<c64>::from_fn(ev.d().nrows(), ev.d().ncols(), |i, j| {
            c64::new(ev.d()[(i, j)], 0.0)
        })
    } else {
        ev.eval(omega)?
    };
    if g.nrows() == 0 || g.ncols() == 0 {
        return Ok(0.0);
    }
    if let Some(svd) = small_svd(g.as_ref(), false) {
        let (_, s) = index_of_max(svd.singular_values.iter().copied());
        if s.is_finite() {
            return Ok(s);
        }
    }
    let s = g.singular_values().map_err(|e| LtiError::Decomposition {
        algorithm: "singular values of G(jω)".into(),
        detail: format!("{e:?}"),
    })?;
    Ok(s.iter().copied().fold(0.0, f64::max))
}

/// `σ_max(G(jω))` and `dσ_max/dω`.
fn sigma_and_slope(ev: &FrequencyEvaluator, omega: f64) -> Result<(f64, f64), LtiError> {
    let (g, dg) = ev.eval_with_derivative(omega)?;
    let (s, u, v) = top_triplet(g.as_ref())?;
    // Re(uᴴ dG v).
    let dgv = &dg * &v;
    let slope = (0..u.nrows())
        .map(|i| (u[i].conj() * dgv[i]).re)
        .sum::<f64>();
    Ok((s, slope))
}

/// A local maximum of `σ_max(G(jω))` found from `omega0`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LocalPeak {
    pub omega: f64,
    pub sigma: f64,
}

/// Maximises `σ_max(G(jω))` locally, starting at `omega0 ≥ 0` with a first step `step > 0`
/// (of the order of the expected peak width). Returns the best evaluated point.
pub(crate) fn local_max(
    ev: &FrequencyEvaluator,
    omega0: f64,
    step: f64,
) -> Result<LocalPeak, LtiError> {
    let mut best = LocalPeak {
        omega: omega0,
        sigma: f64::NEG_INFINITY,
    };
    let probe = |w: f64, best: &mut LocalPeak| -> Result<f64, LtiError> {
        let (s, d) = sigma_and_slope(ev, w)?;
        if s > best.sigma {
            *best = LocalPeak { omega: w, sigma: s };
        }
        Ok(d)
    };
    let mut h = if step.is_finite() && step > 0.0 {
        step
    } else {
        1e-3 * omega0.max(1e-3)
    };
    let d0 = probe(omega0, &mut best)?;
    // Bracket a sign change of the slope: (a, da > 0), (b, db < 0).
    let (mut a, mut da, mut b, mut db);
    if d0 >= 0.0 {
        a = omega0;
        da = d0;
        b = omega0 + h;
        db = probe(b, &mut best)?;
        let mut k = 0;
        while db > 0.0 {
            k += 1;
            if k > 80 || !b.is_finite() {
                return Ok(best);
            }
            a = b;
            da = db;
            h *= 2.0;
            b = a + h;
            db = probe(b, &mut best)?;
        }
    } else {
        b = omega0;
        db = d0;
        let mut k = 0;
        loop {
            a = (b - h).max(0.0);
            if a == 0.0 {
                // σ is even in ω: the slope vanishes at 0. Test just to the right of 0.
                let tiny = 1e-9 * b;
                let dt = probe(tiny, &mut best)?;
                if dt <= 0.0 {
                    probe(0.0, &mut best)?;
                    return Ok(best);
                }
                a = tiny;
                da = dt;
                break;
            }
            da = probe(a, &mut best)?;
            if da > 0.0 {
                break;
            }
            k += 1;
            if k > 80 {
                return Ok(best);
            }
            b = a;
            db = da;
            h *= 2.0;
        }
    }
    // Illinois (safeguarded regula falsi) on the slope.
    let mut side = 0i8;
    for _ in 0..100 {
        if (b - a) <= 1e-12 * b.abs() {
            break;
        }
        let mut w = (a * db - b * da) / (db - da);
        if !(w > a && w < b) {
            w = 0.5 * (a + b);
        }
        let dw = probe(w, &mut best)?;
        if dw == 0.0 {
            break;
        }
        if dw > 0.0 {
            a = w;
            da = dw;
            if side == 1 {
                db *= 0.5;
            }
            side = 1;
        } else {
            b = w;
            db = dw;
            if side == -1 {
                da *= 0.5;
            }
            side = -1;
        }
    }
    Ok(best)
}
