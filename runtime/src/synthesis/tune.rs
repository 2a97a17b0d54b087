//! The tuning driver ([`tune`], [`tune_from`]): a stabilisation phase, then nonsmooth
//! descent on the requirements, from several seeded starting points run in parallel.
//!
//! One run (restart `k`):
//! 1. Start: `θ₀` (restart 0) or `θ₀ + s (1 + |θ₀|) ∘ ξ`, `ξ ~ N(0, I)` drawn from a ChaCha8
//!    generator seeded with `(seed, k)` (restart `k ≥ 1`): the result of a run depends on
//!    `(seed, k)` only, never on the thread that runs it.
//! 2. Stabilisation: if the stability measure `h = max(α(A_cl,j) + decay, α(Aᵢ) + margin)`
//!    (over scenarios and stable-required blocks) is `≥ 0`, minimise it with the
//!    nonsmooth BFGS until `h < 0` (HIFOO's approach); fail with
//!    [`SynthesisError::NoStabilisingPoint`] if that does not happen.
//! 3. Descent on `f = max(soft)` subject to `g = max(hard) ≤ 1`, every value taken over all
//!    scenarios, and `+∞` wherever `h ≥ 0` (so the line search never leaves the
//!    admissible set). Hard constraints are handled by systune's continuation: minimise
//!    `φ_α = max(α f, g)`; if the minimiser is feasible (`g ≤ 1`), set `α ← 1/f` (then
//!    `φ_α = 1` there and the next run can only lower `f` while keeping `g ≤ 1`) and repeat
//!    until `f` stops decreasing (relative `1e-4`); if not, `α ← α/φ_α` (ask for less).
//!    With only soft (only hard) requirements, `f` (`g`) is minimised directly.
//!    Each BFGS step is the SQP step of the weighted requirements as the pieces of `φ`
//!    (each at its worst scenario and at the scenarios within `NEAR_WORST` of it,
//!    `bfgs.rs`). BFGS's line search brackets on the peak model of `peak_model.rs` (the
//!    requirements' `σ_max` maximised around the peaks known so far, without a
//!    Hamiltonian test) and takes exact norms only at the step it ends on; a rejected
//!    step of the local model keeps its cutting planes.
//!
//! The best run is chosen deterministically: feasible before infeasible, then the
//! smaller objective (the smaller constraint for infeasible runs), then the smaller `k`.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::SynthesisError;
use super::bfgs::{
    BfgsOptions, Evaluation, Objective, Pieces, Point, minimise, minimise_objective,
};
use super::objective::RequirementValues;
use super::peak_model::{PeakSet, merge, peak_set};
use super::problem::{RequirementKind, TuningProblem};
use super::tunable::BlockMatrices;

/// Options of [`tune`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuneOptions {
    /// Seed of the random restarts.
    pub seed: u64,
    /// Number of runs: the initial point plus `restarts − 1` random perturbations of it
    /// (at least 1).
    pub restarts: usize,
    /// Scale `s` of the random perturbations (default 1).
    pub restart_scale: f64,
    /// Maximum BFGS iterations per descent (default 400).
    pub max_iterations: usize,
    /// Maximum BFGS iterations of the stabilisation phase (default 300).
    pub max_stabilisation_iterations: usize,
    /// Relative decrease over 10 iterations below which a descent stops (default 1e-6).
    pub tolerance: f64,
    /// Maximum continuation steps for hard constraints (default 20).
    pub max_continuation_steps: usize,
    /// The level the descent drives the hard requirements to (default 1, the requirement
    /// itself). A value a little below 1 leaves room for the worst case that a robust
    /// tuning's check finds off the active set; feasibility is still `≤ 1`.
    pub hard_target: f64,
    /// Total optimiser iterations of one run, stabilisation and every descent together
    /// (`None`, the default: only the limits above). A short tune that improves a design
    /// without converging; a run stops at the first check past its budget.
    pub iteration_budget: Option<usize>,
}

impl Default for TuneOptions {
    fn default() -> Self {
        Self {
            seed: 0,
            restarts: 1,
            restart_scale: 1.0,
            max_iterations: 400,
            max_stabilisation_iterations: 300,
            tolerance: 1e-6,
            max_continuation_steps: 20,
            hard_target: 1.0,
            iteration_budget: None,
        }
    }
}

