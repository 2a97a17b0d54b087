//! `skychain robust FILE`: robust analysis of a model's closed loop with its current
//! controller — for each requirement the worst-case weighted H∞ gain over the uncertain
//! parameter box (MATLAB `wcgain`), and the robust stability margin (`robstab`), each as
//! [lower, upper] bounds with the critical frequency and the parameter point that attains
//! them, in physical units.
//!
//! Before each analysis the uncertain system is restricted to the channels concerned (a
//! requirement's and the Δ channels, or for stability the Δ channels only: a mode they do
//! not see is a fixed nominal pole) and cleared of the modes hidden from all of them, which
//! no δ can move: the structurally hidden ones (a weighting filter of another requirement)
//! when stable, and those at s = 0 (a free yaw, integrators cancelled by zeros). Modes at s = 0
//! hidden only at each δ (a non-minimal LFT) are removed point by point by the worst-case
//! gain's evaluations; the certified upper bound then cannot be computed (a pole of `M` on
//! the axis) and is reported as `null`, with the reason in the text output.
//!
//! JSON (`--json`), stable keys: `model`, `requirements` [{`name`, `lower`, `upper`
//! (`null` when infinite or not computed), `omega` (rad/s, `null` at infinite frequency),
//! `upper_omega` (rad/s: where the per-frequency upper bound peaks, or where its
//! certificate failed when `upper` is `null`; `null` when not computed), `boxes` (boxes
//! certified for the upper bound: the whole box, plus with `--split` the sub-boxes of the
//! frequency bands it left to splitting; 0 when not computed), `worst` {parameter:
//! physical value (SI, radians)}}], `stability_margin` {`lower`, `upper`, `omega` (rad/s,
//! of the destabilising point's crossing pole), `mu_omega` (rad/s, where the μ bound behind
//! `lower` peaks), `boxes` (sub-boxes of its branch and bound with `--split`, 0 when none
//! ran), `destabilizing` {parameter: physical value} or `null`} (the
//! margin is in units of the normalised box: 1 is the declared ranges; `null` when skipped
//! or when it cannot be computed, then `stability_error` says why), `seconds`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use faer::{Mat, c64};
use serde_json::{Map, Value, json};
use skychain_runtime::StateSpace;
use skychain_runtime::analysis::remove_structurally_hidden;
use skychain_runtime::robust::{
    RobstabOptions, RobustError, RobustStability, SplitOptions, WcGainOptions, WorstCaseGain,
    robust_stability, select_channels, worst_case_gain,
};
use skychain_runtime::scaling::equilibrate;
use skychain_runtime::uncertain::{UncertainParameter, UncertainSystem};

use crate::analyze::load_plant;
use crate::numfmt::sig;
use crate::progress::Progress;

