//! Frequency-interval certificates of a frequency-domain inequality with a constant
//! multiplier ([`super::kyp`]), and the sweep that covers `[0, ∞]` with them.
//!
//! If `Φ(ω₀) < 0` for a multiplier, then `Φ < 0` on the whole open interval between the
//! nearest frequencies below and above `ω₀` where [`super::kyp::crossings`] says it may be
//! singular.
//!
//! `certify` sweeps a frontier from `ω = 0` to `∞`: at a frequency at or just beyond the
//! frontier it optimises the scalings of the problem, raises the level if the bound there
//! exceeds it, checks `Φ(ω₀) < 0` by a Cholesky factorisation, and advances the frontier to
//! the end of the certified interval. The certified quadratic forms only decrease when the
//! level is raised (the level enters as `−level² · (positive semidefinite)`), so intervals
//! certified at a lower level stay valid. The sweep ends with `Φ(∞) = R̃ < 0`. A [`Sweep`]
//! may cover a band only, and may cap the level: the frequencies whose bound exceeds the
//! cap are then left as [`Gap`]s for the branch and bound of [`super::split`].

use rayon::prelude::*;

use super::RobustError;
use super::kyp::{Multiplier, crossings};
use super::small::{CMat, from_faer, from_real, is_negative_definite};
use crate::StateSpace;
use crate::freqresp::{FrequencyEvaluator, logspace};

/// The per-frequency optimisations of the sweep stop once the bound is this factor below
/// the level.
const SWEEP_SLACK: f64 = 1.1;

/// A capped sweep leaves a gap where the bound exceeds the cap divided by this, so that the
/// level of the frequencies it covers stays under the cap.
const CAP_SLACK: f64 = 1.02;

/// Under a cap, a bound known to exceed the gap threshold (`cap / CAP_SLACK`) by this factor
/// is not refined further (its frequency belongs to a gap whatever the refinement): a large
/// problem's full scalings are skipped after a diagonal pass that far above.
const ABANDON_FACTOR: f64 = 1.25;

/// A bound problem to certify over frequency.
pub(crate) trait BoundProblem: Sync {
    /// The (equilibrated) system whose inequality is certified.
    fn system(&self) -> &StateSpace;
    /// The frequency-response evaluator of [`BoundProblem::system`].
    fn evaluator(&self) -> &FrequencyEvaluator;
    /// Its frequency response at ω (`M(∞) = D`).
    fn response(&self, omega: f64) -> Result<CMat, RobustError> {
        let ev = self.evaluator();
        if omega.is_infinite() {
            Ok(from_real(ev.d()))
        } else {
            Ok(from_faer(ev.eval(omega)?.as_ref()))
        }
    }
    /// The optimised bound at one response value, from warm scalings; `None` if infinite.
    /// The optimiser may stop once the bound is at most `target` (`0`: minimise fully), and
    /// may return a looser bound once it knows the bound exceeds `abandon` (`∞`: never; see
    /// [`super::scalings::ScalingPlan::bound`]).
    fn bound(
        &self,
        m: &CMat,
        warm: Option<&[f64]>,
        target: f64,
        abandon: f64,
    ) -> Result<Option<super::bounds::FrequencyBound>, RobustError>;
    /// The multiplier of scalings θ at a level.
    fn multiplier(&self, theta: &[f64], level: f64) -> Multiplier;
}

/// One certified frequency interval: the inequality holds on `[lo, hi)` with the scalings
/// `theta` (layout of [`super::scalings::RealBlocks`]) at the certificate's level.
#[derive(Debug, Clone, PartialEq)]
pub struct CertifiedInterval {
    /// Lower end, rad/s.
    pub lo: f64,
    /// Upper end, rad/s (`∞` for the last interval, which includes `ω = ∞`).
    pub hi: f64,
    /// The scaling parameters used on the interval: full blocks (`Σ 2 r_b²` values) or,
    /// under [`super::scalings::ScalingStructure::Auto`] on a large Δ, diagonal ones
    /// (`2q` values), told apart by the length.
    pub theta: Vec<f64>,
}

/// The frequency range a certificate covers, and the cap above which a frequency is left
/// uncovered instead of raising the level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sweep {
    /// Lowest frequency covered (rad/s).
    pub from: f64,
    /// Highest frequency covered (rad/s; `∞` includes `ω = ∞`).
    pub to: f64,
    /// Where the per-frequency bound exceeds this (or is infinite), the sweep leaves a
    /// [`Gap`] and goes on; `∞`: never (an infinite bound then ends the certificate with an
    /// infinite level).
    pub cap: f64,
    /// When the level would be raised above this, the sweep stops with an infinite level
    /// (no certificate), the bound that exceeded it as `peak_value` and its frequency as
    /// `peak_omega`: a branch and bound splits such a sub-box whatever its level (`∞`:
    /// never).
    pub give_up: f64,
}

