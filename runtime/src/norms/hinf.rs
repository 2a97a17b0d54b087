//! The H∞ and L∞ norms by the level-set (Hamiltonian) method of Boyd–Balakrishnan and
//! Bruinsma–Steinbuch, with the refinements of SLICOT AB13DD.
//!
//! Algorithm ([`hinf_norm_with`]):
//! 1. Equilibrate `(A, B, C)` by a power-of-2 state scaling ([`crate::scaling`]).
//! 2. Poles: eigenvalues of `A`. A pole numerically on the imaginary axis gives an
//!    infinite norm ([`NormStatus::ImaginaryAxisPole`]); for the H∞ norm a pole in the
//!    open right half plane gives [`NormStatus::Unstable`] (value `+∞`, not an error).
//! 3. Initial lower bound `γ_lb = max σ_max(G(jω))` over the test frequencies `ω = ∞`
//!    (`σ_max(D)`), `ω = 0` and `ω = |λ|` for every complex pole `λ` (the resonant
//!    frequency of each mode), evaluated in parallel with the Hessenberg evaluator of
//!    [`crate::freqresp`]; the best two (one for n < 24) are refined by a local
//!    maximisation of `σ_max` (secant on `dσ_max/dω`, see `peak.rs`).
//! 4. Iterate: at `γ = (1 + 2 tol) γ_lb`, find the frequencies where `γ` is a singular
//!    value of `G(jω)` (imaginary eigenvalues of the Hamiltonian or the extended pencil,
//!    relative test: see `hamiltonian.rs`). None: `γ_lb` is the norm to relative `2 tol`.
//!    Otherwise evaluate `σ_max` at `ω₁/2` and at the midpoints of consecutive crossing
//!    frequencies, refine the best one locally, and raise `γ_lb`; stop as well when
//!    `γ_lb` no longer grows by more than `tol` relative.
//!
//! The returned value is an attained `σ_max(G(jω_peak))`, hence a lower bound of the norm;
//! the last level test shows (up to the accuracy of the eigenvalues) that the norm is below
//! `(1 + 2 tol)` times it. `ω_peak` is accurate to about `1e-10` relative (limited by the
//! conditioning of the peak), and the directions are the singular vectors there.

use faer::{Col, Mat, c64};
use rayon::prelude::*;

use super::hamiltonian::{LevelTest, eigenvalues};
use super::peak::{LocalPeak, local_max, sigma_max, top_triplet};
use crate::freqresp::{FrequencyEvaluator, logspace};
use crate::scaling::equilibrate;
use crate::{LtiError, StateSpace};

/// Options of [`hinf_norm_with`] and [`linf_norm_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HinfOptions {
    /// Relative tolerance on the norm (default `1e-10`).
    pub tol: f64,
    /// Maximum number of level-set iterations (default 50).
    pub max_iter: usize,
    /// Equilibrate the system first (default `true`).
    pub equilibrate: bool,
    /// Relative tolerance `τ` of the imaginary-axis test `|Re λ| ≤ τ|λ| + …`
    /// (default `1e-6`; generous on purpose: false positives only cost evaluations).
    pub imag_tol: f64,
}

impl Default for HinfOptions {
    fn default() -> Self {
        Self {
            tol: 1e-10,
            max_iter: 50,
            equilibrate: true,
            imag_tol: 1e-6,
        }
    }
}

/// Why a norm is finite or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormStatus {
    /// The norm is finite and `value` is it.
    Finite,
    /// A pole in the open right half plane (H∞ only): `value = +∞`.
    Unstable,
    /// A pole on the imaginary axis: `value = +∞`, `omega_peak` is that pole's frequency.
    ImaginaryAxisPole,
}

/// The result of [`hinf_norm`] / [`linf_norm`].
#[derive(Debug, Clone, PartialEq)]
pub struct HinfNorm {
    /// The norm (`+∞` unless `status` is [`NormStatus::Finite`]).
    pub value: f64,
    /// Frequency of the peak, rad/s (`f64::INFINITY` when the peak is `σ_max(D)` at
    /// infinity; for an infinite norm, the frequency of the offending pole's imaginary part).
    pub omega_peak: f64,
    /// Right singular vector `v` (`m`) at the peak: `G(jω_peak) v = value · u`
    /// (zeros when the norm is infinite).
    pub input_direction: Col<c64>,
    /// Left singular vector `u` (`p`) at the peak (zeros when the norm is infinite).
    pub output_direction: Col<c64>,
    /// Number of level-set (Hamiltonian) iterations.
    pub iterations: usize,
    /// Finite, unstable, or a pole on the imaginary axis.
    pub status: NormStatus,
}