/// The phase a [`Progress`] report comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Minimising the stability measure.
    Stabilisation,
    /// Minimising the requirements.
    Descent,
}

/// A progress report, sent after every accepted BFGS step of every run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Restart index `k`.
    pub restart: usize,
    /// Phase.
    pub phase: Phase,
    /// Iteration count of the run so far (both phases).
    pub iteration: usize,
    /// Stabilisation: the stability measure; descent: `max(soft)` (`0` if none).
    pub objective: f64,
    /// `max(hard)` (`0` if none; `+∞` during stabilisation).
    pub constraint: f64,
}

/// A progress callback.
pub type ProgressFn<'a> = &'a (dyn Fn(&Progress) + Sync);

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Restart index.
    pub restart: usize,
    /// `max(soft)` at the end (`+∞` if the run failed).
    pub objective: f64,
    /// `max(hard)` at the end.
    pub constraint: f64,
    /// Whether `max(hard) ≤ 1`.
    pub feasible: bool,
    /// BFGS iterations (both phases).
    pub iterations: usize,
    /// H∞ norm evaluations.
    pub norm_evaluations: usize,
    /// The error that ended the run, if any.
    pub error: Option<String>,
}

/// The result of [`tune`].
#[derive(Debug, Clone, PartialEq)]
pub struct TuneResult {
    /// The tuned parameter vector `θ`.
    pub parameters: Vec<f64>,
    /// The tuned blocks' state-space data, in block order.
    pub blocks: Vec<BlockMatrices>,
    /// Per block, the physical value of a scalar block (`None` for the other kinds).
    pub scalars: Vec<Option<f64>>,
    /// Per requirement: its value (max over scenarios) at the result.
    pub values: Vec<f64>,
    /// Full evaluation at the result (worst scenarios, peak frequencies, stability).
    pub evaluation: RequirementValues,
    /// `max(soft)` (`0` if there is no soft requirement).
    pub objective: f64,
    /// `max(hard)` (`0` if there is no hard requirement).
    pub constraint: f64,
    /// Whether every hard requirement holds (`≤ 1`, with a `1e-6` relative tolerance).
    pub feasible: bool,
    /// Index of the best run.
    pub restart: usize,
    /// BFGS iterations of the best run.
    pub iterations: usize,
    /// H∞ norm evaluations over all runs.
    pub norm_evaluations: usize,
    /// Every run.
    pub runs: Vec<RunSummary>,
}

/// Tolerance on `g ≤ 1`.
pub(super) const FEASIBILITY_TOL: f64 = 1e-6;

/// Tunes the problem from the blocks' initial values.
pub fn tune(
    problem: &TuningProblem,
    opts: &TuneOptions,
    progress: Option<ProgressFn<'_>>,
) -> Result<TuneResult, SynthesisError> {
    let theta0 = problem.initial_parameters()?;
    tune_from(problem, &theta0, opts, progress)
}