impl Sweep {
    /// `[0, ∞]`, no cap.
    pub const FULL: Self = Self {
        from: 0.0,
        to: f64::INFINITY,
        cap: f64::INFINITY,
        give_up: f64::INFINITY,
    };

    /// The bound above which a frequency belongs to a gap (`∞` without a cap).
    fn threshold(&self) -> f64 {
        self.cap / CAP_SLACK
    }

    /// The bound beyond which refining a per-frequency bound is of no use.
    fn abandon(&self) -> f64 {
        self.threshold() * ABANDON_FACTOR
    }
}

/// A frequency band a capped [`Sweep`] left uncovered: the per-frequency bound exceeds the
/// cap somewhere in `[lo, hi]` (to be covered otherwise, e.g. by sub-boxes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// Lower end, rad/s.
    pub lo: f64,
    /// Upper end, rad/s (`∞`: up to and including `ω = ∞`).
    pub hi: f64,
    /// Where the largest bound of the band was met (rad/s).
    pub omega: f64,
    /// That largest bound (`+∞` when infinite; a looser value where the optimisation was
    /// abandoned above the cap).
    pub value: f64,
}

/// A certified bound: `level` holds on every frequency of the sweep's range outside the
/// `gaps` (on the whole range when there is none).
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    /// The certified level (`+∞` when no finite level could be certified).
    pub level: f64,
    /// Frequency where the largest per-frequency bound was found (rad/s).
    pub peak_omega: f64,
    /// The largest per-frequency bound found (the level is this times `1 + margin`).
    pub peak_value: f64,
    /// The certified intervals covering the range but the gaps, in increasing frequency.
    pub intervals: Vec<CertifiedInterval>,
    /// The bands left uncovered by a capped sweep, in increasing frequency (none when the
    /// sweep has no cap).
    pub gaps: Vec<Gap>,
}

impl Certificate {
    /// No finite level: the bound is infinite at `omega`.
    pub fn infinite(omega: f64) -> Self {
        Self::given_up(omega, f64::INFINITY)
    }

    /// No certificate: the per-frequency bound `value` at `omega` exceeds the level the
    /// sweep was asked to certify ([`Sweep::give_up`]).
    pub fn given_up(omega: f64, value: f64) -> Self {
        Self {
            level: f64::INFINITY,
            peak_omega: omega,
            peak_value: value,
            intervals: Vec::new(),
            gaps: Vec::new(),
        }
    }
}

/// The frequency grid that locates the peak before the sweep: 12 points per decade from
/// a hundredth of the slowest to a hundred times the fastest pole modulus, plus every pole
/// modulus.
pub(crate) fn peak_grid(sys: &StateSpace) -> Result<Vec<f64>, RobustError> {
    let poles = crate::analysis::poles(sys)?;
    let mods: Vec<f64> = poles
        .iter()
        .map(|z| z.norm())
        .filter(|&w| w > 0.0)
        .collect();
    let (lo, hi) = if mods.is_empty() {
        (1e-2, 1e2)
    } else {
        (
            mods.iter().copied().fold(f64::INFINITY, f64::min) / 100.0,
            mods.iter().copied().fold(0.0, f64::max) * 100.0,
        )
    };
    let decades = (hi / lo).log10().max(1.0);
    let mut grid = logspace(lo.log10(), hi.log10(), (12.0 * decades).ceil() as usize + 1);
    grid.extend(poles.iter().filter(|z| z.im > 0.0).map(|z| z.im.abs()));
    grid.push(0.0);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    Ok(grid)
}

