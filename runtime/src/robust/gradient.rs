//! The H∞ gain `‖F_u(M, Δ(δ))‖∞` at a parameter point and its analytic gradient in δ.
//!
//! At the peak frequency `ω*` let `σ = σ_max(F)`, `F = F_u(M(jω*), Δ)`, with unit singular
//! vectors `F v = σ u`. Differentiating `F = M₂₂ + M₂₁ Δ (I − M₁₁ Δ)⁻¹ M₁₂`, and using
//! `I + Δ (I − M₁₁ Δ)⁻¹ M₁₁ = (I − Δ M₁₁)⁻¹`,
//!
//! ```text
//!   dF = M₂₁ (I − Δ M₁₁)⁻¹ dΔ (I − M₁₁ Δ)⁻¹ M₁₂ = L dΔ R,
//! ```
//!
//! a rank structure through the two resolvents. For a simple `σ_max`,
//! `dσ = Re(uᴴ dF v) = Σ_j Re((uᴴ L)_j (R v)_j) dΔ_jj`, and `∂σ/∂δ_i` sums this over the
//! `r_i` channels `j` of parameter `i`. By the envelope theorem the frequency does not move
//! to first order, so this is the gradient of the H∞ norm wherever the peak is unique and
//! `σ_max` simple there; elsewhere it is one element of the Clarke subdifferential
//! (the ascent of [`super::wcgain`] only accepts steps that increase the norm).

use nalgebra::Complex;

use super::RobustError;
use super::small::{CMat, from_faer, from_real};
use crate::analysis::remove_hidden_zero_modes;
use crate::freqresp::FrequencyEvaluator;
use crate::norms::peak::top_triplet;
use crate::norms::{NormStatus, hinf_norm};
use crate::uncertain::UncertainSystem;

/// Singular values of `A` below this fraction of `σ_max(A)` are exact zeros (rounding gives
/// ~1e-17, non-normality ≥ 1e-14; the tolerance of `skychain analyze`).
const HIDDEN_TOL: f64 = 1e-15;

/// The gain of `F_u(M, Δ(δ))` at one δ.
#[derive(Debug, Clone, PartialEq)]
pub struct GainAtDelta {
    /// `‖F_u(M, Δ(δ))‖∞` (`+∞` when `F_u` is unstable or has a pole on the axis).
    pub value: f64,
    /// Peak frequency, rad/s (`f64::INFINITY` for a peak at infinity).
    pub omega: f64,
    /// `∂‖F_u‖∞/∂δ_i` (zeros when the gain is infinite).
    pub gradient: Vec<f64>,
}

/// Evaluates gains and δ-gradients of one uncertain system (the frequency evaluator of
/// `M` is built once).
#[derive(Debug, Clone)]
pub(crate) struct DeltaGain<'a> {
    sys: &'a UncertainSystem,
    ev: FrequencyEvaluator,
}

impl<'a> DeltaGain<'a> {
    pub(crate) fn new(sys: &'a UncertainSystem) -> Result<Self, RobustError> {
        Ok(Self {
            sys,
            ev: FrequencyEvaluator::new(sys.interconnection())?,
        })
    }

    /// `M(jω)` (`M(∞) = D` for `ω = ∞`).
    pub(crate) fn m_at(&self, omega: f64) -> Result<CMat, RobustError> {
        if omega.is_infinite() {
            Ok(from_real(self.ev.d()))
        } else {
            Ok(from_faer(self.ev.eval(omega)?.as_ref()))
        }
    }

    /// The gain only (no gradient). When the gain is not finite, the modes at s = 0 hidden in
    /// `F_u(M, Δ(δ))` (exact zero singular values of its `A`, see
    /// [`remove_hidden_zero_modes`]) are removed and the norm taken again: a
    /// non-minimal LFT realisation may have one that is hidden at every δ but, its left
    /// eigenvector depending on δ, not in `M` itself.
    pub(crate) fn value(&self, delta: &[f64]) -> Result<(f64, f64), RobustError> {
        let g = match self.sys.at_delta(delta) {
            Ok(g) => g,
            Err(crate::LtiError::IllPosed { .. }) => return Ok((f64::INFINITY, f64::INFINITY)),
            Err(e) => return Err(e.into()),
        };
        let h = match hinf_norm(&g) {
            Ok(h) if h.status == NormStatus::Finite => h,
            first => {
                let (r, removed) = remove_hidden_zero_modes(&g, HIDDEN_TOL)?;
                if removed == 0 { first? } else { hinf_norm(&r)? }
            }
        };
        Ok(match h.status {
            NormStatus::Finite => (h.value, h.omega_peak),
            _ => (f64::INFINITY, h.omega_peak),
        })
    }