/// Tunes the problem from the parameter vector `theta0` (restart 0 starts there).
pub fn tune_from(
    problem: &TuningProblem,
    theta0: &[f64],
    opts: &TuneOptions,
    progress: Option<ProgressFn<'_>>,
) -> Result<TuneResult, SynthesisError> {
    if theta0.len() != problem.nparams() || theta0.iter().any(|x| !x.is_finite()) {
        return Err(SynthesisError::InvalidProblem(format!(
            "initial parameter vector: {} finite values expected",
            problem.nparams()
        )));
    }
    if !(opts.hard_target > 0.0 && opts.hard_target <= 1.0) {
        return Err(SynthesisError::InvalidProblem(format!(
            "hard-requirement target must be in (0, 1], got {}",
            opts.hard_target
        )));
    }
    let restarts = opts.restarts.max(1);
    let runs: Vec<Result<RunOutcome, SynthesisError>> = (0..restarts)
        .into_par_iter()
        .map(|k| {
            let start = start_point(theta0, opts, k);
            run(problem, start, opts, k, progress)
        })
        .collect();
    let mut summaries = Vec::with_capacity(restarts);
    let mut best: Option<RunOutcome> = None;
    let mut first_error = None;
    let mut total_norms = 0;
    let mut stab_iters = 0;
    for (k, r) in runs.into_iter().enumerate() {
        match r {
            Ok(o) => {
                total_norms += o.norm_evaluations;
                summaries.push(RunSummary {
                    restart: k,
                    objective: o.objective,
                    constraint: o.constraint,
                    feasible: o.feasible,
                    iterations: o.iterations,
                    norm_evaluations: o.norm_evaluations,
                    error: None,
                });
                if best.as_ref().is_none_or(|b| better(&o, b)) {
                    best = Some(o);
                }
            }
            Err(e) => {
                if let SynthesisError::NoStabilisingPoint { iterations, .. } = &e {
                    stab_iters += iterations;
                }
                summaries.push(RunSummary {
                    restart: k,
                    objective: f64::INFINITY,
                    constraint: f64::INFINITY,
                    feasible: false,
                    iterations: 0,
                    norm_evaluations: 0,
                    error: Some(e.to_string()),
                });
                first_error.get_or_insert(e);
            }
        }
    }
    let Some(best) = best else {
        return Err(match first_error {
            Some(SynthesisError::NoStabilisingPoint { best, .. }) => {
                SynthesisError::NoStabilisingPoint {
                    best,
                    iterations: stab_iters,
                }
            }
            Some(e) => e,
            None => unreachable!("at least one run"),
        });
    };
    let blocks = problem.blocks_at(&best.theta)?;
    let scalars = problem
        .blocks()
        .iter()
        .zip(problem.parameter_ranges())
        .map(|(b, r)| b.scalar_value(&best.theta[r]))
        .collect();
    Ok(TuneResult {
        values: best.evaluation.values.clone(),
        evaluation: best.evaluation,
        parameters: best.theta,
        blocks,
        scalars,
        objective: best.objective,
        constraint: best.constraint,
        feasible: best.feasible,
        restart: best.restart,
        iterations: best.iterations,
        norm_evaluations: total_norms,
        runs: summaries,
    })
}

/// Whether run `a` beats run `b` (module documentation).
fn better(a: &RunOutcome, b: &RunOutcome) -> bool {
    if a.feasible != b.feasible {
        return a.feasible;
    }
    let (x, y) = if a.feasible {
        (a.objective, b.objective)
    } else {
        (a.constraint, b.constraint)
    };
    x < y || (x == y && a.restart < b.restart)
}

/// The starting point of restart `k` (module documentation).
fn start_point(theta0: &[f64], opts: &TuneOptions, k: usize) -> Vec<f64> {
    if k == 0 {
        return theta0.to_vec();
    }
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&opts.seed.to_le_bytes());
    seed[8..16].copy_from_slice(&(k as u64).to_le_bytes());
    seed[16] = 0x5e; // domain separation from other users of the seed
    let mut rng = ChaCha8Rng::from_seed(seed);
    let mut normal = || {
        // Box–Muller.
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    theta0
        .iter()
        .map(|&x| x + opts.restart_scale * (1.0 + x.abs()) * normal())
        .collect()
}

struct RunOutcome {
    restart: usize,
    theta: Vec<f64>,
    evaluation: RequirementValues,
    objective: f64,
    constraint: f64,
    feasible: bool,
    iterations: usize,
    norm_evaluations: usize,
}

/// `(max soft, max hard)` of a value vector (`0` for an empty class).
fn split_values(problem: &TuningProblem, values: &[f64]) -> (f64, f64) {
    let mut f = None::<f64>;
    let mut g = None::<f64>;
    for (r, v) in problem.requirements().iter().zip(values) {
        let slot = match r.kind {
            RequirementKind::Soft => &mut f,
            RequirementKind::Hard => &mut g,
        };
        *slot = Some(slot.map_or(*v, |s: f64| s.max(*v)));
    }
    (f.unwrap_or(0.0), g.unwrap_or(0.0))
}

/// What the descent minimises: `max(α · soft, hard)` with `α = 0` meaning "hard only"
/// and `hard_weight = 0` meaning "soft only".
#[derive(Debug, Clone, Copy)]
struct Scalarisation {
    soft_weight: f64,
    hard_weight: f64,
}

