//! The per-frequency bounds of [`super::scalings`]: the mixed-μ upper bound of robust
//! stability ([`rs_mu_upper`]) and the skewed-μ worst-case-gain bound ([`wc_gain_upper`]),
//! each minimised over the D,G scalings of a [`RealBlocks`] layout by BFGS with a
//! weak-Wolfe line search (`descent`) on a lightly regularised objective, from a warm start
//! (the previous frequency's scalings) or a balanced one. Any scalings give a valid bound; the optimiser
//! affects only tightness, and stops once the bound reaches the caller's target.

use super::RobustError;
use super::descent;
use super::scalings::{RealBlocks, singular};
use super::small::{CMat, top_eigen};

/// A per-frequency bound and the scalings that achieve it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyBound {
    /// The bound (`β` for μ, `γ` for the worst-case gain).
    pub value: f64,
    /// The scaling parameters θ (layout of [`RealBlocks`]).
    pub theta: Vec<f64>,
}

/// Iterations of the scaling optimiser from a cold start (a warm start uses half).
const MAX_ITER: usize = 300;

/// The mixed-μ upper bound `β ≥ μ_Δ(N)` at one frequency, minimised over the D,G scalings
/// from `warm` (or `D = I`, `G = 0`). The optimiser stops as soon as the bound is at most
/// `target` (`0`: minimise fully): a certificate at a known level needs no better.
pub fn rs_mu_upper(
    blocks: &RealBlocks,
    n: &CMat,
    warm: Option<&[f64]>,
    target: f64,
) -> Result<FrequencyBound, RobustError> {
    let np = blocks.nparams();
    if blocks.q() == 0 {
        return Ok(FrequencyBound {
            value: 0.0,
            theta: Vec::new(),
        });
    }
    // The warm start (the previous frequency's scalings) when it is at least as good as
    // the balanced one.
    let balanced = blocks.balanced_start(n);
    let value = |th: &[f64]| -> Result<f64, RobustError> {
        Ok(blocks
            .rs_objective(n, th)?
            .map_or(f64::INFINITY, |(v, _)| v))
    };
    let x0 = match warm {
        Some(w) if value(w)? <= value(&balanced)? => w.to_vec(),
        _ => balanced,
    };
    // (D, G) is defined up to a positive factor: fix the first log-diagonal entry.
    let mut free = vec![true; np];
    free[0] = false;
    let iters = if warm.is_some() {
        MAX_ITER / 2
    } else {
        MAX_ITER
    };
    // β² ≤ 0 proves μ = 0: stop there at the latest.
    let (theta, lam) = minimise_regularised(
        blocks,
        |th| blocks.rs_objective(n, th),
        x0,
        &free,
        iters,
        target.max(0.0).powi(2),
    )?;
    Ok(FrequencyBound {
        value: lam.max(0.0).sqrt(),
        theta,
    })
}

