//! Evaluation of the requirements at a parameter vector, and their Clarke subgradients.
//!
//! For requirement `r` and scenario `j` the value is `‖T_rj‖∞`, the H∞ norm of the
//! selected closed-loop channels ([`crate::norms::hinf_norm_with`]); a closed loop with a
//! pole in `Re s ≥ −decay`, or a stable-required block with a pole in `Re s ≥ −margin`,
//! makes every value `+∞`. Per requirement the value is the max over scenarios.
//!
//! Subgradient (Apkarian–Noll 2006; Lewis–Overton for the eigenvalue): at the peak
//! frequency `ω` with top singular triplet `T(jω) v = σ u`, `dσ = Re(uᴴ dT v)` and, with
//! `X = (jωI − A_cl)⁻¹` and `dΦ = L dM R` (`closed_loop.rs`),
//! ```text
//!   dT = [C_cl X  I] dΦ [X B_cl; I]   ⇒   ∂σ/∂M = Re(αᵀ ∘ β),
//!   αᵀ = [ũᴴ C_cl X, ũᴴ] L,   β = R [X B_cl ṽ; ṽ],
//! ```
//! (`ũ`, `ṽ` the singular vectors embedded in the full `z`, `w`), then chained with
//! `∂(A, B, C, D)/∂θ` of every block ([`super::tunable::TunableBlock::pullback`]). At
//! `ω = ∞` the `X` terms vanish. When the top singular value is simple and the peak
//! unique this is the gradient; otherwise it is one element of the Clarke subdifferential.
//! The spectral abscissa `α = Re λ_max(A_cl)` has `dλ = wᵀ dA_cl x / (wᵀ x)` (`x`, `w` right
//! and left eigenvectors), `dA_cl = L_A dM R_A` (the state rows of `L`, columns of `R`).

use std::sync::{Arc, Mutex};

use faer::linalg::solvers::Solve;
use faer::{Col, Mat, MatRef, c64};
use rayon::prelude::*;

use super::SynthesisError;
use super::closed_loop::{ClosedLoop, PartitionedPlant, split_gradient};
use super::problem::TuningProblem;
use super::tunable::BlockMatrices;
use crate::LtiError;
use crate::analysis::remove_hidden_zero_modes;
use crate::norms::{HinfNorm, HinfOptions, NormStatus, hinf_norm_with};

/// The requirement values at one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct RequirementValues {
    /// Per requirement: the max over scenarios of the H∞ norm (`+∞` if not stable enough).
    pub values: Vec<f64>,
    /// Per requirement: the scenario attaining it.
    pub worst_scenario: Vec<usize>,
    /// Per requirement: the peak frequency (rad/s) in that scenario (`∞` at `ω = ∞`, NaN
    /// never: `0` when unstable).
    pub peak_frequency: Vec<f64>,
    /// The stability measure `max(α_cl + decay, α_K + margin)` over scenarios and
    /// stable-required blocks: the point is admissible iff it is `< 0`.
    pub stability: f64,
}

/// Values and, per requirement, a subgradient with respect to `θ`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PointEvaluation {
    pub values: RequirementValues,
    /// Per requirement (empty when gradients were not asked for or the point is unstable).
    pub gradients: Vec<Vec<f64>>,
    /// The other scenarios near a requirement's worst (value at least `NEAR_WORST` times
    /// it), with their gradients: `(requirement, scenario, value, gradient)` (only with
    /// gradients).
    pub near_worst: Vec<(usize, usize, f64, Vec<f64>)>,
    /// Number of H∞ norm evaluations done.
    pub norm_evaluations: usize,
    /// Per scenario, per requirement: the peak frequency of its norm (rad/s, `∞` for the
    /// peak at infinity; empty for a scenario that was not stable enough to take norms).
    pub peaks: Vec<Vec<f64>>,
}

/// A scenario whose requirement value is at least this fraction of the worst scenario's
/// is a piece of the descent's SQP step too (`PointEvaluation::near_worst`).
const NEAR_WORST: f64 = 0.9;

/// The H∞ tolerance of the optimiser's norm evaluations: the default (`1e-10`), that of
/// `analyze` and `robust`. (At `1e-9` the optimiser of S&P Example 2.11 once settled where
/// the level test missed a low-frequency peak `8·10⁻⁶` above the value it returned; the
/// level test's lone-eigenvalue rule, `norms::hamiltonian`, now finds that peak at any
/// tolerance.)
pub(crate) fn norm_options() -> HinfOptions {
    HinfOptions::default()
}

