//! Padé approximants of a pure delay `e^{-sτ}` (τ in seconds).
//!
//! The `[N/N]` approximant is `R_N(x) = P_N(−x) / P_N(x)`, `x = sτ`, with
//! `P_N(x) = Σ_{k=0}^{N} c_k x^k`, `c_k = (2N−k)! N! / ((2N)! k! (N−k)!)`
//! (so `c₀ = 1`; for `N = 3`: `(120 − 60x + 12x² − x³) / (120 + 60x + 12x² + x³)`).
//! `P_N(−x) = conj P_N(x)` on the imaginary axis, so `R_N` is all-pass.
//!
//! Numerics: the `c_k` are never formed from factorials (which overflow at 171!) but by
//! the ratio recurrence `c_{k+1} = c_k (N−k) / ((k+1)(2N−k))`, accumulated in logarithms.
//! The state-space realisation is built in the scaled variable `y = x/α` with
//! `α = c_N^{−1/N}` (≈ 4N/e for large N), where the coefficients of `P_N(αy)` run from 1 to
//! 1 through moderate values; time is rescaled at the end (`A, B ← A α/τ, B α/τ`).
//!
//! Accuracy (Golub & Van Loan, *Matrix Computations*, §11.3, Padé remainder for `e^z`):
//! `e^z − R(z) = (−1)^N z^{2N+1} / ((2N)! Q(z)) ∫₀¹ tᴺ (1−t)ᴺ e^{tz} dt`, `Q(z) = P_N(−z)`.
//! On the imaginary axis `|e^{tz}| = 1`, `∫ tᴺ(1−t)ᴺ dt = (N!)²/(2N+1)!`, so for every
//! `ωτ ≥ 0`: `|e^{−jωτ} − R_N(jωτ)| ≤ (N!)² / ((2N)! (2N+1)!) · (ωτ)^{2N+1} / |P_N(jωτ)|`,
//! tight as `ωτ → 0`. Since `|P_N(jωτ)| ≥ 1` (checked for N ≤ 8 in the tests), this implies
//! the classical `|e^{−jωτ} − R_N(jωτ)| ≤ (N!)² / ((2N)! (2N+1)!) · (ωτ)^{2N+1}`; both sides
//! being unimodular, the phase error is `2 asin(error / 2)`.

use faer::Mat;

use super::{Polynomial, TransferFunction, realize};
use crate::{LtiError, StateSpace};

fn check_delay(tau: f64) -> Result<(), LtiError> {
    if !tau.is_finite() || tau < 0.0 {
        return Err(LtiError::InvalidArgument(format!(
            "Padé approximation of a delay τ = {tau} s: τ must be finite and ≥ 0"
        )));
    }
    Ok(())
}

/// `ln c_k`, `k = 0..=N`, by the ratio recurrence (no factorials).
fn log_coefficients(order: usize) -> Vec<f64> {
    let n = order as f64;
    let mut out = Vec::with_capacity(order + 1);
    let mut l = 0.0;
    out.push(l);
    for k in 0..order {
        let k = k as f64;
        l += ((n - k) / ((k + 1.0) * (2.0 * n - k))).ln();
        out.push(l);
    }
    out
}

/// The coefficients `c_k` of `P_N(x) = Σ c_k x^k`, ASCENDING powers of `x = sτ`, `c₀ = 1`.
/// For `N ≳ 150` the last ones underflow to 0; use [`pade_state_space`] there.
pub fn pade_coefficients(order: usize) -> Vec<f64> {
    log_coefficients(order).into_iter().map(f64::exp).collect()
}

/// The `[N/N]` Padé approximant of `e^{−sτ}` as a transfer function in `s`, normalised so
/// that its largest denominator coefficient is 1 (computed in logarithms). Order 0, or
/// `τ = 0`, gives the constant 1. τ negative or non-finite: [`LtiError::InvalidArgument`].
///
/// For large `N` the coefficient spread of any polynomial form is enormous; prefer
/// [`pade_state_space`], which does not go through this polynomial.
pub fn pade(tau: f64, order: usize) -> Result<TransferFunction, LtiError> {
    check_delay(tau)?;
    if order == 0 || tau == 0.0 {
        return TransferFunction::gain(1.0);
    }
    let lt = tau.ln();
    // Coefficient of s^k is c_k τ^k.
    let logs: Vec<f64> = log_coefficients(order)
        .iter()
        .enumerate()
        .map(|(k, l)| l + k as f64 * lt)
        .collect();
    let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let den: Vec<f64> = logs.iter().rev().map(|l| (l - top).exp()).collect();
    let num: Vec<f64> = (0..=order)
        .rev()
        .map(|k| {
            let v = (logs[k] - top).exp();
            if k % 2 == 1 { -v } else { v }
        })
        .collect();
    TransferFunction::new(Polynomial::new(num), Polynomial::new(den))
}

/// The `[N/N]` Padé approximant of `e^{−sτ}` as a state-space system of order `N` (one
/// input `u1`, one output `y1`), realised in the scaled variable of the module doc and
/// balanced. Order 0, or `τ = 0`, gives the static gain 1.
pub fn pade_state_space(tau: f64, order: usize) -> Result<StateSpace, LtiError> {
    check_delay(tau)?;
    if order == 0 || tau == 0.0 {
        return StateSpace::static_gain(Mat::from_fn(1, 1, |_, _| 1.0));
    }
    let logs = log_coefficients(order);
    let log_alpha = -logs[order] / order as f64;
    // P_N(α y) = Σ e_k y^k, e_k = c_k α^k; e₀ = e_N = 1.
    let e: Vec<f64> = logs
        .iter()
        .enumerate()
        .map(|(k, l)| (l + k as f64 * log_alpha).exp())
        .collect();
    let den: Vec<f64> = e.iter().rev().copied().collect();
    let num: Vec<f64> = (0..=order)
        .rev()
        .map(|k| if k % 2 == 1 { -e[k] } else { e[k] })
        .collect();
    let (mut a, mut b, c, d) = realize::realise(
        &Polynomial::new(num),
        &Polynomial::new(den),
        "Padé approximant",
    )?;
    // R(y) realised; y = sτ/α: C (sτ/α I − A)⁻¹ B = C (sI − Aα/τ)⁻¹ (Bα/τ).
    let k = log_alpha.exp() / tau;
    for j in 0..order {
        for i in 0..order {
            a[(i, j)] *= k;
        }
        b[(j, 0)] *= k;
    }
    StateSpace::new(a, b, c, d)
}