/// The worst-case-gain upper bound `γ ≥ sup_{δ ∈ [−1,1]^k} σ_max(F_u(M(jω), Δ))` at one
/// frequency, minimised over the D,G scalings. `None` when the scalings cannot even show
/// robust well-posedness at this frequency (the μ bound of `M₁₁` is not below 1). The
/// optimiser stops as soon as the bound is at most `target` (`0`: minimise fully).
pub fn wc_gain_upper(
    blocks: &RealBlocks,
    m: &CMat,
    warm: Option<&[f64]>,
    target: f64,
) -> Result<Option<FrequencyBound>, RobustError> {
    let q = blocks.q();
    let (pt, mt) = m.shape();
    if pt == q || mt == q {
        return Ok(Some(FrequencyBound {
            value: 0.0,
            theta: vec![0.0; blocks.nparams()],
        }));
    }
    let start = match warm {
        Some(w) if blocks.wc_objective(m, w)?.is_some() => w.to_vec(),
        _ => {
            let m11 = m.view((0, 0), (q, q)).into_owned();
            // Any β < 1 will do.
            let rs = rs_mu_upper(blocks, &m11, None, 0.9)?;
            if rs.value >= 1.0 - 1e-9 {
                return Ok(None);
            }
            // P = c (M₁₁ᴴDM₁₁ + j(…) − D) + M₂₁ᴴM₂₁ ≤ −c(1 − β²)D + M₂₁ᴴM₂₁ < 0 for c large.
            let (l, _, _) = blocks.assemble(&rs.theta);
            let m21 = m.view((q, 0), (pt - q, q)).into_owned();
            let x = l
                .solve_lower_triangular(&m21.adjoint())
                .ok_or_else(|| singular("L of the D scaling"))?;
            let (lam, _) = top_eigen(&(x.adjoint() * &x))?;
            let mut c = 2.0 * lam.max(1e-12) / (1.0 - rs.value * rs.value);
            let mut th = blocks.scaled(&rs.theta, c);
            let mut tries = 0;
            while blocks.wc_objective(m, &th)?.is_none() {
                tries += 1;
                if tries > 60 {
                    return Ok(None);
                }
                c *= 2.0;
                th = blocks.scaled(&rs.theta, c);
            }
            th
        }
    };
    let iters = if warm.is_some() {
        MAX_ITER / 2
    } else {
        MAX_ITER
    };
    let free = vec![true; blocks.nparams()];
    let stop = if target > 0.0 {
        target * target
    } else {
        f64::NEG_INFINITY
    };
    let run = |x0: Vec<f64>| {
        minimise_regularised(
            blocks,
            |th| blocks.wc_objective(m, th),
            x0,
            &free,
            iters,
            stop,
        )
    };
    let (mut theta, mut lam) = run(start.clone())?;
    // λ_max objectives have plateaus (a scaling running off to a limit): restart from the
    // same D with Ĝ = 0 at a few larger scales and keep the best.
    for c in [1.0, 10.0, 100.0] {
        if lam <= stop {
            break;
        }
        let mut x0 = blocks.scaled(&start, c);
        let mut idx = 0;
        for &(_, r) in blocks.blocks() {
            x0[idx + r * r..idx + 2 * r * r]
                .iter_mut()
                .for_each(|v| *v = 0.0);
            idx += 2 * r * r;
        }
        if blocks.wc_objective(m, &x0)?.is_none() {
            continue;
        }
        let (t2, l2) = run(x0)?;
        if l2 < lam {
            theta = t2;
            lam = l2;
        }
    }
    Ok(Some(FrequencyBound {
        value: lam.max(0.0).sqrt(),
        theta,
    }))
}

/// Relative weight of the regularisation `f · (1 + ρ Σ (log-diagonal of L)²)` used while
/// optimising: where the bound is flat in some scaling direction (typically near ω = 0) it
/// keeps the scalings moderate, hence the Hamiltonians of the certificate well conditioned,
/// at a relative cost in the bound of order `ρ θ²` (1e-4 for θ = 10).
const REGULARISATION: f64 = 1e-6;