fn eig_err(e: impl std::fmt::Debug) -> SynthesisError {
    SynthesisError::Lti(LtiError::Decomposition {
        algorithm: "eigendecomposition (spectral abscissa gradient)".into(),
        detail: format!("{e:?}"),
    })
}

/// Eigenvalues with `|λ| ≤ ZERO_POLE_TOL · max|λ|` are exact zeros when hidden zero modes
/// are tolerated (see [`TuningProblem::with_hidden_zero_modes`]).
const ZERO_POLE_TOL: f64 = 1e-9;
/// Relative tolerance of [`remove_hidden_zero_modes`] (as `skychain analyze`).
const HIDDEN_TOL: f64 = 1e-15;

/// Whether eigenvalue `z` is left out of the abscissa (`skip_zero`: a hidden zero mode).
fn skipped(z: c64, skip_zero: bool, scale: f64) -> bool {
    skip_zero && z.norm() <= ZERO_POLE_TOL * scale
}

fn modulus_scale(ev: &[c64]) -> f64 {
    ev.iter().map(|z| z.norm()).fold(0.0, f64::max)
}

fn abscissa(a: MatRef<'_, f64>) -> Result<f64, SynthesisError> {
    abscissa_skipping(a, false, f64::INFINITY)
}

/// The spectral abscissa of `a` (hidden zero modes left out when `skip_zero`), or `+∞`
/// when a pole lies at `|λ| ≥ max_radius` (not admissible: [`TuningProblem::with_max_radius`]).
pub(super) fn abscissa_skipping(
    a: MatRef<'_, f64>,
    skip_zero: bool,
    max_radius: f64,
) -> Result<f64, SynthesisError> {
    if a.nrows() == 0 {
        return Ok(f64::NEG_INFINITY);
    }
    let ev = crate::eig::real_eigenvalues(a, "closed-loop A")?;
    let scale = modulus_scale(&ev);
    if scale >= max_radius {
        return Ok(f64::INFINITY);
    }
    let alpha = ev
        .iter()
        .filter(|z| !skipped(**z, skip_zero, scale))
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max);
    if alpha.is_nan() {
        return Err(eig_err("non-finite eigenvalue"));
    }
    Ok(alpha)
}

/// `α(A)` and `∂α/∂A = Re(w xᵀ)/(wᵀ x)` for the eigenvalue of largest real part.
fn abscissa_with_gradient(a: MatRef<'_, f64>) -> Result<(f64, Mat<f64>), SynthesisError> {
    abscissa_with_gradient_skipping(a, false)
}

/// [`abscissa_with_gradient`] leaving out hidden zero modes when `skip_zero` (`−∞` and a
/// zero gradient when every eigenvalue is left out).
fn abscissa_with_gradient_skipping(
    a: MatRef<'_, f64>,
    skip_zero: bool,
) -> Result<(f64, Mat<f64>), SynthesisError> {
    let n = a.nrows();
    let pick = |s: &[c64]| {
        let scale = modulus_scale(s);
        (0..s.len())
            .filter(|&i| !skipped(s[i], skip_zero, scale))
            .max_by(|&i, &j| {
                s[i].re
                    .total_cmp(&s[j].re)
                    .then(s[i].im.total_cmp(&s[j].im))
            })
    };
    if n == 0 {
        return Err(eig_err("empty matrix"));
    }
    let Some(t) = crate::eig::eigen_triple(a, "closed-loop A", pick)? else {
        return Ok((f64::NEG_INFINITY, Mat::zeros(n, n)));
    };
    let (x, w, den) = (&t.right, &t.left, t.dot);
    let scale = w.norm_l2() * x.norm_l2();
    if den.norm().is_nan() || den.norm() <= 1e-300 * scale.max(1.0) {
        return Err(eig_err(
            "defective eigenvalue (orthogonal left and right eigenvectors)",
        ));
    }
    let g = Mat::from_fn(n, n, |i, j| (w[i] * x[j] / den).re);
    Ok((t.value.re, g))
}