    /// The gain and its gradient at `delta`.
    pub(crate) fn eval(&self, delta: &[f64]) -> Result<GainAtDelta, RobustError> {
        let k = self.sys.parameters().len();
        let (value, omega) = self.value(delta)?;
        if !value.is_finite() {
            return Ok(GainAtDelta {
                value,
                omega,
                gradient: vec![0.0; k],
            });
        }
        let gradient = match self.gradient_at(delta, omega) {
            // `M` has a pole at jω that `F_u(M, Δ(δ))` does not (a mode hidden at every δ,
            // e.g. an extra s = 0 state of a parameter-dependent block, where the peak is at
            // ω = 0): the gain is continuous in ω, so the gradient is that of a frequency
            // next to it; where `M` is singular there too, no direction (the ascent stops).
            Err(RobustError::Lti(crate::LtiError::Singular { .. })) => {
                let near = omega + 1e-6 * omega.abs().max(1.0);
                match self.gradient_at(delta, near) {
                    Err(RobustError::Lti(crate::LtiError::Singular { .. })) => vec![0.0; k],
                    other => other?,
                }
            }
            other => other?,
        };
        Ok(GainAtDelta {
            value,
            omega,
            gradient,
        })
    }

    /// `∂σ_max(F_u(M(jω), Δ(δ)))/∂δ` at a fixed frequency.
    pub(crate) fn gradient_at(&self, delta: &[f64], omega: f64) -> Result<Vec<f64>, RobustError> {
        let chans = self.sys.channels();
        let q = chans.len();
        let k = self.sys.parameters().len();
        let m = self.m_at(omega)?;
        let (pt, mt) = (m.nrows(), m.ncols());
        let (p, mi) = (pt - q, mt - q);
        if p == 0 || mi == 0 {
            return Ok(vec![0.0; k]);
        }
        let dvals: Vec<f64> = chans.iter().map(|&c| delta[c]).collect();
        let m11 = m.view((0, 0), (q, q)).into_owned();
        let m12 = m.view((0, q), (q, mi)).into_owned();
        let m21 = m.view((q, 0), (p, q)).into_owned();
        let m22 = m.view((q, q), (p, mi)).into_owned();
        let (one, zero) = (Complex::new(1.0, 0.0), Complex::new(0.0, 0.0));
        // I − M₁₁Δ (columns scaled) and I − ΔM₁₁ (rows scaled).
        let a = CMat::from_fn(q, q, |i, j| {
            (if i == j { one } else { zero }) - m11[(i, j)] * dvals[j]
        });
        let b = CMat::from_fn(q, q, |i, j| {
            (if i == j { one } else { zero }) - m11[(i, j)] * dvals[i]
        });
        let ill = || {
            RobustError::Lti(crate::LtiError::IllPosed {
                signals: Vec::new(),
                detail: format!("I − M₁₁(jω)Δ is singular at ω = {omega} rad/s"),
            })
        };
        let r = a.lu().solve(&m12).ok_or_else(ill)?; // (I − M₁₁Δ)⁻¹ M₁₂
        // L = M₂₁ (I − ΔM₁₁)⁻¹, i.e. Lᵀ = (I − ΔM₁₁)⁻ᵀ M₂₁ᵀ.
        let l = b
            .transpose()
            .lu()
            .solve(&m21.transpose())
            .ok_or_else(ill)?
            .transpose();
        // F = M₂₂ + M₂₁ Δ R.
        let dr = CMat::from_fn(q, mi, |i, j| r[(i, j)] * dvals[i]);
        let f = &m22 + &m21 * dr;
        let fm = faer::Mat::<faer::c64>::from_fn(p, mi, |i, j| {
            faer::c64::new(f[(i, j)].re, f[(i, j)].im)
        });
        let (_, u, v) = top_triplet(fm.as_ref())?;
        let to_na = |c: &faer::Col<faer::c64>| {
            nalgebra::DVector::<Complex<f64>>::from_fn(c.nrows(), |i, _| {
                Complex::new(c[i].re, c[i].im)
            })
        };
        let (uk, vk) = (to_na(&u), to_na(&v));
        let ul = uk.adjoint() * &l; // 1 × q
        let rv = &r * &vk; // q × 1
        let mut g = vec![0.0; k];
        for (j, &c) in chans.iter().enumerate() {
            g[c] += (ul[(0, j)] * rv[(j, 0)]).re;
        }
        Ok(g)
    }
}

/// `‖F_u(M, Δ(δ))‖∞`, its peak frequency and its δ-gradient (see the module documentation);
/// the gain is `+∞` (gradient zero) where `F_u` is unstable or ill-posed.
pub fn gain_and_gradient(sys: &UncertainSystem, delta: &[f64]) -> Result<GainAtDelta, RobustError> {
    DeltaGain::new(sys)?.eval(delta)
}