#[derive(Args)]
pub struct RobustArgs {
    /// The `.chain` model.
    file: PathBuf,
    /// Skip the certified (mixed-μ) upper bound of the worst-case gains (reported as
    /// `null`): the lower bounds and worst parameters only, much faster on large models.
    #[arg(long)]
    no_upper: bool,
    /// Skip the robust stability margin.
    #[arg(long)]
    no_stability: bool,
    /// Analyse only this requirement (repeatable; default: all).
    #[arg(long = "requirement", value_name = "NAME")]
    requirements: Vec<String>,
    /// Branch and bound: where the whole box's bound is more than the tolerance (5 %) above
    /// the lower one, split the parameter box into at most this many sub-boxes per frequency
    /// band, each certified over that band only (1: the whole box only). For the worst-case
    /// gains this tightens the upper bounds; for the stability margin it certifies the
    /// declared box (or, when a destabilising point lies inside it, the box the tolerance
    /// inside that point), or finds a closer destabilising point at a sub-box centre.
    #[arg(long, value_name = "BOXES", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..))]
    split: u32,
    /// Relative gap `upper ≤ lower · (1 + tolerance)` the branch and bound of `--split`
    /// aims at (MATLAB `wcgain`'s relative tolerance): a larger one asks less of the upper
    /// bounds, and costs fewer sub-boxes.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.05)]
    tolerance: f64,
    /// Seed of the random starts and directions (same seed, same result).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// Singular values of `A` below this fraction of `σ_max(A)` are exact zeros (as in
/// `analyze`).
const HIDDEN_TOL: f64 = 1e-15;

/// `sys` without the modes hidden from all its channels (Δ and external), and the number
/// of states removed: first the structurally hidden states (exact; only when their poles
/// are stable or at zero: they are fixed poles of every `F_u(M, Δ)`), then the modes at
/// s = 0 found hidden numerically. The Δ channels are among the channels tested, so a
/// removed mode stays hidden, and fixed, for every δ. (A stable hidden mode left in would
/// put a fixed eigenvalue in every certificate Hamiltonian, which the imaginary-axis test
/// of a badly scaled `M` can take for a crossing.)
///
/// The compiler's realisations are badly scaled (entries from 1e-30 to 1e11), so the test
/// is made on a copy balanced by an exact state similarity and with every input column and
/// output row scaled to a largest entry of 1; the reduction (a state projection) is then
/// mapped back to the original channel scaling. The reduced LFT is checked against the
/// original at a few parameter points and frequencies; if they differ, nothing is removed.
fn without_hidden_modes(sys: &UncertainSystem) -> Result<(UncertainSystem, usize), String> {
    let err = |e: skychain_runtime::LtiError| e.to_string();
    let (m0, structural) =
        remove_structurally_hidden(sys.interconnection(), HIDDEN_TOL).map_err(err)?;
    let sys = &UncertainSystem::new(m0, sys.parameters().to_vec(), sys.channels().to_vec())
        .map_err(err)?;
    let (reduced, numerical) = without_hidden_zero_modes(sys)?;
    Ok((reduced, structural + numerical))
}

/// The numerical step of [`without_hidden_modes`]: the modes at s = 0 hidden from all the
/// channels of `sys`.
fn without_hidden_zero_modes(sys: &UncertainSystem) -> Result<(UncertainSystem, usize), String> {
    let err = |e: skychain_runtime::LtiError| e.to_string();
    let m = equilibrate(sys.interconnection()).map_err(err)?.system;
    let (n, p, q) = (m.nstates(), m.noutputs(), m.ninputs());
    let col_scale: Vec<f64> = (0..q)
        .map(|j| {
            let x = (0..n).fold(0.0_f64, |a, i| a.max(m.b()[(i, j)].abs()));
            if x > 0.0 { 1.0 / x } else { 1.0 }
        })
        .collect();
    let row_scale: Vec<f64> = (0..p)
        .map(|i| {
            let x = (0..n).fold(0.0_f64, |a, j| a.max(m.c()[(i, j)].abs()));
            if x > 0.0 { 1.0 / x } else { 1.0 }
        })
        .collect();
    let scaled = StateSpace::new(
        m.a().to_owned(),
        Mat::from_fn(n, q, |i, j| m.b()[(i, j)] * col_scale[j]),
        Mat::from_fn(p, n, |i, j| m.c()[(i, j)] * row_scale[i]),
        Mat::from_fn(p, q, |i, j| m.d()[(i, j)] * row_scale[i] * col_scale[j]),
    )
    .map_err(err)?;
    let (r, removed) = reduce_zero_modes(scaled).map_err(err)?;
    if removed == 0 {
        return Ok((sys.clone(), 0));
    }
    let k = r.nstates();
    let reduced = StateSpace::new(
        r.a().to_owned(),
        Mat::from_fn(k, q, |i, j| r.b()[(i, j)] / col_scale[j]),
        Mat::from_fn(p, k, |i, j| r.c()[(i, j)] / row_scale[i]),
        m.d().to_owned(),
    )
    .and_then(|s| s.with_inputs(m.inputs().iter().cloned()))
    .and_then(|s| s.with_outputs(m.outputs().iter().cloned()))
    .map_err(err)?;
    let reduced = UncertainSystem::new(reduced, sys.parameters().to_vec(), sys.channels().to_vec())
        .map_err(err)?;
    // The check: same frequency response at the nominal and at two other points.
    let kp = sys.parameters().len();
    let points = [
        vec![0.0; kp],
        (0..kp)
            .map(|i| if i % 2 == 0 { 0.7 } else { -0.7 })
            .collect(),
        (0..kp)
            .map(|i| 0.5 - 0.9 * ((i * 7 + 3) % 11) as f64 / 10.0)
            .collect::<Vec<_>>(),
    ];
    for d in &points {
        let (Ok(a), Ok(b)) = (sys.at_delta(d), reduced.at_delta(d)) else {
            continue;
        };
        for e in -2..=4 {
            let s = c64::new(0.0, 0.37 * 10f64.powi(e));
            let (ga, gb) = (a.eval(s).map_err(err)?, b.eval(s).map_err(err)?);
            let diff = (&ga - &gb).norm_l2();
            let close = diff <= 1e-6 * ga.norm_l2().max(1e-300);
            if !close {
                return Ok((sys.clone(), 0));
            }
        }
    }
    Ok((reduced, removed))
}

/// Null space of `m` (orthonormal columns): its right singular vectors of singular value at
/// most `tol · max(1, σ_max)`.
fn null_space(m: &Mat<f64>, tol: f64) -> Result<Mat<f64>, skychain_runtime::LtiError> {
    let svd = m.svd().map_err(|_| skychain_runtime::LtiError::NonFinite {
        context: "hidden zero modes: SVD".into(),
    })?;
    let (rows, cols) = (m.nrows(), m.ncols());
    let smax = if rows.min(cols) > 0 { svd.S()[0] } else { 0.0 };
    let rank = (0..rows.min(cols))
        .filter(|&i| svd.S()[i] > tol * smax.max(1.0))
        .count();
    Ok(svd.V().subcols(rank, cols - rank).to_owned())
}

/// Removes, one step at a time, the modes at s = 0 of `m` (`A` with exact zero singular
/// values, below `HIDDEN_TOL · σ_max(A)`) that are unobservable (right null vectors `v` of
/// `A` with `C v = 0`) or uncontrollable (left null vectors `w` with `wᵀ B = 0`), however
/// they are mixed: the states are restricted to the orthogonal complement of the
/// unobservable directions (`x = N b`, exact since `A v = 0`, `C v = 0`), or to that of the
/// uncontrollable left directions (an invariant subspace holding every response from a zero
/// initial state). Repeated until none is left, which also clears Jordan chains at zero.
/// `m` should have input columns and output rows of unit size (the test on `C v`, `wᵀ B` is
/// absolute, 1e-9).
fn reduce_zero_modes(mut m: StateSpace) -> Result<(StateSpace, usize), skychain_runtime::LtiError> {
    let n0 = m.nstates();
    loop {
        let n = m.nstates();
        if n == 0 {
            break;
        }
        let a = m.a().to_owned();
        let v0 = null_space(&a, HIDDEN_TOL)?;
        if v0.ncols() == 0 {
            break;
        }
        let w0 = null_space(&a.transpose().to_owned(), HIDDEN_TOL)?;
        let cv = m.c() * &v0;
        let k = null_space(&cv, 1e-9)?;
        let hidden = if cv.nrows() == 0 || k.ncols() > 0 {
            if cv.nrows() == 0 {
                v0.clone()
            } else {
                &v0 * &k
            }
        } else {
            let wb = w0.transpose() * m.b();
            let wbt = wb.transpose().to_owned();
            let kk = null_space(&wbt, 1e-6)?;
            if kk.ncols() == 0 {
                break;
            }
            &w0 * &kk
        };
        // Orthonormal complement of span(hidden).
        let svd = hidden
            .svd()
            .map_err(|_| skychain_runtime::LtiError::NonFinite {
                context: "hidden zero modes: complement".into(),
            })?;
        let h = hidden.ncols();
        let nb = svd.U().subcols(h, n - h).to_owned();
        m = StateSpace::new(
            nb.transpose() * m.a() * &nb,
            nb.transpose() * m.b(),
            m.c() * &nb,
            m.d().to_owned(),
        )?;
    }
    Ok((m.clone(), n0 - m.nstates()))
}

/// A finite number, or `null` (JSON has no infinity).
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// `{name: value}` in parameter order.
fn named(params: &[UncertainParameter], values: &[f64]) -> Value {
    let map: Map<String, Value> = params
        .iter()
        .zip(values)
        .map(|(p, &v)| (p.name.clone(), num(v)))
        .collect();
    Value::Object(map)
}

/// `name = value unit, …` for the text output.
fn point_text(params: &[UncertainParameter], values: &[f64]) -> String {
    params
        .iter()
        .zip(values)
        .map(|(p, &v)| {
            if p.unit.is_empty() {
                format!("{} = {}", p.name, sig(v, 4))
            } else {
                format!("{} = {} {}", p.name, sig(v, 4), p.unit)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn bound_text(x: f64) -> String {
    if x.is_finite() {
        sig(x, 5)
    } else {
        "∞".into()
    }
}

/// The frequency where the certified upper bound peaks, or where its certificate failed
/// (`null` when not computed or at infinite frequency).
fn upper_omega(r: &RequirementResult) -> Value {
    if r.wc.certificate.is_none() {
        return Value::Null;
    }
    num(r.wc.upper_omega)
}

/// The boxes certified for the upper bound: the whole box, plus the sub-boxes of the
/// frequency bands it left to splitting (0 when not computed).
fn boxes(r: &RequirementResult) -> usize {
    match (&r.wc.split, &r.wc.certificate) {
        (Some(s), _) => 1 + s.nboxes(),
        (None, Some(_)) => 1,
        (None, None) => 0,
    }
}

struct RequirementResult {
    name: String,
    wc: WorstCaseGain,
    /// Why the certified upper bound could not be computed.
    upper_failure: Option<String>,
    hidden: usize,
    seconds: f64,
}

pub fn run(args: &RobustArgs) -> Result<ExitCode, String> {
    let start = Instant::now();
    if !(args.tolerance >= 0.0 && args.tolerance.is_finite()) {
        return Err(format!(
            "--tolerance must be a finite fraction ≥ 0, got {}",
            args.tolerance
        ));
    }
    let plant = load_plant(&args.file)?;
    if plant.requirements.is_empty() {
        return Err(format!(
            "{}: the model has no requirement",
            args.file.display()
        ));
    }
    for name in &args.requirements {
        if !plant.requirements.iter().any(|r| &r.name == name) {
            return Err(format!(
                "{}: no requirement `{name}` (the model has {})",
                args.file.display(),
                plant
                    .requirements
                    .iter()
                    .map(|r| format!("`{}`", r.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    let chosen: Vec<_> = plant
        .requirements
        .iter()
        .filter(|r| args.requirements.is_empty() || args.requirements.contains(&r.name))
        .collect();
    let closed = plant.closed_loop().map_err(|e| e.to_string())?;
    let params = closed.parameters().to_vec();
    if params.is_empty() {
        return Err(format!(
            "{}: the model has no uncertain parameter",
            args.file.display()
        ));
    }
    let steps = chosen.len() + usize::from(!args.no_stability);
    let progress = Progress::new(steps as u64, "analyses", args.json);

    // Robust stability, on the Δ channels and those of every requirement.
    let mut stability: Option<(RobustStability, usize, f64)> = None;
    let mut stability_error: Option<String> = None;
    if !args.no_stability {
        progress.message("robust stability margin".into());
        let t0 = Instant::now();
        let sys = select_channels(&closed, &[], &[]).map_err(|e| e.to_string())?;
        let (sys, hidden) = without_hidden_modes(&sys)?;
        let opts = RobstabOptions {
            seed: args.seed,
            split: SplitOptions {
                max_boxes: args.split as usize,
                tolerance: args.tolerance,
            },
            ..RobstabOptions::default()
        };
        match robust_stability(&sys, &opts) {
            Ok(rs) => stability = Some((rs, hidden, t0.elapsed().as_secs_f64())),
            // Not fatal: the worst-case gains are still worth reporting.
            Err(e) => stability_error = Some(e.to_string()),
        }
        progress.inc();
    }

    // Worst-case gain of each requirement.
    let mut results = Vec::new();
    for r in &chosen {
        progress.message(format!("worst-case gain of `{}`", r.name));
        let t0 = Instant::now();
        let sys = select_channels(&closed, &r.inputs, &r.outputs).map_err(|e| e.to_string())?;
        let (sys, hidden) = without_hidden_modes(&sys)?;
        let opts = WcGainOptions {
            seed: args.seed,
            upper_bound: !args.no_upper,
            split: SplitOptions {
                max_boxes: args.split as usize,
                tolerance: args.tolerance,
            },
            ..WcGainOptions::default()
        };
        let fail = |e: RobustError| format!("requirement `{}`: worst-case gain: {e}", r.name);
        // A certificate needs `M` free of imaginary-axis poles; without one the lower bound
        // still stands.
        let (wc, upper_failure) = match worst_case_gain(&sys, &opts) {
            Ok(wc) => (wc, None),
            Err(e) if opts.upper_bound => {
                let lower_only = WcGainOptions {
                    upper_bound: false,
                    ..opts
                };
                (
                    worst_case_gain(&sys, &lower_only).map_err(fail)?,
                    Some(e.to_string()),
                )
            }
            Err(e) => return Err(fail(e)),
        };
        results.push(RequirementResult {
            name: r.name.clone(),
            wc,
            upper_failure,
            hidden,
            seconds: t0.elapsed().as_secs_f64(),
        });
        progress.inc();
    }
    progress.finish();
    let seconds = start.elapsed().as_secs_f64();

    if args.json {
        let requirements: Vec<Value> = results
            .iter()
            .map(|r| {
                json!({
                    "name": r.name,
                    "lower": num(r.wc.lower),
                    "upper": num(r.wc.upper),
                    "omega": num(r.wc.omega),
                    "upper_omega": upper_omega(r),
                    "boxes": boxes(r),
                    "worst": named(&params, &r.wc.worst_physical),
                })
            })
            .collect();
        let margin = match &stability {
            Some((rs, _, _)) => json!({
                "lower": num(rs.lower),
                "upper": num(rs.upper),
                "omega": num(rs.omega),
                "mu_omega": num(rs.mu_peak_omega),
                "boxes": rs.split.as_ref().map_or(0, |s| s.bound.nboxes()),
                "destabilizing": rs
                    .destabilizing_physical
                    .as_ref()
                    .map_or(Value::Null, |p| named(&params, p)),
            }),
            None => Value::Null,
        };
        let report = json!({
            "model": args.file.display().to_string(),
            "requirements": requirements,
            "stability_margin": margin,
            "seconds": seconds,
        });
        let mut report = report;
        if let Some(e) = &stability_error {
            report["stability_error"] = json!(e);
        }
        println!("{report}");
        return Ok(ExitCode::SUCCESS);
    }

    println!(
        "{}: closed loop with {} states, {} uncertain parameters, {} Δ channels",
        args.file.display(),
        closed.interconnection().nstates(),
        params.len(),
        closed.nchannels()
    );
    if let Some((rs, hidden, secs)) = &stability {
        println!(
            "robust stability margin: [{}, {}] (1 = the declared ranges) at {} rad/s ({} hidden poles removed; {:.2} s)",
            bound_text(rs.lower),
            bound_text(rs.upper),
            bound_text(rs.omega),
            hidden,
            secs
        );
        match &rs.destabilizing_physical {
            Some(p) => println!("  destabilising: {}", point_text(&params, p)),
            None => println!("  no destabilising point found"),
        }
        if let Some(split) = &rs.split {
            let b = &split.bound;
            let outcome = if split.certified() {
                "certified robustly stable"
            } else if b.unstable_point.is_some() {
                "not robustly stable: an unstable sub-box centre is the destabilising point"
            } else {
                "not certified within the sub-box budget"
            };
            // A sub-box the branch and bound left over 1 has no certified level (its sweep
            // stopped at the first bound over 1): the largest bound met is shown instead.
            let met = b
                .bands
                .iter()
                .flat_map(|band| &band.boxes)
                .filter(|sb| sb.level() > 1.0)
                .map(|sb| sb.certificate.peak_value)
                .fold(f64::NEG_INFINITY, f64::max);
            let level = if b.level.is_finite() || !met.is_finite() {
                format!("μ bound {}", bound_text(b.level))
            } else {
                format!("largest bound met {}", bound_text(met))
            };
            println!(
                "  branch and bound over {} × the declared ranges: {outcome} ({level} over {} sub-boxes in {} band(s))",
                bound_text(split.scale),
                b.nboxes(),
                b.bands.len()
            );
        }
    }
    if let Some(e) = &stability_error {
        println!("robust stability margin: not computed: {e}");
    }
    println!("  requirement        lower        upper   ω (rad/s)   seconds");
    for r in &results {
        println!(
            "  {:<14} {:>9} {:>12} {:>11} {:>9.2}",
            r.name,
            bound_text(r.wc.lower),
            if args.no_upper || r.upper_failure.is_some() {
                "n/a".into()
            } else {
                bound_text(r.wc.upper)
            },
            bound_text(r.wc.omega),
            r.seconds
        );
        println!("    worst: {}", point_text(&params, &r.wc.worst_physical));
        if r.wc.certificate.is_some() {
            let what = if r.wc.upper.is_finite() {
                "peaks"
            } else {
                "fails"
            };
            println!(
                "    upper bound {what} at {} rad/s over {} sub-box(es)",
                bound_text(r.wc.upper_omega),
                boxes(r)
            );
        }
        if let Some(why) = &r.upper_failure {
            println!("    no certified upper bound: {why}");
        }
        if r.hidden > 0 {
            println!("    ({} hidden poles removed)", r.hidden);
        }
    }
    println!("{:.2} s", seconds);
    Ok(ExitCode::SUCCESS)
}