impl ClosedLoop {
    /// `∂σ/∂M` at the peak `norm` of the channels `inputs → outputs` (module doc).
    pub(super) fn hinf_gradient_m(
        &self,
        inputs: &[usize],
        outputs: &[usize],
        norm: &HinfNorm,
    ) -> Result<Mat<f64>, SynthesisError> {
        let (ncl, mw, pz) = (self.ncl, self.mw, self.pz);
        let mut ut = vec![c64::new(0.0, 0.0); pz];
        for (k, &i) in outputs.iter().enumerate() {
            ut[i] = norm.output_direction[k];
        }
        let mut vt = vec![c64::new(0.0, 0.0); mw];
        for (k, &j) in inputs.iter().enumerate() {
            vt[j] = norm.input_direction[k];
        }
        let phi = &self.phi;
        // ℓ = [ũᴴ C X, ũᴴ] and r = [X B ṽ; ṽ].
        let mut ell = vec![c64::new(0.0, 0.0); ncl + pz];
        let mut r = vec![c64::new(0.0, 0.0); ncl + mw];
        for i in 0..pz {
            ell[ncl + i] = ut[i].conj();
        }
        r[ncl..].copy_from_slice(&vt);
        if norm.omega_peak.is_finite() && ncl > 0 {
            let w = norm.omega_peak;
            let z = Mat::<c64>::from_fn(ncl, ncl, |i, j| {
                let d = if i == j {
                    c64::new(0.0, w)
                } else {
                    c64::new(0.0, 0.0)
                };
                d - c64::new(phi[(i, j)], 0.0)
            });
            let bv = Mat::<c64>::from_fn(ncl, 1, |i, _| {
                (0..mw).map(|j| vt[j] * phi[(i, ncl + j)]).sum()
            });
            let cu = Mat::<c64>::from_fn(ncl, 1, |i, _| {
                (0..pz).map(|k| ut[k].conj() * phi[(ncl + k, i)]).sum()
            });
            let lu = z.partial_piv_lu();
            let xb = lu.solve(&bv);
            let yl = lu.solve_transpose(&cu);
            for i in 0..ncl {
                if ![xb[(i, 0)], yl[(i, 0)]]
                    .iter()
                    .all(|z| z.re.is_finite() && z.im.is_finite())
                {
                    return Err(SynthesisError::Lti(LtiError::Singular {
                        context: "subgradient: resolvent (jωI − A_cl)".into(),
                        detail: format!("ω = {w} is a closed-loop pole"),
                    }));
                }
                r[i] = xb[(i, 0)];
                ell[i] = yl[(i, 0)];
            }
        }
        let (l, rm) = (&self.l, &self.r);
        let alpha: Vec<c64> = (0..l.ncols())
            .map(|k| (0..l.nrows()).map(|i| ell[i] * l[(i, k)]).sum())
            .collect();
        let beta: Vec<c64> = (0..rm.nrows())
            .map(|j| (0..rm.ncols()).map(|i| r[i] * rm[(j, i)]).sum())
            .collect();
        Ok(Mat::from_fn(alpha.len(), beta.len(), |k, j| {
            (alpha[k] * beta[j]).re
        }))
    }

    /// `α(A_cl)` and `∂α/∂M` (hidden zero modes left out when `skip_zero`).
    fn abscissa_gradient_m(&self, skip_zero: bool) -> Result<(f64, Mat<f64>), SynthesisError> {
        let (alpha, ga) = abscissa_with_gradient_skipping(self.a(), skip_zero)?;
        let ncl = self.ncl;
        // ∂α/∂M = L_Aᵀ (∂α/∂A) R_Aᵀ.
        let la = self.l.as_ref().subrows(0, ncl);
        let ra = self.r.as_ref().subcols(0, ncl);
        let g = la.transpose() * ga.as_ref() * ra.transpose();
        Ok((alpha, g))
    }
}

/// Per-scenario data of one evaluation.
struct ScenarioEvaluation {
    cl: ClosedLoop,
    alpha: f64,
    norms: Vec<HinfNorm>,
}

/// What [`NormMemo`] keeps of a scenario: the closed loop's stability abscissa (with the
/// decay) and the requirements' norms (empty when not stable enough to take them).
#[derive(Debug, Clone)]
struct ScenarioMemo {
    alpha: f64,
    norms: Vec<HinfNorm>,
}

