//! The peak model of the descent's line search: a cheap lower bound of
//! `φ(θ) = max_{j,r} w_r ‖T_rj(θ)‖∞` near a point whose peak frequencies are known.
//!
//! For each scenario `j` and requirement `r` with `w_r > 0`, `σ_max(T_rj(jω))` is maximised
//! locally (`norms::peak::local_max_to`, on one Hessenberg evaluator of the scenario's
//! whole closed loop, cut to each requirement's channels) from each tracked
//! frequency of that pair; the model is the largest weighted value, and its gradient the
//! subgradient at that local peak (`objective.rs`). What the model skips is the
//! Hamiltonian test that makes a norm global: a local maximum of `σ_max` is attained, so
//! the model never exceeds `φ`, and it equals `φ` at the point whose peaks it tracks.
//! Stability is not modelled: the closed-loop and block abscissae are computed exactly,
//! and a point that is not stable enough has the model value `+∞`, as `φ` has.
//!
//! The BFGS line search (`bfgs.rs`) brackets on the model and evaluates `φ` only at the
//! end point; when the exact norm finds a peak the model missed, [`merge`] adds its
//! frequency to the tracked set and the bracketing runs again.

use rayon::prelude::*;

use super::SynthesisError;
use super::objective::abscissa_skipping;
use super::problem::TuningProblem;
use crate::freqresp::FrequencyEvaluator;
use crate::norms::HinfNorm;
use crate::norms::peak::local_max_to;

/// Per scenario, per requirement: the tracked frequencies (rad/s, `∞` for the peak at
/// infinity).
pub(crate) type PeakSet = Vec<Vec<Vec<f64>>>;

/// The tracked set of one exact evaluation (`peaks[j][r]` its peak frequencies).
pub(crate) fn peak_set(peaks: &[Vec<f64>]) -> PeakSet {
    peaks
        .iter()
        .map(|s| s.iter().map(|&w| vec![w]).collect())
        .collect()
}

/// Relative bracket width of the model's peak search: `σ_max` is flat at a peak, so its
/// value is then exact to about the square of this (times the peak's sharpness).
const PEAK_WIDTH: f64 = 1e-8;
/// A model peak below this fraction of its tracked frequency has drifted towards `ω = 0`.
const NEAR_ZERO: f64 = 1e-3;

/// At most this many tracked frequencies per scenario and requirement (a point's own
/// peak first, then the oldest learnt).
const MAX_TRACKED: usize = 6;

/// Two tracked frequencies closer than this (relative) are the same peak.
const SAME_PEAK: f64 = 1e-6;

/// Adds to `base` the frequencies of `found` it does not track yet (up to `MAX_TRACKED`);
/// whether any was added.
/// Sets of different shapes (another scenario count) are left alone.
pub(crate) fn merge(base: &mut PeakSet, found: &PeakSet) -> bool {
    if base.len() != found.len() {
        return false;
    }
    let mut added = false;
    for (bs, fs) in base.iter_mut().zip(found) {
        if bs.len() != fs.len() {
            return false;
        }
        for (b, f) in bs.iter_mut().zip(fs) {
            for &w in f {
                let known = b.iter().any(|&v| {
                    v == w || (v.is_finite() && (v - w).abs() <= SAME_PEAK * v.abs().max(w.abs()))
                });
                if !known && !w.is_nan() && b.len() < MAX_TRACKED {
                    b.push(w);
                    added = true;
                }
            }
        }
    }
    added
}

/// The best modelled term of one scenario.
struct Term {
    value: f64,
    requirement: usize,
    norm: HinfNorm,
}

enum ScenarioModel {
    /// Not stable enough: `φ = +∞`.
    Unstable,
    /// No modelled requirement (every weight zero).
    Empty,
    Best(Box<(super::closed_loop::ClosedLoop, Term)>),
}

impl TuningProblem {
    /// The peak model `(φ̃, ∇φ̃)` at `theta` for the per-requirement `weights` and the
    /// tracked frequencies `peaks` (module documentation); `φ̃ = +∞` (empty gradient) where
    /// the point is not stable enough. `None` when the model cannot be formed (a tracked
    /// set of another shape, a numerical failure): the caller then evaluates `φ`.
    pub(crate) fn peak_model(
        &self,
        theta: &[f64],
        weights: &[f64],
        peaks: &PeakSet,
    ) -> Result<Option<(f64, Vec<f64>)>, SynthesisError> {
        if peaks.len() != self.plants().len() {
            return Ok(None);
        }
        match self.try_peak_model(theta, weights, peaks) {
            Ok(v) => Ok(v),
            Err(SynthesisError::Lti(_)) => Ok(None),
            Err(e) => Err(e),
        }
    }