/// The H∞ norm `sup_ω σ_max(G(jω))` of a stable system (default options).
pub fn hinf_norm(sys: &StateSpace) -> Result<HinfNorm, LtiError> {
    hinf_norm_with(sys, &HinfOptions::default())
}

/// The H∞ norm with explicit options. Unstable systems give `value = +∞` with
/// [`NormStatus::Unstable`].
pub fn hinf_norm_with(sys: &StateSpace, opts: &HinfOptions) -> Result<HinfNorm, LtiError> {
    peak_gain(sys, opts, true)
}

/// The L∞ norm `sup_ω σ_max(G(jω))` of a system without poles on the imaginary axis
/// (stable or not; default options). A pole on the axis gives `+∞`.
pub fn linf_norm(sys: &StateSpace) -> Result<HinfNorm, LtiError> {
    linf_norm_with(sys, &HinfOptions::default())
}

/// The L∞ norm with explicit options.
pub fn linf_norm_with(sys: &StateSpace, opts: &HinfOptions) -> Result<HinfNorm, LtiError> {
    peak_gain(sys, opts, false)
}

fn infinite(status: NormStatus, omega: f64, m: usize, p: usize) -> HinfNorm {
    HinfNorm {
        value: f64::INFINITY,
        omega_peak: omega,
        input_direction: Col::zeros(m),
        output_direction: Col::zeros(p),
        iterations: 0,
        status,
    }
}

impl HinfNorm {
    /// The gain attained at `omega` (rad/s; `∞` for the feedthrough `D`) as a finite
    /// result: `σ_max(G(jω))` with its singular vectors, `iterations = 0`. A lower bound of
    /// the norm, exact when `omega` is the peak.
    pub(crate) fn attained(ev: &FrequencyEvaluator, omega: f64) -> Result<Self, LtiError> {
        let g = if omega.is_infinite() {
            let d = ev.d();
            Mat::<c64>::from_fn(d.nrows(), d.ncols(), |i, j| c64::new(d[(i, j)], 0.0))
        } else {
            ev.eval(omega)?
        };
        let (value, u, v) = top_triplet(g.as_ref())?;
        Ok(HinfNorm {
            value,
            omega_peak: omega,
            input_direction: v,
            output_direction: u,
            iterations: 0,
            status: NormStatus::Finite,
        })
    }
}

fn finite(
    ev: &FrequencyEvaluator,
    peak: LocalPeak,
    iterations: usize,
) -> Result<HinfNorm, LtiError> {
    Ok(HinfNorm {
        iterations,
        ..HinfNorm::attained(ev, peak.omega)?
    })
}

/// Below this order one evaluation is too cheap for rayon's dispatch to pay off.
const PARALLEL_MIN_STATES: usize = 24;

/// Maps `f` over `(ω, step)` points, in parallel unless the system is small.
fn map_points<T, F>(n: usize, points: &[(f64, f64)], f: F) -> Result<Vec<T>, LtiError>
where
    T: Send,
    F: Fn(&(f64, f64)) -> Result<T, LtiError> + Sync + Send,
{
    if n < PARALLEL_MIN_STATES {
        points.iter().map(f).collect()
    } else {
        points.par_iter().map(f).collect()
    }
}

fn check_options(opts: &HinfOptions) -> Result<(), LtiError> {
    if !(opts.tol > 0.0 && opts.tol < 1e-2) {
        return Err(LtiError::InvalidArgument(format!(
            "H∞ tolerance must be in (0, 1e-2), got {}",
            opts.tol
        )));
    }
    if !(opts.imag_tol >= 0.0 && opts.imag_tol < 1e-2) {
        return Err(LtiError::InvalidArgument(format!(
            "imaginary-axis tolerance must be in [0, 1e-2), got {}",
            opts.imag_tol
        )));
    }
    Ok(())
}