/// Certifies a bound over the range of `sweep` (see the module documentation). `margin` is
/// the relative excess of the certified level over the largest per-frequency bound found.
/// `known_lower` is a value the bound cannot beat (an attained gain; `0` if none is known),
/// or one it need not beat (a branch and bound that only asks whether the bound is under a
/// level): the per-frequency optimisations stop once they are below it, since no level
/// under `known_lower · (1 + margin)` could be (or needs to be) certified. With a finite cap, a frequency
/// whose bound exceeds the cap (divided by [`CAP_SLACK`]) starts a [`Gap`], which ends at
/// the first frequency of a geometric scan (steps from 0.1 % growing to 10 %) whose bound is
/// back under it; the level is that of the covered frequencies. Under a finite
/// [`Sweep::give_up`], the first bound that would raise the level over it ends the sweep,
/// on the peak grid, in the peak's refinement or in the sweep itself.
pub(crate) fn certify<P: BoundProblem>(
    problem: &P,
    margin: f64,
    max_steps: usize,
    known_lower: f64,
    sweep: Sweep,
) -> Result<Certificate, RobustError> {
    let sys = problem.system();
    let capped = sweep.cap.is_finite();
    let over = |b: &Option<super::bounds::FrequencyBound>| {
        b.as_ref().is_none_or(|b| b.value > sweep.threshold())
    };
    let abandon = sweep.abandon();
    let known_lower = if known_lower.is_finite() {
        known_lower.max(0.0)
    } else {
        0.0
    };
    // 1. Peak of the per-frequency bound on a grid, then a golden-section refinement.
    let mut grid = peak_grid(sys)?;
    let grid_top = grid.last().copied().unwrap_or(0.0);
    let grid_low = grid.iter().copied().find(|&w| w > 0.0).unwrap_or(1e-6);
    grid.retain(|&w| w >= sweep.from && w <= sweep.to);
    grid.extend([sweep.from, sweep.to]);
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let grid_target = known_lower * (1.0 + 0.5 * margin);
    let values: Vec<Option<super::bounds::FrequencyBound>> = grid
        .par_iter()
        .map(|&w| problem.bound(&problem.response(w)?, None, grid_target, abandon))
        .collect::<Result<_, _>>()?;
    if !capped && let Some(k) = values.iter().position(Option::is_none) {
        return Ok(Certificate::infinite(grid[k]));
    }
    // Under a cap, the frequencies above it are the gaps' business, not the level's.
    let vals: Vec<f64> = values
        .iter()
        .map(|b| {
            if over(b) {
                0.0
            } else {
                b.as_ref().map_or(0.0, |b| b.value)
            }
        })
        .collect();
    let (kmax, mut peak) =
        vals.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |acc, (k, &v)| if v > acc.1 { (k, v) } else { acc },
        );
    let mut peak_omega = grid[kmax];
    // A bound over what the sweep is asked to certify ends it: no refinement can lower the
    // level it forces (a branch and bound splits the box on the first such bound).
    let gives_up = |f: f64| f.max(known_lower) * (1.0 + margin) > sweep.give_up;
    if gives_up(peak) {
        return Ok(Certificate::given_up(peak_omega, peak));
    }
    if kmax > 0
        && kmax + 1 < grid.len()
        && grid[kmax + 1].is_finite()
        && grid[kmax - 1] > 0.0
        && peak > grid_target
    {
        let warm = values[kmax].as_ref().map(|b| b.theta.clone());
        let eval = |lw: f64| -> Result<f64, RobustError> {
            // Only values above the known lower bound matter.
            let b = problem.bound(
                &problem.response(lw.exp())?,
                warm.as_deref(),
                grid_target,
                abandon,
            )?;
            Ok(b.map_or(f64::INFINITY, |b| b.value))
        };
        let (mut a, mut b) = (grid[kmax - 1].ln(), grid[kmax + 1].ln());
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
        // A refined value over the give-up level (and not a gap's, under a cap) ends the
        // sweep there.
        let ends = |f: f64| gives_up(f) && !(capped && f > sweep.threshold());
        let (mut f1, mut f2) = (eval(x1)?, eval(x2)?);
        for (x, f) in [(x1, f1), (x2, f2)] {
            if ends(f) {
                return Ok(Certificate::given_up(x.exp(), f));
            }
        }
        for _ in 0..30 {
            let (x, f) = if f1 > f2 {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - r * (b - a);
                f1 = eval(x1)?;
                (x1, f1)
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + r * (b - a);
                f2 = eval(x2)?;
                (x2, f2)
            };
            if ends(f) {
                return Ok(Certificate::given_up(x.exp(), f));
            }
        }
        for (x, f) in [(x1, f1), (x2, f2)] {
            // Under a cap, a value above it belongs to a gap, not to the level.
            if f > peak && !(capped && f > sweep.threshold()) {
                peak = f;
                peak_omega = x.exp();
            }
        }
        if !peak.is_finite() {
            return Ok(Certificate::infinite(peak_omega));
        }
    }
    let floor = 1e-12;
    let mut level = (peak.max(known_lower) * (1.0 + margin)).max(floor);
    // 2. The sweep.
    let mut intervals = Vec::new();
    let mut gaps = Vec::new();
    let (mut front, mut h, mut exact) = (sweep.from, 0.02_f64, true);
    let mut warm: Option<Vec<f64>> = None;
    let mut steps = 0;
    loop {
        steps += 1;
        if steps > max_steps {
            return Err(RobustError::CertificationIncomplete {
                steps,
                omega: front,
                detail: format!("level {level}"),
            });
        }
        let w0 = if exact { front } else { front * (1.0 + h) };
        let m = problem.response(w0)?;
        // A bound well below the level will do (the interval it certifies grows with the
        // slack; near the peak the optimisation runs to its end).
        let target = level / SWEEP_SLACK;
        let first = problem.bound(&m, warm.as_deref(), target, abandon)?;
        if capped && over(&first) {
            // A gap from the frontier to where the bound is back under the cap.
            let (gap, resume) = scan_gap(
                problem,
                front,
                w0,
                first,
                sweep,
                (grid_low, grid_top),
                target,
            )?;
            gaps.push(gap);
            match resume {
                Some((w, theta)) => {
                    // Resume with the scalings that brought the bound back under the cap.
                    (front, h, exact) = (w, 0.02, true);
                    warm = Some(theta);
                    continue;
                }
                None => break,
            }
        }
        let Some(mut b) = first else {
            return Ok(Certificate::infinite(w0));
        };
        if warm.is_some() && b.value * (1.0 + 0.25 * margin) >= level {
            // A warm start can stall at a poor point: retry from the neutral scalings.
            if let Some(c) = problem.bound(&m, None, target, abandon)?
                && c.value < b.value
            {
                b = c;
            }
        }
        if b.value * (1.0 + 0.25 * margin) >= level {
            level = (b.value * (1.0 + margin)).max(floor);
            peak = b.value;
            peak_omega = w0;
            if level > sweep.give_up {
                return Ok(Certificate::given_up(w0, b.value));
            }
        }
        let mut mult = problem.multiplier(&b.theta, level);
        let mut bumps = 0;
        while !is_negative_definite(&mult.phi(&m)) {
            bumps += 1;
            if bumps > 12 {
                // The scalings do not certify any level here (rounding at the boundary of
                // their feasible set): no finite bound is claimed.
                return Ok(Certificate::infinite(w0));
            }
            level *= 1.0 + margin * f64::from(1u32 << bumps.min(30));
            if level > sweep.give_up {
                return Ok(Certificate::given_up(w0, b.value));
            }
            mult = problem.multiplier(&b.theta, level);
        }
        let cr = crossings(sys, &mult)?;
        let covered = cr.as_ref().map(|cr| {
            let lo = cr
                .iter()
                .copied()
                .filter(|&c| c < w0)
                .fold(f64::NEG_INFINITY, f64::max);
            let hi = cr
                .iter()
                .copied()
                .filter(|&c| c > w0)
                .fold(f64::INFINITY, f64::min);
            (lo, hi)
        });
        // A second, independent safety net against eigenvalues lost by rounding: Φ < 0 at
        // spot frequencies inside the interval (the interval is cut at a failure).
        let covered = match covered {
            Some((lo, hi)) => {
                let (lo, hi) = spot_check(problem, &mult, lo, w0, hi)?;
                let ok = (exact || lo < front) && hi > w0 * (1.0 + 1e-13) + f64::MIN_POSITIVE;
                ok.then_some((lo.max(0.0), hi))
            }
            None => None,
        };
        match covered {
            Some((lo, hi)) => {
                intervals.push(CertifiedInterval {
                    lo: lo.min(front),
                    hi,
                    theta: b.theta.clone(),
                });
                warm = Some(b.theta.clone());
                if hi >= sweep.to && sweep.to.is_finite() {
                    break;
                }
                if hi.is_infinite() {
                    // Φ(∞) < 0 closes the cover (well-posedness at infinity).
                    let dinf = problem.response(f64::INFINITY)?;
                    if is_negative_definite(&mult.phi(&dinf)) {
                        break;
                    }
                    return Err(RobustError::CertificationIncomplete {
                        steps,
                        omega: f64::INFINITY,
                        detail: "Φ(∞) is not negative definite".into(),
                    });
                }
                front = hi;
                h = (2.0 * h).min(0.25);
                exact = false;
            }
            None => {
                if exact {
                    return Err(RobustError::CertificationIncomplete {
                        steps,
                        omega: w0,
                        detail: "no interval around the frontier".into(),
                    });
                }
                h *= 0.25;
                if h < 1e-10 {
                    exact = true;
                }
            }
        }
    }
    Ok(Certificate {
        level,
        peak_omega,
        peak_value: peak,
        intervals,
        gaps,
    })
}