    fn try_peak_model(
        &self,
        theta: &[f64],
        weights: &[f64],
        peaks: &PeakSet,
    ) -> Result<Option<(f64, Vec<f64>)>, SynthesisError> {
        let (kstab, _) = self.block_stability(theta, false)?;
        if kstab >= 0.0 {
            return Ok(Some((f64::INFINITY, Vec::new())));
        }
        let decay = self.min_decay();
        let one = |(p, tracked): (&super::closed_loop::PartitionedPlant, &Vec<Vec<f64>>)| {
            self.scenario_model(p, tracked, theta, weights, decay)
        };
        let pairs: Vec<_> = self.plants().iter().zip(peaks).collect();
        let per: Vec<Option<ScenarioModel>> = if pairs.len() > 1 {
            pairs.into_par_iter().map(one).collect::<Result<_, _>>()?
        } else {
            pairs.into_iter().map(one).collect::<Result<_, _>>()?
        };
        let mut best: Option<(super::closed_loop::ClosedLoop, Term)> = None;
        for m in per {
            match m {
                None => return Ok(None),
                Some(ScenarioModel::Unstable) => return Ok(Some((f64::INFINITY, Vec::new()))),
                Some(ScenarioModel::Empty) => {}
                Some(ScenarioModel::Best(b)) => {
                    if best.as_ref().is_none_or(|old| b.1.value > old.1.value) {
                        best = Some(*b);
                    }
                }
            }
        }
        let Some((cl, t)) = best else {
            return Ok(None);
        };
        let req = &self.requirements()[t.requirement];
        let gm = cl.hinf_gradient_m(&req.inputs, &req.outputs, &t.norm)?;
        let w = weights[t.requirement];
        let g = self.pullback_m(theta, gm.as_ref())?;
        Ok(Some((t.value, g.iter().map(|x| w * x).collect())))
    }

    /// One scenario of the model: `None` when a modelled requirement tracks no frequency.
    fn scenario_model(
        &self,
        plant: &super::closed_loop::PartitionedPlant,
        tracked: &[Vec<f64>],
        theta: &[f64],
        weights: &[f64],
        decay: f64,
    ) -> Result<Option<ScenarioModel>, SynthesisError> {
        let cl = self.close(plant, theta)?;
        if cl.ncl > 0
            && abscissa_skipping(cl.a(), self.hidden_zero_modes(), self.max_radius())? + decay
                >= 0.0
        {
            return Ok(Some(ScenarioModel::Unstable));
        }
        if tracked.len() != self.requirements().len() {
            return Ok(None);
        }
        // One Hessenberg reduction of the whole closed loop serves every requirement.
        let ev = FrequencyEvaluator::new(&cl.system()?)?;
        // The requirements are independent: in parallel, as the exact norms are.
        let terms: Vec<Option<Term>> = (0..self.requirements().len())
            .into_par_iter()
            .filter(|&r| weights[r] > 0.0)
            .map(|r| self.requirement_model(&ev, r, &tracked[r], weights[r]))
            .collect::<Result<_, _>>()?;
        let mut best: Option<Term> = None;
        for t in terms {
            let Some(t) = t else {
                return Ok(None);
            };
            if best.as_ref().is_none_or(|b| t.value > b.value) {
                best = Some(t);
            }
        }
        Ok(Some(match best {
            Some(t) => ScenarioModel::Best(Box::new((cl, t))),
            None => ScenarioModel::Empty,
        }))
    }

    /// One requirement of the model, on the evaluator `all` of the whole closed loop
    /// (`None`: no tracked frequency, or a peak drawn towards `ω = 0`, where the closed
    /// loop's hidden zero modes, which the exact norm removes first, make the response
    /// meaningless).
    fn requirement_model(
        &self,
        all: &FrequencyEvaluator,
        r: usize,
        tracked: &[f64],
        w: f64,
    ) -> Result<Option<Term>, SynthesisError> {
        let req = &self.requirements()[r];
        if tracked.is_empty() {
            return Ok(None);
        }
        let ev = all.channels(&req.inputs, &req.outputs)?;
        let mut top = (f64::NEG_INFINITY, f64::NAN);
        for &om in tracked {
            let (s, at) = if om.is_infinite() {
                (crate::norms::peak::sigma_max(&ev, om)?, om)
            } else {
                let lp = local_max_to(&ev, om, 1e-3 * om.max(1e-6), PEAK_WIDTH)?;
                if self.hidden_zero_modes() && (lp.omega.is_nan() || lp.omega < NEAR_ZERO * om) {
                    return Ok(None);
                }
                (lp.sigma, lp.omega)
            };
            if s > top.0 {
                top = (s, at);
            }
        }
        let (_, om) = top;
        let norm = HinfNorm::attained(&ev, om)?;
        if !norm.value.is_finite() {
            return Ok(None);
        }
        Ok(Some(Term {
            value: w * norm.value,
            requirement: r,
            norm,
        }))
    }
}
