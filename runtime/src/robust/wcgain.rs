//! The worst-case H∞ gain `sup_{δ ∈ [−1,1]^k} ‖F_u(M, Δ(δ))‖∞` (MATLAB `wcgain`).
//!
//! - **Lower bound**: an attained gain. Starts: the nominal, the vertices of the box (all
//!   when `2^k ≤ max_vertices`, otherwise that many random vertices), seeded random points
//!   and a previous worst point; the best few are improved by projected gradient ascent on
//!   the box (step along the gradient of [`super::gradient`] with the components pushing
//!   against an active bound removed, Armijo backtracking, so non-differentiable points only
//!   shorten steps). If some δ of the box destabilises `F_u`, the worst-case gain is `+∞`.
//! - **Upper bound**: the skewed mixed-μ bound of [`super::bounds::wc_gain_upper`]
//!   certified over `[0, ∞]` by the sweep of [`super::certificate`]: a level `γ` and D,G
//!   scalings on frequency intervals with `[M; I]ᴴ Π [M; I] < 0` on each, which proves
//!   robust stability on the box and `‖F_u‖∞ < γ` for every δ in it.

use rayon::prelude::*;

use super::RobustError;
use super::bounds::{FrequencyBound, wc_gain_upper};
use super::certificate::{BoundProblem, Certificate, Sweep, certify};
use super::gradient::DeltaGain;
use super::kyp::Multiplier;
use super::montecarlo::{box_vertices, sample_delta};
use super::robstab::RsProblem;
use super::scalings::{RealBlocks, ScalingPlan, ScalingStructure};
use super::small::CMat;
use super::split::{Rank, SplitBound, SplitOptions, certify_given_up, split_bound};
use crate::StateSpace;
use crate::freqresp::FrequencyEvaluator;
use crate::scaling::equilibrate;
use crate::uncertain::UncertainSystem;

/// Options of [`worst_case_gain`].
#[derive(Debug, Clone, PartialEq)]
pub struct WcGainOptions {
    /// All vertices are starts when `2^k` is at most this, else this many random vertices
    /// (default 64).
    pub max_vertices: usize,
    /// Random interior starts (default 8).
    pub random_starts: usize,
    /// Seed of the random starts (default 0).
    pub seed: u64,
    /// Number of best starts improved by local ascent (default 4).
    pub local_searches: usize,
    /// Iterations of each local ascent (default 40).
    pub max_ascent_iterations: usize,
    /// A previous worst δ to start from.
    pub previous_worst: Option<Vec<f64>>,
    /// Compute the certified upper bound (default `true`; otherwise `upper = +∞`).
    pub upper_bound: bool,
    /// Relative excess of the certified level over the largest per-frequency bound
    /// (default 1e-3).
    pub margin: f64,
    /// Maximum number of certified frequency intervals (default 4000).
    pub max_intervals: usize,
    /// The D,G scalings of the upper bound (default [`ScalingStructure::Auto`]).
    pub scalings: ScalingStructure,
    /// Branch and bound over the box for a tighter upper bound (default: none).
    pub split: SplitOptions,
}

impl Default for WcGainOptions {
    fn default() -> Self {
        Self {
            max_vertices: 64,
            random_starts: 8,
            seed: 0,
            local_searches: 4,
            max_ascent_iterations: 40,
            previous_worst: None,
            upper_bound: true,
            margin: 1e-3,
            max_intervals: 4000,
            scalings: ScalingStructure::Auto,
            split: SplitOptions::default(),
        }
    }
}

/// The result of [`worst_case_gain`].
#[derive(Debug, Clone, PartialEq)]
pub struct WorstCaseGain {
    /// Lower bound: the H∞ gain attained at `worst_delta` (`+∞` if that point is unstable).
    pub lower: f64,
    /// Certified upper bound (`+∞` when robust stability on the box cannot be certified).
    pub upper: f64,
    /// Critical frequency: the peak frequency of the worst system found (rad/s; `∞` for a
    /// peak at infinity).
    pub omega: f64,
    /// The worst normalised parameters found.
    pub worst_delta: Vec<f64>,
    /// The same in physical units (SI, radians), in parameter order.
    pub worst_physical: Vec<f64>,
    /// Frequency where the per-frequency upper bound peaks (rad/s).
    pub upper_omega: f64,
    /// The certificate of the upper bound over the whole box, when one was computed (its
    /// level is `upper` unless the box was split; with splitting it is capped at the goal
    /// and its gaps are the bands of the partitions).
    pub certificate: Option<Certificate>,
    /// The partition of the box when it was split (see [`super::split`]): `upper` is its
    /// level.
    pub split: Option<SplitBound>,
}