/// The per-scenario results of the last point evaluated, by `θ` (bitwise). The optimiser
/// returns to the point it stands on: a descent cycle, a continuation step and the local
/// model's cutting planes start where the previous step ended, whose norms the line search
/// took already (only the weights of `φ` or the gradients asked for differ). The results
/// are those of a fresh evaluation, bit for bit; a copy of the problem starts empty.
#[derive(Debug, Default)]
pub(crate) struct NormMemo(Mutex<Option<Kept>>);

/// `θ` and what [`NormMemo`] keeps of each scenario there.
type Kept = (Vec<f64>, Arc<Vec<ScenarioMemo>>);

impl Clone for NormMemo {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl NormMemo {
    fn get(&self, theta: &[f64]) -> Option<Arc<Vec<ScenarioMemo>>> {
        let kept = self.0.lock().ok()?;
        let (t, m) = kept.as_ref()?;
        let same =
            t.len() == theta.len() && t.iter().zip(theta).all(|(a, b)| a.to_bits() == b.to_bits());
        same.then(|| Arc::clone(m))
    }

    fn put(&self, theta: &[f64], per: Vec<ScenarioMemo>) {
        if let Ok(mut kept) = self.0.lock() {
            *kept = Some((theta.to_vec(), Arc::new(per)));
        }
    }
}

impl TuningProblem {
    /// The closed-loop transfer of a requirement, cleared of its hidden zero modes when
    /// they are tolerated.
    pub(super) fn requirement_transfer(
        &self,
        cl: &ClosedLoop,
        inputs: &[usize],
        outputs: &[usize],
    ) -> Result<crate::StateSpace, SynthesisError> {
        let sys = cl.select(inputs, outputs)?;
        if self.hidden_zero_modes() {
            Ok(remove_hidden_zero_modes(&sys, HIDDEN_TOL)?.0)
        } else {
            Ok(sys)
        }
    }

    /// The pullback of per-block gradients `∂φ/∂M` to `∂φ/∂θ`.
    pub(super) fn pullback_m(
        &self,
        theta: &[f64],
        gm: MatRef<'_, f64>,
    ) -> Result<Vec<f64>, SynthesisError> {
        let blocks = self.blocks_at(theta)?;
        let per_block = split_gradient(gm, &blocks);
        Ok(self.pullback_blocks(theta, &per_block))
    }

    fn pullback_blocks(&self, theta: &[f64], per_block: &[BlockMatrices]) -> Vec<f64> {
        let margin = self.controller_margin();
        let mut g = Vec::with_capacity(self.nparams());
        for ((b, r), gb) in self
            .blocks()
            .iter()
            .zip(self.parameter_ranges())
            .zip(per_block)
        {
            g.extend(b.pullback(&theta[r], margin, gb));
        }
        g
    }

    /// The stability measure of the blocks alone: `max α(Aᵢ) + margin` over the blocks
    /// that must be stable (`−∞` if none), with its gradient if asked.
    pub(super) fn block_stability(
        &self,
        theta: &[f64],
        with_gradient: bool,
    ) -> Result<(f64, Option<Vec<f64>>), SynthesisError> {
        let blocks = self.blocks_at(theta)?;
        let margin = self.controller_margin();
        let mut best = (f64::NEG_INFINITY, None);
        for (i, (tb, bm)) in self.blocks().iter().zip(&blocks).enumerate() {
            if !tb.requires_stability() {
                continue;
            }
            let a = abscissa(bm.a.as_ref())? + margin;
            if a > best.0 {
                best = (a, Some(i));
            }
        }
        let grad = match (with_gradient, best.1) {
            (true, Some(i)) => {
                let (_, ga) = abscissa_with_gradient(blocks[i].a.as_ref())?;
                let mut per_block: Vec<BlockMatrices> = blocks
                    .iter()
                    .map(|b| BlockMatrices::zeros(b.a.nrows(), b.d.ncols(), b.d.nrows()))
                    .collect();
                per_block[i].a = ga;
                Some(self.pullback_blocks(theta, &per_block))
            }
            (true, None) => Some(vec![0.0; self.nparams()]),
            _ => None,
        };
        Ok((best.0, grad))
    }