/// Where a capped sweep resumes after a gap (rad/s), with the scalings that brought the
/// bound back under the cap; `None`: nowhere, the gap runs to the sweep's end.
type Resume = Option<(f64, Vec<f64>)>;

/// The gap a capped sweep leaves from its frontier `front`, where the bound `first` at
/// `w0 ≥ front` exceeds the cap: scans up geometrically (relative steps from 0.1 %,
/// doubling up to 10 %; each bound warm-started from the previous one) to the first
/// frequency whose bound is under the cap, which is returned with its scalings to resume
/// the sweep from; `None` when there is none up to the sweep's end (past `grid_top`, the
/// top of the peak grid, the gap runs to `∞`).
/// The scan starts at `w0`, or at `grid_low` (the lowest positive frequency of the peak
/// grid) when `w0 = 0`.
fn scan_gap<P: BoundProblem>(
    problem: &P,
    front: f64,
    w0: f64,
    first: Option<super::bounds::FrequencyBound>,
    sweep: Sweep,
    (grid_low, grid_top): (f64, f64),
    target: f64,
) -> Result<(Gap, Resume), RobustError> {
    let value =
        |b: &Option<super::bounds::FrequencyBound>| b.as_ref().map_or(f64::INFINITY, |b| b.value);
    let (mut worst, mut worst_omega) = (value(&first), w0);
    let mut warm = first.map(|b| b.theta);
    // (A floor relative to the top of the grid, as before, jumped over whole decades when
    // the model has fast poles: FIREBall's first gap ran from 0.25 to 2.97 rad/s.)
    let (mut w, mut step) = (if w0 > 0.0 { w0 } else { grid_low }, 1e-3);
    loop {
        w *= 1.0 + step;
        step = (2.0 * step).min(0.1);
        if w >= sweep.to || (sweep.to.is_infinite() && w > grid_top) {
            let gap = Gap {
                lo: front,
                hi: sweep.to,
                omega: worst_omega,
                value: worst,
            };
            return Ok((gap, None));
        }
        let b = problem.bound(
            &problem.response(w)?,
            warm.as_deref(),
            target.min(sweep.cap),
            sweep.abandon(),
        )?;
        let v = value(&b);
        if let Some(b) = b.as_ref().filter(|_| v <= sweep.threshold()) {
            let gap = Gap {
                lo: front,
                hi: w,
                omega: worst_omega,
                value: worst,
            };
            return Ok((gap, Some((w, b.theta.clone()))));
        }
        if v > worst {
            (worst, worst_omega) = (v, w);
        }
        if let Some(b) = b {
            warm = Some(b.theta);
        }
    }
}

