//! Nonsmooth BFGS with a weak-Wolfe line search, in the manner of HANSO/HIFOO
//! (Lewis & Overton, "Nonsmooth optimization via quasi-Newton methods", Math. Prog. 2013).
//!
//! The function may be nonsmooth (a max of H∞ norms, a spectral abscissa) and take the
//! value `+∞` (an unstable point): the line search simply treats such a trial step as a
//! failure of the sufficient-decrease condition. Iteration `k`:
//! 1. `d = −H g` (`H` the inverse-Hessian approximation; reset to `I` if `d` is not a
//!    descent direction). When the objective names the smooth pieces of a max-type `f`
//!    (`f = max_k v_k`, [`Objective::pieces`]: for the tuning, each weighted requirement
//!    at its worst scenario and at the scenarios near it), `d` is instead the SQP step of
//!    the pieces in the metric of `H`, `min_d max_k (v_k + ∇v_kᵀ d) + ½ dᵀ H⁻¹ d`
//!    (`local_model::metric_step`, as MATLAB's `fminimax` steps), and the model's
//!    predicted decrease `max_k (v_k + ∇v_kᵀ d) − f` replaces `gᵀd` in the line search.
//!    At a kink between pieces (the objective against a hard constraint, two scenarios)
//!    this step decreases all of them where `−H g` lowers one and raises another, which
//!    is where plain BFGS zig-zags; with one piece it is `−H g`;
//! 2. weak-Wolfe bracketing on `t ≥ 0`: accept `t` when
//!    `f(x + t d) < f(x) + c₁ t gᵀd` (Armijo) and `g(x + t d)ᵀ d > c₂ gᵀd` (weak Wolfe);
//!    an Armijo failure halves the bracket from above, a Wolfe failure raises the lower
//!    end (doubling `t` while the bracket is open). At a kink the curvature condition may
//!    never hold: the last Armijo point is taken (as HANSO does);
//! 3. BFGS update of `H` with `s = Δx`, `y = Δg` when `sᵀy > 0` (the first update scales
//!    `H = (sᵀy / yᵀy) I` first). After an SQP step, `y` is the change of the gradient of
//!    the Lagrangian `Σ λ_k v_k` (the step's multipliers, each piece's gradient at both
//!    ends), so that `H` learns the pieces' curvature rather than the jump between them;
//!    when a piece with `λ_k > 0` is missing at the new point, `y = Δg`.
//!
//! Stops on: `f ≤ target`, relative decrease below `tol` over `window` iterations, a line
//! search without any Armijo point (after one retry with `H = I`), or `max_iter`.
//!
//! **Model line search** ([`Objective::model`]). An objective may offer a cheap model `f̃`
//! of `f` around the line search's base point that never exceeds `f` and equals it at the
//! base (for a max of H∞ norms: `σ_max` maximised locally around the peak frequencies known
//! at the base, without the Hamiltonian test that makes a norm global). The bracketing then
//! runs on `f̃`, and only its end point is evaluated exactly: accepted if `f` itself has
//! sufficient decrease there; otherwise the objective learns from the exact evaluation
//! (the new peak) and the bracketing runs again on the richer model, up to
//! `MAX_MODEL_ROUNDS` times before a bracketing on `f`. A step that `f̃` rejects is rightly
//! rejected (`f ≥ f̃`), so the model only saves exact evaluations.

use super::SynthesisError;
use super::local_model::{Plane, metric_step};

/// Options of [`minimise`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BfgsOptions {
    pub max_iter: usize,
    /// Relative decrease over `window` iterations below which the run stops.
    pub tol: f64,
    pub window: usize,
    /// Stop as soon as `f < target`.
    pub target: Option<f64>,
    pub c1: f64,
    pub c2: f64,
    /// Step by the SQP of the objective's pieces where it has some
    /// ([`Objective::pieces`]).
    pub sqp: bool,
}

impl Default for BfgsOptions {
    fn default() -> Self {
        Self {
            max_iter: 300,
            tol: 1e-6,
            window: 10,
            target: None,
            c1: 1e-4,
            c2: 0.5,
            sqp: true,
        }
    }
}

/// Why [`minimise`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StopReason {
    Target,
    Stalled,
    LineSearch,
    MaxIterations,
    ZeroGradient,
}