    /// The stability measure `max(α(A_cl,j) + decay, α(Aᵢ) + margin)` (admissible iff
    /// `< 0`) and its gradient with respect to `θ` (a subgradient where it is not smooth).
    pub fn stability_measure(&self, theta: &[f64]) -> Result<(f64, Vec<f64>), SynthesisError> {
        let decay = self.min_decay();
        let per: Vec<Result<(f64, Mat<f64>), SynthesisError>> = self
            .plants()
            .par_iter()
            .map(|p| {
                let cl = self.close(p, theta)?;
                if cl.ncl == 0 {
                    let sz = (cl.l.ncols(), cl.r.nrows());
                    return Ok((f64::NEG_INFINITY, Mat::zeros(sz.0, sz.1)));
                }
                let (a, g) = cl.abscissa_gradient_m(self.hidden_zero_modes())?;
                Ok((a + decay, g))
            })
            .collect();
        let mut best: Option<(f64, Mat<f64>)> = None;
        for r in per {
            let (a, g) = r?;
            if best.as_ref().is_none_or(|b| a > b.0) {
                best = Some((a, g));
            }
        }
        let (acl, gm) = best.expect("a problem has at least one scenario");
        let (ak, gk) = self.block_stability(theta, true)?;
        if ak > acl {
            Ok((ak, gk.expect("gradient was asked for")))
        } else if acl == f64::NEG_INFINITY {
            Ok((acl, vec![0.0; self.nparams()]))
        } else {
            Ok((acl, self.pullback_m(theta, gm.as_ref())?))
        }
    }

    /// The requirement values at `theta` (no gradients).
    pub fn evaluate(&self, theta: &[f64]) -> Result<RequirementValues, SynthesisError> {
        Ok(self.evaluate_point(theta, false)?.values)
    }

    /// The requirement values and, per requirement, a subgradient with respect to `θ`
    /// (empty vectors when the point is not admissible: values are then `+∞`).
    pub fn subgradients(
        &self,
        theta: &[f64],
    ) -> Result<(RequirementValues, Vec<Vec<f64>>), SynthesisError> {
        let e = self.evaluate_point(theta, true)?;
        Ok((e.values, e.gradients))
    }

