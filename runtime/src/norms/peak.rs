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

fn svd_error(e: impl std::fmt::Debug) -> LtiError {
    LtiError::Decomposition {
        algorithm: "SVD of G(jω)".into(),
        detail: format!("{e:?}"),
    }
}

/// The largest singular value of a complex matrix with its singular vectors
/// (`G v = σ u`, `‖u‖ = ‖v‖ = 1`), by faer's SVD. (nalgebra's complex SVD was dropped here:
/// with vectors it returned σ_max 2.4e-7 too high on a 3 × 3 FIREBall response, the
/// inaccuracy of nalgebra issue #1172.)
pub(crate) fn top_triplet(g: MatRef<'_, c64>) -> Result<(f64, Col<c64>, Col<c64>), LtiError> {
    let (p, m) = (g.nrows(), g.ncols());
    if p == 0 || m == 0 {
        return Ok((0.0, Col::zeros(p), Col::zeros(m)));
    }
    let svd = g.thin_svd().map_err(svd_error)?;
    // faer orders the singular values nonincreasingly.
    let s = svd.S().column_vector()[0].re;
    Ok((s, svd.U().col(0).to_owned(), svd.V().col(0).to_owned()))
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
    let s = g.singular_values().map_err(svd_error)?;
    Ok(s.iter().copied().fold(0.0, f64::max))
}

/// `σ_max(G(jω))` and `dσ_max/dω = Re(uᴴ (dG/dω) v)`: `min(p, m) + 1` solves with the
/// Hessenberg factors of `jωI − A` (`FrequencyEvaluator::derivative_along`).
fn sigma_and_slope(ev: &FrequencyEvaluator, omega: f64) -> Result<(f64, f64), LtiError> {
    if ev.nstates() == 0 {
        return Ok((sigma_max(ev, omega)?, 0.0));
    }
    let f = ev.eval_factored(omega)?;
    let (s, u, v) = top_triplet(f.g.as_ref())?;
    let u: Vec<c64> = (0..u.nrows()).map(|i| u[i]).collect();
    let v: Vec<c64> = (0..v.nrows()).map(|i| v[i]).collect();
    Ok((s, ev.derivative_along(&f, &u, &v).re))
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
    local_max_to(ev, omega0, step, 1e-12)
}

/// [`local_max`] with the relative bracket width `rel_width` at which the secant stops.
pub(crate) fn local_max_to(
    ev: &FrequencyEvaluator,
    omega0: f64,
    step: f64,
    rel_width: f64,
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
        if (b - a) <= rel_width * b.abs() {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// FIREBall's γ2 response at ω = 81.4101469 rad/s (entries of 0.9 beside 1e-14), where
    /// nalgebra's complex SVD with vectors gave σ_max = 0.897260725 instead of 0.897260511.
    /// Reference: the largest eigenvalue of the Hermitian `GᴴG` (a second method).
    #[test]
    fn top_triplet_is_accurate_on_a_badly_scaled_response() {
        let g = [
            [
                (0.0863107457750312, 0.2121977331242081),
                (-9.458303735000841e-15, 4.995353278355047e-14),
                (-4.8976448234742885e-14, -3.58703567120631e-14),
            ],
            [
                (5.615240811294448e-13, 3.7123128283467525e-14),
                (0.08041050098855304, 0.8936498654457102),
                (-2.2571187795614896e-13, 3.5454249463515136e-13),
            ],
            [
                (-4.050012172891846e-14, 1.6106769401069066e-14),
                (-0.00022433690491622315, -0.00012861307971703928),
                (0.2850910180895663, 0.784039061157889),
            ],
        ];
        let g = Mat::<c64>::from_fn(3, 3, |i, j| c64::new(g[i][j].0, g[i][j].1));
        let (s, u, v) = top_triplet(g.as_ref()).expect("SVD");
        let gram = g.adjoint() * &g;
        let eig = gram
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .expect("Hermitian eigenvalues");
        let reference = eig.iter().copied().fold(0.0, f64::max).sqrt();
        assert!(
            (s - reference).abs() <= 1e-13 * reference,
            "{s} vs {reference}"
        );
        assert!((s - 0.897260510777).abs() < 1e-11, "{s}");
        let residual = (&g * &v - &u * faer::Scale(c64::new(s, 0.0))).norm_l2();
        assert!(residual <= 1e-14, "‖Gv − σu‖ = {residual:e}");
    }
}