/// One evaluated point: value, gradient, and auxiliary data of the caller.
#[derive(Debug, Clone)]
pub(crate) struct Point<A> {
    pub x: Vec<f64>,
    pub f: f64,
    pub g: Vec<f64>,
    pub aux: A,
}

/// The end point of [`minimise`] and its statistics.
#[derive(Debug, Clone)]
#[allow(dead_code)] // `evaluations` and `reason` are read by tests and kept for diagnostics
pub(crate) struct BfgsOutcome<A> {
    pub best: Point<A>,
    pub iterations: usize,
    pub evaluations: usize,
    pub reason: StopReason,
    /// The final inverse-Hessian approximation (row-major), to warm-start a later run.
    pub h: Vec<f64>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The value, gradient and auxiliary data of one evaluation.
pub(crate) type Evaluation<A> = (f64, Vec<f64>, A);

/// What [`minimise_objective`] minimises.
pub(crate) trait Objective<A> {
    /// `(f, g, aux)` at `x`; a non-finite `f` means "outside the domain" (its gradient is
    /// ignored).
    fn eval(&mut self, x: &[f64]) -> Result<Evaluation<A>, SynthesisError>;

    /// The cheap model `f̃ ≤ f` around the base point whose data is `base` (module
    /// documentation), with its gradient; `None` where there is none (then `f` is
    /// evaluated).
    fn model(&mut self, _x: &[f64], _base: &A) -> Result<Option<Evaluation<A>>, SynthesisError> {
        Ok(None)
    }

    /// Adds to the model data `base` what an exact evaluation (`found`) showed; whether
    /// anything was added.
    fn learn(&mut self, _base: &mut A, _found: &A) -> bool {
        false
    }