    pub(crate) fn evaluate_point(
        &self,
        theta: &[f64],
        with_gradients: bool,
    ) -> Result<PointEvaluation, SynthesisError> {
        let nreq = self.requirements().len();
        let decay = self.min_decay();
        let (kstab, _) = self.block_stability(theta, false)?;
        let unstable = |stability: f64, count: usize| PointEvaluation {
            values: RequirementValues {
                values: vec![f64::INFINITY; nreq],
                worst_scenario: vec![0; nreq],
                peak_frequency: vec![0.0; nreq],
                stability,
            },
            gradients: Vec::new(),
            near_worst: Vec::new(),
            norm_evaluations: count,
            peaks: Vec::new(),
        };
        if kstab >= 0.0 {
            return Ok(unstable(kstab, 0));
        }
        let opts = norm_options();
        let memo = self.memo.get(theta);
        // A scenario's evaluation and the number of norms it took.
        let one = |(j, p): (usize, &PartitionedPlant)| -> Result<(ScenarioEvaluation, usize), SynthesisError> {
            let cl = self.close(p, theta)?;
            if let Some(m) = memo.as_deref().map(|m| &m[j]) {
                let (alpha, norms) = (m.alpha, m.norms.clone());
                return Ok((ScenarioEvaluation { cl, alpha, norms }, 0));
            }
            let alpha =
                abscissa_skipping(cl.a(), self.hidden_zero_modes(), self.max_radius())? + decay;
            if alpha >= 0.0 {
                let norms = Vec::new();
                return Ok((ScenarioEvaluation { cl, alpha, norms }, 0));
            }
            // The requirements' norms are independent: in parallel (a single scenario,
            // e.g. the first round of a robust tuning, has no other parallelism).
            let norms = self
                .requirements()
                .par_iter()
                .map(|r| {
                    Ok(hinf_norm_with(
                        &self.requirement_transfer(&cl, &r.inputs, &r.outputs)?,
                        &opts,
                    )?)
                })
                .collect::<Result<Vec<_>, SynthesisError>>()?;
            let count = norms.len();
            Ok((ScenarioEvaluation { cl, alpha, norms }, count))
        };
        let done: Vec<(ScenarioEvaluation, usize)> = if self.plants().len() > 1 {
            self.plants()
                .par_iter()
                .enumerate()
                .map(one)
                .collect::<Result<_, _>>()?
        } else {
            self.plants()
                .iter()
                .enumerate()
                .map(one)
                .collect::<Result<_, _>>()?
        };
        let count: usize = done.iter().map(|(_, c)| c).sum();
        let per: Vec<ScenarioEvaluation> = done.into_iter().map(|(s, _)| s).collect();
        if memo.is_none() {
            let kept = per
                .iter()
                .map(|s| ScenarioMemo {
                    alpha: s.alpha,
                    norms: s.norms.clone(),
                })
                .collect();
            self.memo.put(theta, kept);
        }
        let stability = per.iter().map(|s| s.alpha).fold(kstab, f64::max);
        if stability >= 0.0 {
            return Ok(unstable(stability, count));
        }
        let mut values = vec![f64::NEG_INFINITY; nreq];
        let mut worst = vec![0; nreq];
        for (j, s) in per.iter().enumerate() {
            for (r, n) in s.norms.iter().enumerate() {
                let v = if n.status == NormStatus::Finite {
                    n.value
                } else {
                    f64::INFINITY
                };
                if v > values[r] {
                    values[r] = v;
                    worst[r] = j;
                }
            }
        }
        let peak_frequency = (0..nreq)
            .map(|r| per[worst[r]].norms[r].omega_peak)
            .collect();
        let mut gradients = Vec::new();
        let mut near_worst = Vec::new();
        if with_gradients && values.iter().all(|v| v.is_finite()) {
            for (r, req) in self.requirements().iter().enumerate() {
                let s = &per[worst[r]];
                let gm =
                    s.cl.hinf_gradient_m(&req.inputs, &req.outputs, &s.norms[r])?;
                gradients.push(self.pullback_m(theta, gm.as_ref())?);
                for (j, s) in per.iter().enumerate() {
                    let v = s.norms[r].value;
                    if j != worst[r] && v >= NEAR_WORST * values[r] {
                        let gm =
                            s.cl.hinf_gradient_m(&req.inputs, &req.outputs, &s.norms[r])?;
                        near_worst.push((r, j, v, self.pullback_m(theta, gm.as_ref())?));
                    }
                }
            }
        }
        Ok(PointEvaluation {
            values: RequirementValues {
                values,
                worst_scenario: worst,
                peak_frequency,
                stability,
            },
            gradients,
            near_worst,
            norm_evaluations: count,
            peaks: per
                .iter()
                .map(|s| s.norms.iter().map(|n| n.omega_peak).collect())
                .collect(),
        })
    }
}

/// The top singular triplet `(σ, u, v)` of a complex matrix (shared with the norms).
fn top_triplet(g: &Mat<c64>) -> Result<(f64, Col<c64>, Col<c64>), SynthesisError> {
    Ok(crate::norms::peak::top_triplet(g.as_ref())?)
}

/// The maximiser of `σ_max(G(jω))` on `[lo, hi]` by golden-section search in `ln ω`
/// (a grid peak is refined to the local maximum it brackets, so that its plane is exact).
fn refine_peak(
    ev: &crate::freqresp::FrequencyEvaluator,
    lo: f64,
    hi: f64,
) -> Result<f64, SynthesisError> {
    let sigma = |x: f64| -> Result<f64, SynthesisError> { Ok(top_triplet(&ev.eval(x.exp())?)?.0) };
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo.ln(), hi.ln());
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (sigma(c)?, sigma(d)?);
    for _ in 0..48 {
        if b - a < 1e-9 * (1.0 + a.abs()) {
            break;
        }
        if fc >= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = sigma(c)?;
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = sigma(d)?;
        }
    }
    Ok(if fc >= fd { c.exp() } else { d.exp() })
}

/// At most this many grid peaks per requirement and scenario.
const MAX_GRID_PEAKS: usize = 12;
/// Grid peaks below this fraction of the norm are left out.
const GRID_PEAK_FRACTION: f64 = 0.5;