/// [`descent::minimise`] of the regularised `f` (see [`REGULARISATION`]); returns the
/// point and the unregularised value there.
fn minimise_regularised<F>(
    blocks: &RealBlocks,
    mut f: F,
    x0: Vec<f64>,
    free: &[bool],
    max_iter: usize,
    stop: f64,
) -> Result<(Vec<f64>, f64), RobustError>
where
    F: FnMut(&[f64]) -> Result<Option<(f64, Vec<f64>)>, RobustError>,
{
    let idx = blocks.log_diagonal();
    let rho = REGULARISATION;
    let (x, _) = descent::minimise(
        |th| {
            Ok(f(th)?.map(|(v, g)| {
                let pen: f64 = idx.iter().map(|&i| th[i] * th[i]).sum();
                let mut g: Vec<f64> = g.iter().map(|gi| gi * (1.0 + rho * pen)).collect();
                for &i in &idx {
                    g[i] += v * 2.0 * rho * th[i];
                }
                (v * (1.0 + rho * pen), g)
            }))
        },
        x0,
        free,
        max_iter,
        stop,
    )?;
    let v = f(&x)?.map_or(f64::INFINITY, |(v, _)| v);
    Ok((x, v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robust::scalings::{ScalingPlan, ScalingStructure};
    use crate::robust::small::rand_cmat;
    use nalgebra::Complex;

    /// The bound is invariant under a diagonal similarity of the channels (it commutes with
    /// Δ), so it must not depend on their scale: channels scaled by 1e6 … 1e-4 give the bound
    /// of the unscaled matrix (from `D = I` the optimiser stopped at 4e9 here), and a channel
    /// that only feeds the others (a zero column, its row times 1e6) does not inflate it (the
    /// two-mass LFR at s = ∞ has one with a row of 1e10, which gave 6.8e6 from `D = I`).
    #[test]
    fn the_bound_does_not_depend_on_the_channel_scales() {
        let mut seed = 5;
        let blocks = RealBlocks::from_channels(&[0, 0, 1, 2, 2]);
        let n = rand_cmat(5, 5, &mut seed);
        let t = [1e6, 1.0, 1e-4, 3e3, 1e-2];
        let scaled = CMat::from_fn(5, 5, |i, j| n[(i, j)] * (t[i] / t[j]));
        let b0 = rs_mu_upper(&blocks, &n, None, 0.0).unwrap().value;
        let b1 = rs_mu_upper(&blocks, &scaled, None, 0.0).unwrap().value;
        assert!((b1 - b0).abs() <= 1e-2 * b0, "{b1} vs {b0}");
        // Channel 4 feeds nobody: its row may be huge, the bound is that of the rest.
        let mut feeder = n.clone();
        for i in 0..5 {
            feeder[(i, 4)] = Complex::new(0.0, 0.0);
            feeder[(4, i)] *= 1e6;
        }
        let rest = n.view((0, 0), (4, 4)).into_owned();
        let b_rest = rs_mu_upper(&RealBlocks::from_channels(&[0, 0, 1, 2]), &rest, None, 0.0)
            .unwrap()
            .value;
        let b_feed = rs_mu_upper(&blocks, &feeder, None, 0.0).unwrap().value;
        // Equal in exact optimisation; the descent is local and stops within 15 % (1.04 vs
        // 0.91, and 0.96 when the row is not scaled), not at the row's scale.
        assert!(b_feed <= 1.15 * b_rest, "{b_feed} vs {b_rest}");
    }

    #[test]
    fn limited_memory_optimiser_on_a_long_repeated_block() {
        // One 24-fold repeated real scalar: 1152 full parameters, beyond DENSE_BFGS_LIMIT.
        // μ is at least the largest real eigenvalue modulus, 0.8.
        let r = 24;
        let full = RealBlocks::from_channels(&vec![0; r]);
        assert!(full.nparams() > descent::DENSE_BFGS_LIMIT);
        let mut seed = 5;
        let x = CMat::from_fn(r, r, |i, j| {
            let v = rand_cmat(1, 1, &mut seed)[(0, 0)].re;
            Complex::new(if i == j { 1.0 } else { 0.0 } + 0.2 * v, 0.0)
        });
        let lam = CMat::from_fn(r, r, |i, j| {
            let v = if i == 0 {
                0.8
            } else {
                0.7 * ((i * 3 % 11) as f64 / 11.0 - 0.5)
            };
            Complex::new(if i == j { v } else { 0.0 }, 0.0)
        });
        let n = &x * lam * x.clone().try_inverse().unwrap();
        let plan = ScalingPlan::new(full.clone(), ScalingStructure::Auto);
        let diag = ScalingPlan::new(full.clone(), ScalingStructure::Diagonal);
        let bd = rs_mu_upper(diag.blocks_of(&[]), &n, None, 0.0)
            .unwrap()
            .value;
        let b = plan
            .bound(None, 0.0, f64::INFINITY, |b, w, t| {
                rs_mu_upper(b, &n, w, t).map(Some)
            })
            .unwrap()
            .unwrap();
        assert_eq!(b.theta.len(), full.nparams());
        assert!(
            b.value >= 0.8 - 1e-6 && b.value <= bd + 1e-9,
            "{} (diagonal {bd})",
            b.value
        );
    }

    #[test]
    fn scalar_real_mu_is_exact() {
        // One real scalar: μ(N) = |N| if N is real, 0 if N is not real (no real δ makes
        // 1 − Nδ = 0); the D,G bound reaches |Re N|-type values in between.
        let blocks = RealBlocks::from_channels(&[0]);
        let n = CMat::from_element(1, 1, Complex::new(-0.7, 0.0));
        let b = rs_mu_upper(&blocks, &n, None, 0.0).unwrap();
        assert!((b.value - 0.7).abs() < 1e-6, "{}", b.value);
        let n = CMat::from_element(1, 1, Complex::new(0.0, 2.0));
        let b = rs_mu_upper(&blocks, &n, None, 0.0).unwrap();
        assert!(b.value < 1e-3, "{}", b.value);
        // Complex-μ of a full-rank repeated block is bounded by the spectral radius-type
        // values: the bound is never below the real spectral radius.
        let blocks = RealBlocks::from_channels(&[0, 0]);
        let n = CMat::from_fn(2, 2, |i, j| {
            Complex::new([[0.5, 0.2], [0.1, -0.9]][i][j], 0.0)
        });
        let b = rs_mu_upper(&blocks, &n, None, 0.0).unwrap();
        let eig = nalgebra::DMatrix::from_fn(2, 2, |i, j| n[(i, j)].re)
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(
            b.value >= eig - 1e-9 && b.value <= eig + 1e-4,
            "{} vs {eig}",
            b.value
        );
    }
}
