//! Robust tuning over a parameter set by the active-scenario loop of Apkarian, Dao & Noll
//! ("Parametric robust structured control design", IEEE TAC 2015).
//!
//! Tune on a finite active set of scenarios (starting with the problem's own scenarios,
//! normally the nominal plant), ask a worst-case oracle for the scenario that is worst for
//! the tuned blocks, and stop when that scenario's values are within the tolerance
//! (default 1 %) of the tuned ones: `max(soft) ≤ (1 + tol) f_tuned`, and `max(hard) ≤ 1`
//! (or `≤ (1 + tol) g_tuned` when the tuning itself could not meet the hard requirements:
//! the tolerance never lets a worst case violate a requirement the design meets);
//! otherwise add it to the active set and retune, warm-started from the current blocks.
//! The oracle is any `FnMut(&TuneResult) -> Option<StateSpace>` (the CLI wires the robust
//! analysis of `crate::robust` in; tests use a dense sample); `None` means "no scenario
//! worse than the active set".

use super::SynthesisError;
use super::problem::{RequirementKind, TuningProblem};
use super::tune::{FEASIBILITY_TOL, ProgressFn, TuneOptions, TuneResult, tune_from};
use crate::StateSpace;

/// Options of [`tune_robust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustTuneOptions {
    /// Options of every inner tuning. Rounds after the first use the same restarts,
    /// restart 0 starting from the previous round's result.
    pub tune: TuneOptions,
    /// Maximum number of oracle calls (default 20).
    pub max_rounds: usize,
    /// Relative tolerance between the oracle's worst case and the tuned value
    /// (default 0.01).
    pub tolerance: f64,
}

impl Default for RobustTuneOptions {
    fn default() -> Self {
        Self {
            tune: TuneOptions::default(),
            max_rounds: 20,
            tolerance: 0.01,
        }
    }
}

/// One round of the loop.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustRound {
    /// Active scenarios during this round's tuning.
    pub active_scenarios: usize,
    /// `max(soft)` tuned on the active set.
    pub tuned_objective: f64,
    /// `max(hard)` tuned on the active set.
    pub tuned_constraint: f64,
    /// `max(soft)` and `max(hard)` at the oracle's scenario (`None` when the oracle found
    /// nothing).
    pub worst: Option<(f64, f64)>,
    /// Iterations of this round's tuning (its best run).
    pub iterations: usize,
    /// H∞ norm evaluations of this round's tuning (all runs; the oracle excluded).
    pub norm_evaluations: usize,
    /// Wall time of this round's tuning, s.
    pub tune_seconds: f64,
    /// Wall time of this round's oracle (the worst-case search), s.
    pub search_seconds: f64,
}

/// The result of [`tune_robust`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobustTuneResult {
    /// The last tuning (on the final active set).
    pub result: TuneResult,
    /// The final active set.
    pub active: Vec<StateSpace>,
    /// Every round.
    pub rounds: Vec<RobustRound>,
    /// Whether the loop stopped on the tolerance (or on an oracle without a worse
    /// scenario) rather than on `max_rounds`.
    pub converged: bool,
    /// H∞ norm evaluations over all rounds (oracle excluded).
    pub norm_evaluations: usize,
}

/// Whether the worst case `(fw, gw)` (largest soft and hard value at the oracle's
/// scenario) ends the loop, for a design tuned to `(f, g)` on the active set: the soft
/// objective within the relative tolerance of the tuned one, and the hard requirements met
/// (`≤ 1`, with the tuning's own feasibility tolerance), or, when the tuning itself could
/// not meet them (`g > 1`), within the tolerance of the tuned violation. A hard requirement
/// is not relaxed by the tolerance: a worst case at 1.005 for a design tuned to 0.999 is a
/// violated constraint, so its scenario joins the set.
fn within_tolerance((f, g): (f64, f64), (fw, gw): (f64, f64), tolerance: f64) -> bool {
    let tol = 1.0 + tolerance;
    let hard_bound = if g <= 1.0 + FEASIBILITY_TOL {
        1.0 + FEASIBILITY_TOL
    } else {
        tol * g
    };
    fw <= tol * f && gw <= hard_bound
}