impl TuningProblem {
    /// The cutting planes of the Apkarian–Noll local model at `theta` (see
    /// `local_model.rs`): for every scenario and every requirement with a positive
    /// weight, the exact H∞ peak and the local maxima of `σ_max` on a logarithmic grid
    /// spanning the closed-loop pole frequencies, each scaled by the weight. Returns the
    /// planes and the number of H∞ norm evaluations.
    pub(crate) fn peak_planes(
        &self,
        theta: &[f64],
        weights: &[f64],
    ) -> Result<(Vec<super::local_model::Plane>, usize), SynthesisError> {
        use super::local_model::Plane;
        use crate::freqresp::{FrequencyEvaluator, logspace};
        let opts = norm_options();
        let memo = self.memo.get(theta);
        let per: Vec<Result<(Vec<Plane>, usize), SynthesisError>> = self
            .plants()
            .par_iter()
            .enumerate()
            .map(|(j, p)| {
                let cl = self.close(p, theta)?;
                let poles = if cl.ncl > 0 {
                    crate::eig::real_eigenvalues(cl.a(), "closed-loop A")?
                } else {
                    Vec::new()
                };
                let scale = modulus_scale(&poles);
                let mods: Vec<f64> = poles
                    .iter()
                    .filter(|z| !skipped(**z, self.hidden_zero_modes(), scale))
                    .map(|z| z.norm())
                    .filter(|&m| m > 0.0)
                    .collect();
                let lo = mods.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = mods.iter().copied().fold(0.0, f64::max);
                let (lo, hi) = if lo.is_finite() && hi > 0.0 {
                    (0.1 * lo, 10.0 * hi)
                } else {
                    (1e-2, 1e2)
                };
                let decades = (hi / lo).log10().max(1.0);
                let npts = ((12.0 * decades) as usize).clamp(24, 240);
                let grid = logspace(lo.log10(), hi.log10(), npts);
                let mut planes = Vec::new();
                let mut count = 0;
                for (r, (req, &w)) in self.requirements().iter().zip(weights).enumerate() {
                    if w.is_nan() || w <= 0.0 {
                        continue;
                    }
                    let sys = cl.select(&req.inputs, &req.outputs)?;
                    let kept = memo.as_ref().and_then(|m| m[j].norms.get(r).cloned());
                    let hn = match kept {
                        Some(hn) => hn,
                        None => {
                            count += 1;
                            hinf_norm_with(
                                &self.requirement_transfer(&cl, &req.inputs, &req.outputs)?,
                                &opts,
                            )?
                        }
                    };
                    if hn.status != NormStatus::Finite {
                        return Err(SynthesisError::Lti(LtiError::Unstable {
                            context: "peak planes".into(),
                            abscissa: 0.0,
                        }));
                    }
                    let gm = cl.hinf_gradient_m(&req.inputs, &req.outputs, &hn)?;
                    let g = self.pullback_m(theta, gm.as_ref())?;
                    planes.push(Plane {
                        value: w * hn.value,
                        grad: g.iter().map(|x| w * x).collect(),
                    });
                    let ev = FrequencyEvaluator::new(&sys)?;
                    let sig: Vec<f64> = grid
                        .iter()
                        .map(|&om| {
                            let gjw = ev.eval(om)?;
                            Ok(top_triplet(&gjw)?.0)
                        })
                        .collect::<Result<_, SynthesisError>>()?;
                    let mut peaks: Vec<usize> = (0..grid.len())
                        .filter(|&i| {
                            let left = i == 0 || sig[i] >= sig[i - 1];
                            let right = i + 1 == grid.len() || sig[i] >= sig[i + 1];
                            left && right && sig[i] >= GRID_PEAK_FRACTION * hn.value
                        })
                        .collect();
                    peaks.sort_by(|&a, &b| sig[b].total_cmp(&sig[a]));
                    peaks.truncate(MAX_GRID_PEAKS);
                    for i in peaks {
                        let lo = grid[i.saturating_sub(1)];
                        let hi = grid[(i + 1).min(grid.len() - 1)];
                        let om = refine_peak(&ev, lo, hi)?;
                        let at = HinfNorm::attained(&ev, om)?;
                        let gm = cl.hinf_gradient_m(&req.inputs, &req.outputs, &at)?;
                        let g = self.pullback_m(theta, gm.as_ref())?;
                        planes.push(Plane {
                            value: w * at.value,
                            grad: g.iter().map(|x| w * x).collect(),
                        });
                    }
                }
                Ok((planes, count))
            })
            .collect();
        let mut planes = Vec::new();
        let mut count = 0;
        for r in per {
            let (p, c) = r?;
            planes.extend(p);
            count += c;
        }
        Ok((planes, count))
    }
}