/// Cuts `(lo, hi) ∋ w0` at the first spot frequency (64 on each side, geometric) where
/// `Φ` is not negative definite. The spots of a side are checked in parallel and the first
/// failure in their order is kept: the same cut as a sequential scan.
fn spot_check<P: BoundProblem>(
    problem: &P,
    mult: &Multiplier,
    lo: f64,
    w0: f64,
    hi: f64,
) -> Result<(f64, f64), RobustError> {
    const SPOTS: usize = 64;
    // The first of `ws` (in order) where Φ is not negative definite.
    let first_failure = |ws: Vec<f64>| -> Result<Option<f64>, RobustError> {
        let fails: Vec<bool> = ws
            .par_iter()
            .map(|&w| Ok(!is_negative_definite(&mult.phi(&problem.response(w)?))))
            .collect::<Result<_, RobustError>>()?;
        Ok(ws.iter().zip(&fails).find(|(_, f)| **f).map(|(w, _)| *w))
    };
    let base = if w0 > 0.0 { w0 } else { 1e-6 };
    let top = if hi.is_finite() { hi } else { base * 1e8 };
    let above: Vec<f64> = (1..=SPOTS)
        .map(|i| base * (top / base).powf(i as f64 / (SPOTS + 1) as f64))
        .filter(|&w| w > w0 && w < hi)
        .collect();
    let new_hi = first_failure(above)?.unwrap_or(hi);
    let mut new_lo = lo;
    if w0 > 0.0 {
        let bottom = if lo > 0.0 { lo } else { w0 * 1e-8 };
        let below: Vec<f64> = (1..=SPOTS)
            .map(|i| w0 * (bottom / w0).powf(i as f64 / (SPOTS + 1) as f64))
            .filter(|&w| w < w0 && w > lo)
            .collect();
        if let Some(w) = first_failure(below)? {
            new_lo = w;
        }
        if lo <= 0.0 && new_lo == lo && !is_negative_definite(&mult.phi(&problem.response(0.0)?)) {
            new_lo = 0.0_f64.max(w0 * 1e-8);
        }
    }
    Ok((new_lo, new_hi))
}