fn peak_gain(
    sys: &StateSpace,
    opts: &HinfOptions,
    require_stable: bool,
) -> Result<HinfNorm, LtiError> {
    check_options(opts)?;
    let (n, m, p) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    let scaled;
    let sys = if opts.equilibrate && n > 0 {
        scaled = equilibrate(sys)?.system;
        &scaled
    } else {
        sys
    };
    // The Hessenberg evaluator and the poles are independent: compute them concurrently.
    let (ev, poles) = rayon::join(
        || FrequencyEvaluator::new(sys),
        || eigenvalues(&sys.a().to_owned(), "A"),
    );
    let ev = ev?;
    let at_infinity = LocalPeak {
        omega: f64::INFINITY,
        sigma: sigma_max(&ev, f64::INFINITY)?,
    };
    if n == 0 || m == 0 || p == 0 {
        return finite(&ev, at_infinity, 0);
    }
    let poles = poles?;
    let anorm = sys.a().norm_l2();
    let axis_tol = 1e2 * f64::EPSILON * anorm.max(f64::MIN_POSITIVE);
    if let Some(z) = poles.iter().find(|z| z.re.abs() <= axis_tol) {
        return Ok(infinite(NormStatus::ImaginaryAxisPole, z.im.abs(), m, p));
    }
    if require_stable && let Some(z) = poles.iter().find(|z| z.re > 0.0) {
        return Ok(infinite(NormStatus::Unstable, z.im.abs(), m, p));
    }

    // Initial lower bound from the test frequencies.
    let min_mod = poles.iter().map(|z| z.norm()).fold(f64::INFINITY, f64::min);
    let mut tests: Vec<(f64, f64)> = vec![(0.0, 0.1 * min_mod.max(f64::MIN_POSITIVE))];
    tests.extend(
        poles
            .iter()
            .filter(|z| z.im > 0.0)
            .map(|z| (z.norm(), 0.5 * z.re.abs().max(1e-8 * z.norm()))),
    );
    let values = map_points(n, &tests, |&(w, _)| sigma_max(&ev, w))?;
    let mut order: Vec<usize> = (0..tests.len()).collect();
    order.sort_by(|&i, &j| values[j].total_cmp(&values[i]));
    // Two refinements run side by side on two cores; a small system refines only one (an
    // extra level-set iteration costs little there).
    let n_refine = if n < PARALLEL_MIN_STATES { 1 } else { 2 };
    let starts: Vec<(f64, f64)> = order.iter().take(n_refine).map(|&i| tests[i]).collect();
    let refined = map_points(n, &starts, |&(w, h)| local_max(&ev, w, h))?;
    let mut best = at_infinity;
    for c in refined {
        if c.sigma > best.sigma {
            best = c;
        }
    }
    if best.sigma <= 0.0 {
        // G vanished at every test point: check n + 1 distinct frequencies (a non-zero
        // rational G of order n cannot vanish at all of them).
        let grid = logspace(-3.0, 3.0, n + 1);
        let scale = min_mod.max(1e-300);
        let vals: Vec<f64> = grid
            .par_iter()
            .map(|&w| sigma_max(&ev, w * scale))
            .collect::<Result<_, _>>()?;
        let (k, vmax) =
            vals.iter().enumerate().fold(
                (0, 0.0),
                |acc, (k, &v)| if v > acc.1 { (k, v) } else { acc },
            );
        if vmax <= 0.0 {
            return finite(
                &ev,
                LocalPeak {
                    omega: 0.0,
                    sigma: 0.0,
                },
                0,
            );
        }
        best = local_max(&ev, grid[k] * scale, 0.1 * grid[k] * scale)?;
    }

    let sigma_d = at_infinity.sigma;
    let level = LevelTest::new(sys.a(), sys.b(), sys.c(), sys.d(), sigma_d, opts.imag_tol);
    let mut iterations = 0;
    loop {
        if iterations >= opts.max_iter {
            return Err(LtiError::NonConvergence {
                algorithm: "H∞ level-set iteration".into(),
                iterations,
                detail: format!("lower bound {} at ω = {}", best.sigma, best.omega),
            });
        }
        iterations += 1;
        let gamma = (1.0 + 2.0 * opts.tol) * best.sigma;
        let (crossings, _) = level.crossings(gamma)?;
        if crossings.is_empty() {
            break;
        }
        // Candidate points: ω₁/2 (an interval [0, ω₁]) and consecutive midpoints.
        let mut pts: Vec<(f64, f64)> = vec![(0.5 * crossings[0], 0.25 * crossings[0])];
        pts.extend(
            crossings
                .windows(2)
                .map(|w| (0.5 * (w[0] + w[1]), 0.25 * (w[1] - w[0]))),
        );
        let vals = map_points(n, &pts, |&(w, _)| sigma_max(&ev, w))?;
        let (k, vmax) = vals
            .iter()
            .enumerate()
            .fold(
                (0, f64::NEG_INFINITY),
                |acc, (k, &v)| if v > acc.1 { (k, v) } else { acc },
            );
        if vmax <= (1.0 + opts.tol) * best.sigma {
            break; // the lower bound stops growing
        }
        let c = local_max(&ev, pts[k].0, pts[k].1.max(f64::MIN_POSITIVE))?;
        best = if c.sigma >= vmax {
            c
        } else {
            LocalPeak {
                omega: pts[k].0,
                sigma: vmax,
            }
        };
    }
    finite(&ev, best, iterations)
}