#[derive(Debug, Clone)]
struct Aux {
    values: Option<RequirementValues>,
    soft: f64,
    hard: f64,
    /// The peak frequencies the line search's model tracks from this point (`None` for a
    /// point that is not admissible or was itself modelled).
    peaks: Option<PeakSet>,
    /// The weighted requirements as the pieces of `φ`, with their gradients (a point
    /// evaluated exactly with gradients).
    pieces: Option<Pieces>,
}

impl Aux {
    /// A point without exact values: not admissible, or modelled.
    fn without_values(soft: f64, hard: f64) -> Self {
        Self {
            values: None,
            soft,
            hard,
            peaks: None,
            pieces: None,
        }
    }
}

/// The descent's objective `φ` of a scalarisation, with the peak model of its line search
/// (`peak_model.rs`).
struct Descent<'a> {
    problem: &'a TuningProblem,
    s: Scalarisation,
    weights: Vec<f64>,
    norms: usize,
}

impl Objective<Aux> for Descent<'_> {
    fn eval(&mut self, x: &[f64]) -> Result<Evaluation<Aux>, SynthesisError> {
        phi_at(self.problem, self.s, x, true, &mut self.norms)
    }

    fn model(&mut self, x: &[f64], base: &Aux) -> Result<Option<Evaluation<Aux>>, SynthesisError> {
        let Some(peaks) = &base.peaks else {
            return Ok(None);
        };
        Ok(self
            .problem
            .peak_model(x, &self.weights, peaks)?
            .map(|(phi, g)| (phi, g, Aux::without_values(f64::NAN, f64::NAN))))
    }

    fn learn(&mut self, base: &mut Aux, found: &Aux) -> bool {
        match (&mut base.peaks, &found.peaks) {
            (Some(b), Some(f)) => merge(b, f),
            _ => false,
        }
    }

    fn pieces(&self, aux: &Aux) -> Option<Pieces> {
        aux.pieces.clone()
    }
}