    /// The smooth pieces of a max-type `f` at an exactly evaluated point (`aux` its
    /// data): `f = max_k v_k` with `∇v_k` the piece's gradient. `None`: a plain BFGS step.
    fn pieces(&self, _aux: &A) -> Option<Pieces> {
        None
    }
}

/// The pieces `v_k` of a max-type function at a point (`f = max_k v_k`), each with a key
/// that names the same piece at another point.
#[derive(Debug, Clone, Default)]
pub(crate) struct Pieces {
    pub planes: Vec<Plane>,
    pub keys: Vec<usize>,
}

/// An objective without a model: a closure.
struct Exact<F>(F);

impl<A, F> Objective<A> for Exact<F>
where
    F: FnMut(&[f64]) -> Result<Evaluation<A>, SynthesisError>,
{
    fn eval(&mut self, x: &[f64]) -> Result<Evaluation<A>, SynthesisError> {
        (self.0)(x)
    }
}

/// Minimises `eval` from the evaluated point `start` (see [`minimise_objective`]).
pub(crate) fn minimise<A: Clone, F, C>(
    start: Point<A>,
    h_start: Option<Vec<f64>>,
    eval: F,
    opts: &BfgsOptions,
    on_iter: C,
) -> Result<BfgsOutcome<A>, SynthesisError>
where
    F: FnMut(&[f64]) -> Result<Evaluation<A>, SynthesisError>,
    C: FnMut(usize, &Point<A>),
{
    minimise_objective(start, h_start, &mut Exact(eval), opts, on_iter)
}

/// Minimises `obj` from the evaluated point `start`, warm-started with the inverse
/// Hessian `h_start` when it has the right size. `on_iter` is called after every accepted
/// step with the iteration number and the new point.
pub(crate) fn minimise_objective<A: Clone, O, C>(
    start: Point<A>,
    h_start: Option<Vec<f64>>,
    obj: &mut O,
    opts: &BfgsOptions,
    mut on_iter: C,
) -> Result<BfgsOutcome<A>, SynthesisError>
where
    O: Objective<A>,
    C: FnMut(usize, &Point<A>),
{
    let n = start.x.len();
    let mut cur = start;
    let mut evaluations = 0;
    let identity = |scale: f64| {
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            h[i * n + i] = scale;
        }
        h
    };
    let gnorm0 = dot(&cur.g, &cur.g).sqrt();
    let h0 = if gnorm0 > 1.0 { 1.0 / gnorm0 } else { 1.0 };
    let warm = h_start.as_ref().is_some_and(|h| h.len() == n * n);
    let mut h = if warm {
        h_start.unwrap_or_default()
    } else {
        identity(h0)
    };
    let mut h_is_identity = !warm;
    let mut first_update = !warm;
    let mut history = vec![cur.f];
    let reached = |f: f64| opts.target.is_some_and(|t| f < t);
    if reached(cur.f) {
        return Ok(BfgsOutcome {
            best: cur,
            iterations: 0,
            evaluations,
            reason: StopReason::Target,
            h,
        });
    }
    let mut reason = StopReason::MaxIterations;
    let mut iter = 0;
    while iter < opts.max_iter {
        let gnorm = dot(&cur.g, &cur.g).sqrt();
        if gnorm.is_nan() || gnorm <= 1e-14 * (1.0 + cur.f.abs()) {
            reason = StopReason::ZeroGradient;
            break;
        }
        let mut d: Vec<f64> = (0..n)
            .map(|i| -(0..n).map(|j| h[i * n + j] * cur.g[j]).sum::<f64>())
            .collect();
        let mut gd = dot(&cur.g, &d);
        if gd.is_nan() || gd >= 0.0 {
            h = identity(h0);
            h_is_identity = true;
            d = cur.g.iter().map(|x| -x * h0).collect();
            gd = dot(&cur.g, &d);
        }
        // At a kink between pieces: the SQP step of the pieces in the metric of `H`, and
        // its predicted decrease in place of the directional derivative.
        let mut multipliers: Option<(Pieces, Vec<f64>)> = None;
        if let Some(pieces) = obj
            .pieces(&cur.aux)
            .filter(|p| opts.sqp && p.planes.len() > 1)
        {
            let (dq, model, lam) = metric_step(&pieces.planes, &h);
            let pred = model - cur.f;
            if pred.is_finite() && pred < 0.0 && dq.iter().all(|v| v.is_finite()) {
                d = dq;
                gd = pred;
                multipliers = Some((pieces, lam));
            }
        }
        let (next, evals) = line_search(&cur, &d, gd, obj, opts)?;
        evaluations += evals;
        let Some(next) = next else {
            if h_is_identity {
                reason = StopReason::LineSearch;
                break;
            }
            h = identity(h0);
            h_is_identity = true;
            continue;
        };
        iter += 1;
        let s: Vec<f64> = next.x.iter().zip(&cur.x).map(|(a, b)| a - b).collect();
        // The curvature of the Lagrangian `Σ λ_k v_k` of an SQP step (its pieces at both
        // ends), else of `f`'s active piece.
        let lagrangian = multipliers.as_ref().and_then(|(old, lam)| {
            let new = obj.pieces(&next.aux)?;
            let mut y = vec![0.0; n];
            for ((l, a), key) in lam.iter().zip(&old.planes).zip(&old.keys) {
                if *l == 0.0 {
                    continue;
                }
                let b = new.keys.iter().position(|k| k == key)?;
                for (yi, (ga, gb)) in y.iter_mut().zip(a.grad.iter().zip(&new.planes[b].grad)) {
                    *yi += l * (gb - ga);
                }
            }
            Some(y)
        });
        let y: Vec<f64> =
            lagrangian.unwrap_or_else(|| next.g.iter().zip(&cur.g).map(|(a, b)| a - b).collect());
        let sy = dot(&s, &y);
        if sy > 0.0 && sy.is_finite() {
            if first_update {
                let yy = dot(&y, &y);
                h = identity(sy / yy);
                first_update = false;
            }
            bfgs_update(&mut h, &s, &y, sy);
            h_is_identity = false;
        }
        cur = next;
        on_iter(iter, &cur);
        history.push(cur.f);
        if reached(cur.f) {
            reason = StopReason::Target;
            break;
        }
        if history.len() > opts.window {
            let old = history[history.len() - 1 - opts.window];
            if old - cur.f <= opts.tol * cur.f.abs().max(1e-12) {
                reason = StopReason::Stalled;
                break;
            }
        }
    }
    Ok(BfgsOutcome {
        best: cur,
        iterations: iter,
        evaluations,
        reason,
        h,
    })
}