/// Robust tuning by the active-scenario loop (module documentation).
pub fn tune_robust<O>(
    problem: &TuningProblem,
    opts: &RobustTuneOptions,
    progress: Option<ProgressFn<'_>>,
    mut oracle: O,
) -> Result<RobustTuneResult, SynthesisError>
where
    O: FnMut(&TuneResult) -> Option<StateSpace>,
{
    let mut active: Vec<StateSpace> = problem.scenarios().to_vec();
    let mut theta = problem.initial_parameters()?;
    let mut rounds = Vec::new();
    let mut norm_evaluations = 0;
    loop {
        let p = problem.with_scenarios(active.clone())?;
        let started = std::time::Instant::now();
        let result = tune_from(&p, &theta, &opts.tune, progress)?;
        let tune_seconds = started.elapsed().as_secs_f64();
        norm_evaluations += result.norm_evaluations;
        theta = result.parameters.clone();
        let mut round = RobustRound {
            active_scenarios: active.len(),
            tuned_objective: result.objective,
            tuned_constraint: result.constraint,
            worst: None,
            iterations: result.iterations,
            norm_evaluations: result.norm_evaluations,
            tune_seconds,
            search_seconds: 0.0,
        };
        let started = std::time::Instant::now();
        let candidate = oracle(&result);
        round.search_seconds = started.elapsed().as_secs_f64();
        let Some(candidate) = candidate else {
            rounds.push(round);
            return Ok(RobustTuneResult {
                result,
                active,
                rounds,
                converged: true,
                norm_evaluations,
            });
        };
        let single = problem.with_scenarios(vec![candidate.clone()])?;
        let values = single.evaluate(&theta)?;
        norm_evaluations += single.requirements().len();
        let (mut fw, mut gw) = (0.0_f64, 0.0_f64);
        for (r, v) in problem.requirements().iter().zip(&values.values) {
            match r.kind {
                RequirementKind::Soft => fw = fw.max(*v),
                RequirementKind::Hard => gw = gw.max(*v),
            }
        }
        round.worst = Some((fw, gw));
        rounds.push(round);
        let within = values.stability < 0.0
            && within_tolerance(
                (result.objective, result.constraint),
                (fw, gw),
                opts.tolerance,
            );
        if within || rounds.len() >= opts.max_rounds {
            return Ok(RobustTuneResult {
                result,
                active,
                rounds,
                converged: within,
                norm_evaluations,
            });
        }
        active.push(candidate);
    }
}

#[cfg(test)]
mod tests {
    use super::within_tolerance;

    #[test]
    fn the_tolerance_relaxes_the_objective_but_not_a_met_constraint() {
        let tol = 0.01;
        // Soft: within 1 % of the tuned value.
        assert!(within_tolerance((2.0, 0.5), (2.019, 0.5), tol));
        assert!(!within_tolerance((2.0, 0.5), (2.021, 0.5), tol));
        // Hard, met on the active set: the worst case must meet it too.
        assert!(within_tolerance((2.0, 0.999), (2.0, 1.0), tol));
        assert!(!within_tolerance((2.0, 0.999), (2.0, 1.005), tol));
        assert!(!within_tolerance((2.0, 1.0), (2.0, 1.0001), tol));
        // Hard, violated on the active set already: within 1 % of that violation.
        assert!(within_tolerance((2.0, 1.2), (2.0, 1.21), tol));
        assert!(!within_tolerance((2.0, 1.2), (2.0, 1.22), tol));
        // No hard requirement (g = 0): only the objective counts.
        assert!(within_tolerance((2.0, 0.0), (2.01, 0.0), tol));
    }
}