fn run(
    problem: &TuningProblem,
    theta: Vec<f64>,
    opts: &TuneOptions,
    k: usize,
    progress: Option<ProgressFn<'_>>,
) -> Result<RunOutcome, SynthesisError> {
    // A copy per run: its memo of the last point's norms (`objective.rs`) is then this
    // run's alone, whichever thread runs the others, so the norm count is reproducible.
    let problem = &problem.clone();
    let mut norms = 0usize;
    let mut iterations = 0usize;
    // Stabilisation phase.
    let (h0, gh0) = problem.stability_measure(&theta)?;
    let mut theta = theta;
    if h0 >= 0.0 {
        let stab_eval = |x: &[f64]| -> Result<(f64, Vec<f64>, ()), SynthesisError> {
            match problem.stability_measure(x) {
                Ok((h, g)) => Ok((h, g, ())),
                Err(SynthesisError::Lti(_)) => Ok((f64::INFINITY, Vec::new(), ())),
                Err(e) => Err(e),
            }
        };
        let bopts = BfgsOptions {
            max_iter: remaining(opts, 0, opts.max_stabilisation_iterations),
            tol: 0.0,
            target: Some(0.0),
            ..BfgsOptions::default()
        };
        let start = Point {
            x: theta.clone(),
            f: h0,
            g: gh0,
            aux: (),
        };
        let out = minimise(start, None, stab_eval, &bopts, |it, p| {
            if let Some(cb) = progress {
                cb(&Progress {
                    restart: k,
                    phase: Phase::Stabilisation,
                    iteration: it,
                    objective: p.f,
                    constraint: f64::INFINITY,
                });
            }
        })?;
        iterations += out.iterations;
        if out.best.f.is_nan() || out.best.f >= 0.0 {
            return Err(SynthesisError::NoStabilisingPoint {
                best: out.best.f,
                iterations,
            });
        }
        theta = out.best.x;
    }

    let has_soft = problem
        .requirements()
        .iter()
        .any(|r| r.kind == RequirementKind::Soft);
    let has_hard = problem
        .requirements()
        .iter()
        .any(|r| r.kind == RequirementKind::Hard);
    let first = problem.evaluate_point(&theta, true)?;
    norms += first.norm_evaluations;
    let (mut f, mut g) = split_values(problem, &first.values.values);
    if !(f.is_finite() && g.is_finite()) {
        return Err(SynthesisError::NonConvergence {
            phase: "descent".into(),
            iterations,
            detail: "the stabilised point has an infinite requirement value".into(),
        });
    }
    let mut scal = match (has_soft, has_hard) {
        (true, false) => Scalarisation {
            soft_weight: 1.0,
            hard_weight: 0.0,
        },
        (false, _) => Scalarisation {
            soft_weight: 0.0,
            hard_weight: 1.0 / opts.hard_target,
        },
        (true, true) => Scalarisation {
            soft_weight: 1.0 / f.max(1e-300),
            hard_weight: 1.0 / opts.hard_target,
        },
    };
    let mut values = first.values;
    let mut steps = 0;
    // BFGS's inverse-Hessian estimate, kept from one continuation step to the next: a step
    // changes `α` only a little, and a fresh `H = I` costs the ten iterations of the
    // stall window to relearn the curvature at every step.
    let mut hmem: Option<Vec<f64>> = None;
    loop {
        let (f_prev, g_prev) = (f, g);
        let d = descend(
            problem,
            scal,
            theta,
            opts,
            k,
            progress,
            &mut hmem,
            &mut iterations,
            &mut norms,
        )?;
        theta = d.0;
        values = d.1.unwrap_or(values);
        (f, g) = split_values(problem, &values.values);
        if !(has_soft && has_hard) {
            break;
        }
        steps += 1;
        if steps >= opts.max_continuation_steps || remaining(opts, iterations, usize::MAX) == 0 {
            break;
        }
        let met = opts.hard_target * (1.0 + FEASIBILITY_TOL);
        if g <= met {
            let done = g_prev <= met && f >= f_prev * (1.0 - 1e-4);
            scal.soft_weight = 1.0 / f.max(1e-300);
            if done {
                break;
            }
        } else {
            let phi = (scal.soft_weight * f).max(g * scal.hard_weight);
            scal.soft_weight /= phi;
            if scal.soft_weight < 1e-12 {
                break;
            }
        }
    }
    Ok(RunOutcome {
        restart: k,
        theta,
        evaluation: values,
        objective: f,
        constraint: g,
        feasible: !has_hard || g <= 1.0 + FEASIBILITY_TOL,
        iterations,
        norm_evaluations: norms,
    })
}

/// Per-requirement weights of a scalarisation.
fn weights(problem: &TuningProblem, s: Scalarisation) -> Vec<f64> {
    problem
        .requirements()
        .iter()
        .map(|r| match r.kind {
            RequirementKind::Soft => s.soft_weight,
            RequirementKind::Hard => s.hard_weight,
        })
        .collect()
}

/// Evaluates `φ` (and its gradient if asked) at `x`; numerical failures are `+∞`.
fn phi_at(
    problem: &TuningProblem,
    s: Scalarisation,
    x: &[f64],
    with_gradient: bool,
    norms: &mut usize,
) -> Result<(f64, Vec<f64>, Aux), SynthesisError> {
    match problem.evaluate_point(x, with_gradient) {
        Ok(e) => {
            *norms += e.norm_evaluations;
            let (fs, gs) = split_values(problem, &e.values.values);
            if !(fs.is_finite() && gs.is_finite()) || (with_gradient && e.gradients.is_empty()) {
                return Ok((f64::INFINITY, Vec::new(), Aux::without_values(fs, gs)));
            }
            let w = weights(problem, s);
            // A piece per requirement and scenario, keyed `r + nreq · j`.
            let nreq = problem.requirements().len();
            let pieces = with_gradient.then(|| {
                let worst = &e.values.worst_scenario;
                let own = (e.values.values.iter().zip(&e.gradients).enumerate())
                    .map(|(r, (v, g))| (r, worst[r], *v, g));
                let near = e.near_worst.iter().map(|(r, j, v, g)| (*r, *j, *v, g));
                let mut p = Pieces::default();
                for (r, j, v, g) in own.chain(near).filter(|(r, ..)| w[*r] > 0.0) {
                    p.planes.push(super::local_model::Plane {
                        value: w[r] * v,
                        grad: g.iter().map(|x| w[r] * x).collect(),
                    });
                    p.keys.push(r + nreq * j);
                }
                p
            });
            let (phi, grad) = if with_gradient {
                scalarise(problem, s, &e.values.values, &e.gradients)
            } else {
                let phi = e
                    .values
                    .values
                    .iter()
                    .zip(&w)
                    .filter(|(_, w)| **w > 0.0)
                    .map(|(v, w)| v * w)
                    .fold(f64::NEG_INFINITY, f64::max);
                (phi, Vec::new())
            };
            Ok((
                phi,
                grad,
                Aux {
                    values: Some(e.values),
                    soft: fs,
                    hard: gs,
                    peaks: Some(peak_set(&e.peaks)),
                    pieces,
                },
            ))
        }
        Err(SynthesisError::Lti(_)) => Ok((
            f64::INFINITY,
            Vec::new(),
            Aux::without_values(f64::INFINITY, f64::INFINITY),
        )),
        Err(e) => Err(e),
    }
}