/// The skewed-μ problem of the full `M` (Δ channels first).
struct WcProblem {
    plan: ScalingPlan,
    sys: StateSpace,
    ev: FrequencyEvaluator,
    p: usize,
    m: usize,
}

impl WcProblem {
    fn new(sys: &UncertainSystem, scalings: ScalingStructure) -> Result<Self, RobustError> {
        let m = sys.interconnection();
        let q = sys.nchannels();
        let eq = equilibrate(m)?.system;
        Ok(Self {
            plan: ScalingPlan::new(RealBlocks::from_channels(sys.channels()), scalings),
            ev: FrequencyEvaluator::new(&eq)?,
            p: m.noutputs() - q,
            m: m.ninputs() - q,
            sys: eq,
        })
    }
}

impl BoundProblem for WcProblem {
    fn system(&self) -> &StateSpace {
        &self.sys
    }
    fn evaluator(&self) -> &FrequencyEvaluator {
        &self.ev
    }
    fn bound(
        &self,
        m: &CMat,
        warm: Option<&[f64]>,
        target: f64,
        abandon: f64,
    ) -> Result<Option<FrequencyBound>, RobustError> {
        self.plan
            .bound(warm, target, abandon, |b, w, t| wc_gain_upper(b, m, w, t))
    }
    fn multiplier(&self, theta: &[f64], level: f64) -> Multiplier {
        self.plan
            .blocks_of(theta)
            .wc_multiplier(theta, level, self.p, self.m)
    }
}

/// Projected gradient ascent of the gain on the box from `x0` (value `f0`).
fn ascend(
    dg: &DeltaGain<'_>,
    x0: Vec<f64>,
    max_iter: usize,
) -> Result<(Vec<f64>, f64, f64), RobustError> {
    let mut x = x0;
    let mut at = dg.eval(&x)?;
    let mut t = 0.5;
    for _ in 0..max_iter {
        if !at.value.is_finite() {
            break;
        }
        let g: Vec<f64> = at
            .gradient
            .iter()
            .zip(&x)
            .map(|(&g, &xi)| {
                if (xi >= 1.0 && g > 0.0) || (xi <= -1.0 && g < 0.0) {
                    0.0
                } else {
                    g
                }
            })
            .collect();
        let gmax = g.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if gmax <= 1e-12 * at.value.max(1e-300) {
            break;
        }
        let mut improved = false;
        while t > 1e-9 {
            let xn: Vec<f64> = x
                .iter()
                .zip(&g)
                .map(|(xi, gi)| (xi + t * gi / gmax).clamp(-1.0, 1.0))
                .collect();
            let lin: f64 = g
                .iter()
                .zip(xn.iter().zip(&x))
                .map(|(gi, (a, b))| gi * (a - b))
                .sum();
            let (vn, _) = dg.value(&xn)?;
            if vn > at.value + 1e-4 * lin && vn > at.value {
                x = xn;
                at = dg.eval(&x)?;
                t = (2.0 * t).min(2.0);
                improved = true;
                break;
            }
            t /= 3.0;
        }
        if !improved {
            break;
        }
    }
    Ok((x, at.value, at.omega))
}