/// `H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ`, `ρ = 1/sᵀy`.
fn bfgs_update(h: &mut [f64], s: &[f64], y: &[f64], sy: f64) {
    let n = s.len();
    let rho = 1.0 / sy;
    let hy: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| h[i * n + j] * y[j]).sum())
        .collect();
    let yhy = dot(y, &hy);
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] +=
                -rho * (hy[i] * s[j] + s[i] * hy[j]) + (rho * rho * yhy + rho) * s[i] * s[j];
        }
    }
}

/// Model bracketings before a bracketing on `f` itself (module documentation).
const MAX_MODEL_ROUNDS: usize = 3;
/// Doublings of the step in a bracketing on `f`.
const EXACT_EXPAND: usize = 20;
/// Doublings of the step in a bracketing on the model: the model is local (it knows the
/// peaks near the base point), and cheap trials must not carry a step `2²⁰` times past
/// the BFGS step into a region it says nothing of (on the small loop of
/// `tests/cli_tune.rs` that gave a controller pole at −3·10¹² rad/s).
const MODEL_EXPAND: usize = 6;

/// The weak-Wolfe line search (module documentation). `None`: no point with sufficient
/// decrease was found. The count is of exact evaluations.
fn line_search<A: Clone, O: Objective<A>>(
    cur: &Point<A>,
    d: &[f64],
    gd: f64,
    obj: &mut O,
    opts: &BfgsOptions,
) -> Result<(Option<Point<A>>, usize), SynthesisError> {
    let mut base = cur.aux.clone();
    let mut evals = 0;
    for _ in 0..MAX_MODEL_ROUNDS {
        let mut exact = 0;
        let found = bracket(cur, d, gd, opts, MODEL_EXPAND, |x| {
            match obj.model(x, &base)? {
                Some(v) => Ok((v, true)),
                None => {
                    exact += 1;
                    Ok((obj.eval(x)?, false))
                }
            }
        })?;
        let Some((p, t, modelled)) = found else {
            // No step has sufficient decrease even for `f̃ ≤ f`.
            return Ok((None, evals + exact));
        };
        evals += exact;
        if !modelled {
            return Ok((Some(p), evals));
        }
        let (f, g, aux) = obj.eval(&p.x)?;
        evals += 1;
        if f.is_finite() && f < cur.f + opts.c1 * t * gd {
            // The new point's model tracks its own peaks and those tracked so far.
            let mut aux = aux;
            obj.learn(&mut aux, &base);
            return Ok((Some(Point { x: p.x, f, g, aux }), evals));
        }
        if !obj.learn(&mut base, &aux) {
            break;
        }
    }
    let found = bracket(cur, d, gd, opts, EXACT_EXPAND, |x| {
        evals += 1;
        Ok((obj.eval(x)?, false))
    })?;
    Ok((found.map(|(p, _, _)| p), evals))
}