/// Maximum number of BFGS / local-model cycles of one descent.
const MAX_CYCLES: usize = 60;

/// `limit`, capped by what is left of the run's iteration budget after `used` iterations.
fn remaining(opts: &TuneOptions, used: usize, limit: usize) -> usize {
    opts.iteration_budget
        .map_or(limit, |b| limit.min(b.saturating_sub(used)))
}
/// Accepted local-model steps after which BFGS resumes (with its previous `H`).
const LOCAL_MODEL_STEPS_PER_CYCLE: usize = 5;
/// Maximum local-model iterations per cycle.
const MAX_LOCAL_MODEL_ITERATIONS: usize = 40;

/// Minimises `φ` of the scalarisation `s` from `theta`: BFGS, then (when BFGS stalls,
/// typically at a kink between peaks) a few steps of the Apkarian–Noll local model over
/// several peaks, then BFGS again with its previous `H`, in cycles until a cycle gains
/// less than the tolerance. `hmem` is BFGS's inverse-Hessian estimate, from the previous
/// descent of the run and for the next (`None`: start from a scaled identity). Returns the
/// end point and its values (`None` if no step was taken).
#[allow(clippy::too_many_arguments)]
fn descend(
    problem: &TuningProblem,
    s: Scalarisation,
    theta: Vec<f64>,
    opts: &TuneOptions,
    k: usize,
    progress: Option<ProgressFn<'_>>,
    hmem: &mut Option<Vec<f64>>,
    iterations: &mut usize,
    norms: &mut usize,
) -> Result<(Vec<f64>, Option<RequirementValues>), SynthesisError> {
    let mut x = theta;
    let mut values = None;
    let w = weights(problem, s);
    let report = |it: usize, aux: &Aux| {
        if let Some(cb) = progress {
            cb(&Progress {
                restart: k,
                phase: Phase::Descent,
                iteration: it,
                objective: aux.soft,
                constraint: aux.hard,
            });
        }
    };
    let mut delta: Option<f64> = None;
    for cycle in 0..MAX_CYCLES {
        if cycle > 0 && remaining(opts, *iterations, usize::MAX) == 0 {
            break;
        }
        let (f0, g0, aux0) = phi_at(problem, s, &x, true, norms)?;
        if !f0.is_finite() {
            return Err(SynthesisError::NonConvergence {
                phase: "descent".into(),
                iterations: *iterations,
                detail: "the starting point of a descent is not admissible".into(),
            });
        }
        let start = Point {
            x: x.clone(),
            f: f0,
            g: g0,
            aux: aux0,
        };
        let bopts = BfgsOptions {
            max_iter: remaining(opts, *iterations, opts.max_iterations).max(1),
            tol: opts.tolerance,
            ..BfgsOptions::default()
        };
        let base = *iterations;
        let mut obj = Descent {
            problem,
            s,
            weights: w.clone(),
            norms: 0,
        };
        let out = minimise_objective(start, hmem.take(), &mut obj, &bopts, |it, p| {
            report(base + it, &p.aux)
        })?;
        *norms += obj.norms;
        *iterations += out.iterations;
        *hmem = Some(out.h);
        let mut phi = out.best.f;
        let phi_cycle_start = f0;
        x = out.best.x;
        if let Some(v) = out.best.aux.values {
            values = Some(v);
        }
        // Local model phase.
        let mut rejections = 0;
        let mut accepted = 0;
        let mut planes: Option<Vec<super::local_model::Plane>> = None;
        let mut tracked: Option<PeakSet> = out.best.aux.peaks.clone();
        for _ in 0..MAX_LOCAL_MODEL_ITERATIONS {
            if accepted >= LOCAL_MODEL_STEPS_PER_CYCLE
                || remaining(opts, *iterations, usize::MAX) == 0
            {
                break;
            }
            // The planes change only with `x`: a rejected step keeps them.
            if planes.is_none() {
                match problem.peak_planes(&x, &w) {
                    Ok((p, c)) => {
                        *norms += c;
                        planes = Some(p);
                    }
                    Err(SynthesisError::Lti(_)) => break,
                    Err(e) => return Err(e),
                }
            }
            let pl = planes.as_deref().expect("computed above");
            let dl = *delta.get_or_insert_with(|| {
                let gmax = pl
                    .iter()
                    .map(|p| p.grad.iter().map(|g| g * g).sum::<f64>().sqrt())
                    .fold(0.0, f64::max);
                let xnorm = x.iter().map(|v| v.abs()).fold(0.0, f64::max);
                (gmax / (0.05 * (1.0 + xnorm))).max(1e-12)
            });
            let (d, model) = super::local_model::tangent_step(pl, dl);
            let pred = phi - model;
            if pred.is_nan() || pred <= 1e-9 * phi.abs() {
                break;
            }
            let trial: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + b).collect();
            // The step is taken when `ρ = (φ − φ_trial) / pred ≥ 0.1`; a trial whose peak
            // model (a lower bound of `φ_trial`) is already above `φ − 0.1 pred` is
            // rejected without its norms.
            let screened = match &tracked {
                Some(pk) => problem
                    .peak_model(&trial, &w, pk)?
                    .is_some_and(|(fm, _)| fm > phi - 0.1 * pred),
                None => false,
            };
            let (ft, auxt) = if screened {
                (f64::INFINITY, None)
            } else {
                let (ft, _, a) = phi_at(problem, s, &trial, false, norms)?;
                (ft, Some(a))
            };
            let rho = (phi - ft) / pred;
            if let Some(auxt) = auxt.filter(|_| ft.is_finite() && rho >= 0.1) {
                x = trial;
                planes = None;
                phi = ft;
                *iterations += 1;
                report(*iterations, &auxt);
                tracked = match (auxt.peaks, tracked.take()) {
                    (Some(mut own), Some(old)) => {
                        merge(&mut own, &old);
                        Some(own)
                    }
                    (own, _) => own,
                };
                if let Some(v) = auxt.values {
                    values = Some(v);
                }
                if rho > 0.6 {
                    delta = Some(dl * 0.5);
                }
                rejections = 0;
                accepted += 1;
            } else {
                delta = Some(dl * 4.0);
                rejections += 1;
                if rejections > 10 {
                    break;
                }
            }
        }
        if phi_cycle_start - phi <= opts.tolerance * phi.abs() {
            break;
        }
    }
    Ok((x, values))
}

/// `φ = max(α · soft, hard)` and the gradient of its active term.
fn scalarise(
    problem: &TuningProblem,
    s: Scalarisation,
    values: &[f64],
    grads: &[Vec<f64>],
) -> (f64, Vec<f64>) {
    let mut best = (f64::NEG_INFINITY, usize::MAX, 0.0);
    for (r, (req, v)) in problem.requirements().iter().zip(values).enumerate() {
        let w = match req.kind {
            RequirementKind::Soft => s.soft_weight,
            RequirementKind::Hard => s.hard_weight,
        };
        if w > 0.0 && w * v > best.0 {
            best = (w * v, r, w);
        }
    }
    let grad = grads
        .get(best.1)
        .map(|g| g.iter().map(|x| x * best.2).collect())
        .unwrap_or_else(|| vec![0.0; problem.nparams()]);
    (best.0, grad)
}