/// The worst-case gain of `sys` over the normalised box (see the module documentation).
/// An unstable nominal system gives `lower = upper = +∞` at δ = 0.
pub fn worst_case_gain(
    sys: &UncertainSystem,
    opts: &WcGainOptions,
) -> Result<WorstCaseGain, RobustError> {
    if !(opts.margin > 0.0 && opts.margin < 1.0) {
        return Err(RobustError::InvalidOption(format!(
            "certificate margin must be in (0, 1), got {}",
            opts.margin
        )));
    }
    if opts.split.max_boxes == 0
        || !(opts.split.tolerance >= 0.0 && opts.split.tolerance.is_finite())
    {
        return Err(RobustError::InvalidOption(format!(
            "box splitting: at least 1 box and a non-negative tolerance, got {} and {}",
            opts.split.max_boxes, opts.split.tolerance
        )));
    }
    let k = sys.parameters().len();
    let dg = DeltaGain::new(sys)?;
    let mut starts: Vec<Vec<f64>> = vec![vec![0.0; k]];
    if k > 0 {
        starts.extend(box_vertices(k, opts.max_vertices, opts.seed ^ 0x5eed_7e57));
        starts.extend((0..opts.random_starts).map(|i| sample_delta(k, opts.seed, i)));
        if let Some(p) = &opts.previous_worst {
            if p.len() != k {
                return Err(RobustError::InvalidOption(format!(
                    "previous worst δ has {} values, the system {k} parameters",
                    p.len()
                )));
            }
            starts.push(p.iter().map(|d| d.clamp(-1.0, 1.0)).collect());
        }
    }
    let values: Vec<(f64, f64)> = starts
        .par_iter()
        .map(|d| dg.value(d))
        .collect::<Result<_, _>>()?;
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|&a, &b| values[b].0.total_cmp(&values[a].0));
    let physical = |d: &[f64]| -> Vec<f64> {
        sys.parameters()
            .iter()
            .zip(d)
            .map(|(p, &x)| p.to_physical(x))
            .collect()
    };
    let top = order[0];
    if !values[top].0.is_finite() {
        return Ok(WorstCaseGain {
            lower: f64::INFINITY,
            upper: f64::INFINITY,
            omega: values[top].1,
            worst_physical: physical(&starts[top]),
            worst_delta: starts[top].clone(),
            upper_omega: values[top].1,
            certificate: None,
            split: None,
        });
    }
    let picked: Vec<usize> = order
        .iter()
        .copied()
        .take(opts.local_searches.max(1))
        .collect();
    let results: Vec<(Vec<f64>, f64, f64)> = if k == 0 {
        vec![(Vec::new(), values[0].0, values[0].1)]
    } else {
        picked
            .par_iter()
            .map(|&i| ascend(&dg, starts[i].clone(), opts.max_ascent_iterations))
            .collect::<Result<_, _>>()?
    };
    let (worst_delta, lower, omega) = results
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("at least one local search");
    let mut out = WorstCaseGain {
        lower,
        upper: f64::INFINITY,
        omega,
        worst_physical: physical(&worst_delta),
        worst_delta,
        upper_omega: omega,
        certificate: None,
        split: None,
    };
    if !lower.is_finite() || !opts.upper_bound {
        return Ok(out);
    }
    let problem = WcProblem::new(sys, opts.scalings)?;
    let goal = lower * (1.0 + opts.split.tolerance);
    let splitting = opts.split.max_boxes > 1;
    // With splitting, the whole box leaves the bands above the goal to sub-boxes.
    let sweep = Sweep {
        cap: if splitting { goal } else { f64::INFINITY },
        ..Sweep::FULL
    };
    let cert = certify(&problem, opts.margin, opts.max_intervals, lower, sweep)?;
    out.upper = if cert.gaps.is_empty() {
        cert.level
    } else {
        f64::INFINITY
    };
    out.upper_omega = cert.gaps.first().map_or(cert.peak_omega, |g| g.omega);
    if splitting && !cert.gaps.is_empty() {
        let ranking = super::robstab::ranking_scalings(sys, opts.scalings);
        let certify_box = |sub: &UncertainSystem, band: Sweep| {
            certify(
                &WcProblem::new(sub, opts.scalings)?,
                opts.margin,
                opts.max_intervals,
                lower,
                band,
            )
        };
        // A sub-box over the goal is split whatever its level: its sweep stops there, and
        // the leaves the budget leaves over the goal are certified to their level after.
        let mut split = split_bound(
            sys,
            goal,
            goal,
            &cert,
            opts.split.max_boxes,
            certify_box,
            |sub, omega| {
                let problem = WcProblem::new(sub, ranking)?;
                let b = problem.bound(&problem.response(omega)?, None, 0.0, f64::INFINITY)?;
                Ok(match b {
                    Some(b) => Rank::bound(b.value),
                    // Not proved well posed here: rank by the Δ channels' μ bound, which
                    // must fall below 1 before any gain bound is finite.
                    None => Rank {
                        bound: f64::INFINITY,
                        fallback: RsProblem::new(sub, ranking)?.bound_at(omega)?,
                    },
                })
            },
        )?;
        certify_given_up(sys, &mut split, cert.level, certify_box)?;
        out.upper = split.level;
        if let Some(b) = split
            .bands
            .iter()
            .flat_map(|band| &band.boxes)
            .max_by(|a, b| a.level().total_cmp(&b.level()))
            && b.level() >= cert.level
        {
            out.upper_omega = b.certificate.peak_omega;
        } else {
            out.upper_omega = cert.peak_omega;
        }
        if let Some(point) = &split.unstable_point {
            // A destabilising point of the box: the worst-case gain is infinite.
            out.lower = f64::INFINITY;
            out.worst_physical = physical(point);
            out.worst_delta = point.clone();
        }
        out.split = Some(split);
    }
    out.certificate = Some(cert);
    Ok(out)
}