/// Weak-Wolfe bracketing of `eval` along `d` (module documentation): the accepted point
/// (or the last point with sufficient decrease), its step `t`, and whether its value came
/// from the model (`eval` returns that flag with every evaluation).
#[allow(clippy::type_complexity)]
fn bracket<A: Clone, F>(
    cur: &Point<A>,
    d: &[f64],
    gd: f64,
    opts: &BfgsOptions,
    max_expand: usize,
    mut eval: F,
) -> Result<Option<(Point<A>, f64, bool)>, SynthesisError>
where
    F: FnMut(&[f64]) -> Result<(Evaluation<A>, bool), SynthesisError>,
{
    const MAX_BISECT: usize = 40;
    let (mut lo, mut hi) = (0.0_f64, f64::INFINITY);
    let mut t = 1.0;
    let mut armijo_point: Option<(Point<A>, f64, bool)> = None;
    let (mut nb, mut ne) = (0, 0);
    loop {
        let x: Vec<f64> = cur.x.iter().zip(d).map(|(a, b)| a + t * b).collect();
        let ((f, g, aux), modelled) = eval(&x)?;
        let armijo = f.is_finite() && f < cur.f + opts.c1 * t * gd;
        if !armijo {
            hi = t;
        } else {
            let gtd = dot(&g, d);
            let p = Point { x, f, g, aux };
            armijo_point = Some((p, t, modelled));
            if gtd > opts.c2 * gd {
                break;
            }
            lo = t;
        }
        if hi.is_finite() {
            nb += 1;
            if nb > MAX_BISECT {
                break;
            }
            t = 0.5 * (lo + hi);
        } else {
            ne += 1;
            if ne > max_expand {
                break;
            }
            t *= 2.0;
        }
    }
    Ok(armijo_point)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run<F: Fn(&[f64]) -> (f64, Vec<f64>)>(f: F, x0: Vec<f64>) -> BfgsOutcome<()> {
        let (f0, g0) = f(&x0);
        let start = Point {
            x: x0,
            f: f0,
            g: g0,
            aux: (),
        };
        let opts = BfgsOptions {
            max_iter: 1000,
            tol: 1e-12,
            ..BfgsOptions::default()
        };
        minimise(
            start,
            None,
            |x| {
                let (v, g) = f(x);
                Ok((v, g, ()))
            },
            &opts,
            |_, _| {},
        )
        .expect("test functions never fail")
    }

    #[test]
    fn smooth_rosenbrock() {
        let out = run(
            |x| {
                let (a, b) = (x[0], x[1]);
                let f = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
                let g = vec![
                    -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                    200.0 * (b - a * a),
                ];
                (f, g)
            },
            vec![-1.2, 1.0],
        );
        assert!(
            (out.best.x[0] - 1.0).abs() < 1e-5 && (out.best.x[1] - 1.0).abs() < 1e-5,
            "{:?}",
            out.best.x
        );
    }

    #[test]
    fn nonsmooth_max_of_quadratics_with_barrier() {
        // f = max(|x|₁-like kink): f(x) = max(2 x₀ + x₁², −2 x₀ + x₁²) + |x₁| + 3 (inf for x₀ > 5).
        let out = run(
            |x| {
                if x[0] > 5.0 {
                    return (f64::INFINITY, vec![0.0; 2]);
                }
                let (p, q) = (2.0 * x[0] + x[1] * x[1], -2.0 * x[0] + x[1] * x[1]);
                let s = x[1].signum();
                if p >= q {
                    (p + x[1].abs() + 3.0, vec![2.0, 2.0 * x[1] + s])
                } else {
                    (q + x[1].abs() + 3.0, vec![-2.0, 2.0 * x[1] + s])
                }
            },
            vec![3.0, -2.0],
        );
        assert!((out.best.f - 3.0).abs() < 1e-6, "f = {}", out.best.f);
    }

    /// `f(x) = max_k q_k(x)` over three convex quadratics whose maximum has a kink at the
    /// minimiser; `aux` is the set of branches known (the maximising one for an exact
    /// evaluation). The model is the max over the known branches only: a lower bound,
    /// exact at its base.
    struct Branches {
        exact: usize,
        modelled: usize,
    }

    fn branch(k: usize, x: &[f64]) -> (f64, Vec<f64>) {
        let c = [(1.0, 0.0), (-1.0, 0.5), (0.0, -1.0)][k];
        let (dx, dy) = (x[0] - c.0, x[1] - c.1);
        (dx * dx + 3.0 * dy * dy, vec![2.0 * dx, 6.0 * dy])
    }

    fn max_over(ks: &[usize], x: &[f64]) -> (f64, Vec<f64>, usize) {
        let mut best = (f64::NEG_INFINITY, Vec::new(), 0);
        for &k in ks {
            let (v, g) = branch(k, x);
            if v > best.0 {
                best = (v, g, k);
            }
        }
        best
    }

    impl Objective<Vec<usize>> for Branches {
        fn eval(&mut self, x: &[f64]) -> Result<Evaluation<Vec<usize>>, SynthesisError> {
            self.exact += 1;
            let (v, g, k) = max_over(&[0, 1, 2], x);
            Ok((v, g, vec![k]))
        }
        fn model(
            &mut self,
            x: &[f64],
            base: &Vec<usize>,
        ) -> Result<Option<Evaluation<Vec<usize>>>, SynthesisError> {
            self.modelled += 1;
            let (v, g, _) = max_over(base, x);
            Ok(Some((v, g, Vec::new())))
        }
        fn learn(&mut self, base: &mut Vec<usize>, found: &Vec<usize>) -> bool {
            let before = base.len();
            for k in found {
                if !base.contains(k) {
                    base.push(*k);
                }
            }
            base.len() > before
        }
    }

    /// The three branches as the pieces of `f` (exact evaluations only).
    struct Pieced {
        evaluations: usize,
    }

    impl Objective<Vec<(f64, Vec<f64>)>> for Pieced {
        fn eval(&mut self, x: &[f64]) -> Result<Evaluation<Vec<(f64, Vec<f64>)>>, SynthesisError> {
            self.evaluations += 1;
            let (v, g, _) = max_over(&[0, 1, 2], x);
            Ok((v, g, (0..3).map(|k| branch(k, x)).collect()))
        }
        fn pieces(&self, aux: &Vec<(f64, Vec<f64>)>) -> Option<Pieces> {
            Some(Pieces {
                planes: aux
                    .iter()
                    .map(|(v, g)| Plane {
                        value: *v,
                        grad: g.clone(),
                    })
                    .collect(),
                keys: vec![0, 1, 2],
            })
        }
    }

    #[test]
    fn sqp_steps_on_the_pieces_reach_a_kinked_minimum_in_fewer_iterations() {
        // The minimax of the three quadratics has a kink at its minimiser, where plain BFGS
        // zig-zags; the SQP step of the pieces takes it in a few iterations.
        let x0 = vec![3.0, 2.0];
        let run = |sqp: bool| {
            let mut obj = Pieced { evaluations: 0 };
            let (f, g, aux) = obj.eval(&x0).expect("exact");
            let start = Point {
                x: x0.clone(),
                f,
                g,
                aux,
            };
            let opts = BfgsOptions {
                max_iter: 500,
                tol: 1e-12,
                sqp,
                ..BfgsOptions::default()
            };
            minimise_objective(start, None, &mut obj, &opts, |_, _| {}).expect("runs")
        };
        let (with, without) = (run(true), run(false));
        // The reference minimum: a fine grid around the minimiser both runs find.
        let mut grid = f64::INFINITY;
        let c = &without.best.x;
        for i in -200..=200 {
            for j in -200..=200 {
                let x = [c[0] + i as f64 * 1e-4, c[1] + j as f64 * 1e-4];
                grid = grid.min(max_over(&[0, 1, 2], &x).0);
            }
        }
        assert!(
            with.best.f <= grid + 1e-7,
            "SQP {} vs grid {grid}",
            with.best.f
        );
        assert!(
            without.best.f <= grid + 1e-6,
            "BFGS {} vs grid {grid}",
            without.best.f
        );
        assert!(
            2 * with.iterations < without.iterations,
            "iterations: {} with SQP steps, {} without",
            with.iterations,
            without.iterations
        );
    }

    #[test]
    fn model_line_search_reaches_the_exact_minimum_with_fewer_exact_evaluations() {
        let x0 = vec![3.0, 2.0];
        let start = |obj: &mut Branches| {
            let (f, g, aux) = obj.eval(&x0).expect("exact");
            Point {
                x: x0.clone(),
                f,
                g,
                aux,
            }
        };
        let opts = BfgsOptions {
            max_iter: 200,
            tol: 1e-12,
            ..BfgsOptions::default()
        };
        let mut with_model = Branches {
            exact: 0,
            modelled: 0,
        };
        let s = start(&mut with_model);
        let a = minimise_objective(s, None, &mut with_model, &opts, |_, _| {}).expect("runs");
        let mut exact = Exact(|x: &[f64]| {
            let (v, g, k) = max_over(&[0, 1, 2], x);
            Ok((v, g, vec![k]))
        });
        let (f, g, k) = max_over(&[0, 1, 2], &x0);
        let s = Point {
            x: x0.clone(),
            f,
            g,
            aux: vec![k],
        };
        let b = minimise_objective(s, None, &mut exact, &opts, |_, _| {}).expect("runs");
        // The minimax of the three quadratics: both runs reach the same value.
        assert!(
            (a.best.f - b.best.f).abs() <= 1e-6 * b.best.f,
            "model {} vs exact {}",
            a.best.f,
            b.best.f
        );
        // Every exact evaluation of the model run is counted; the model took the rest.
        assert_eq!(with_model.exact, a.evaluations + 1);
        assert!(with_model.modelled > 0);
        assert!(
            a.evaluations < b.evaluations,
            "exact evaluations: {} with the model, {} without",
            a.evaluations,
            b.evaluations
        );
    }
}
