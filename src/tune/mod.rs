//! `skychain tune FILE`: robust structured H∞ tuning of a model's tunable elements (fixed-order
//! transfer functions, scalars in the LFT), what `systune` does in the paper: minimise the
//! worst-case objective γ subject to the constraints `γ < bound`, with a stable closed loop
//! over the uncertain parameter box.
//!
//! This module owns the command: the problem is built by
//! [`skychain_runtime::synthesis::PlantBridge`] (nominal scenario first), tuned by
//! `tune_robust` (the active-scenario loop) with a worst-case oracle that samples the box
//! (the nominal, the vertices or a seeded subset of them, seeded random points), refines
//! the worst by greedy coordinate moves, looks for an unstable point the samples missed by
//! the spectral-abscissa ascent of `skychain robust` (narrow tongues of the box where two
//! lightly damped modes coalesce), and evaluates every point exactly as `skychain
//! analyze` does (hidden poles at s = 0 removed per requirement). A point where the closed
//! loop cannot be formed or analysed is no scenario to tune on (the search passes over it)
//! and the design is not shown to work there (the check counts it as unstable); both are
//! counted in the report. Before the loop may stop, the oracle also searches the random
//! points of the final check, so the check (those points, the active set and the last
//! worst case) confirms the design the loop stopped on rather than sampling afresh; a
//! point that both searches miss is for `skychain robust` to find. The result is printed
//! and optionally written back as a `.chain` file (`--out`): the source text with the
//! initial values of the `tunable` statements replaced (spans of the parsed file), so that
//! `analyze` on it gives the tuned γ.
//!
//! The model's `stage` statements make a tuning procedure (the paper's K1 from a 2nd-order
//! K0 with τ held, then K2 with everything free): each stage sets the tunables it names
//! (`start`/`fix NAME = VALUE`; a `tunable tf` from a declared `tf`, padded to its order by
//! [`skychain_runtime::plant::Tunable::set_transfer_function`]), holds the `fix`ed ones (closed into the plant,
//! [`skychain_runtime::plant::GeneralizedPlant::with_fixed`]) and tunes the others from the
//! previous stage's result; `--stage NAME` runs one stage from the file's values. A model
//! without stages is tuned in one stage, `robust`, over all its tunables.
//!
//! JSON (`--json`), stable keys: `model`, `requirements`, `seed`, `restarts`, `stages` (one
//! per tuning stage, in order) each with `name`, `gamma` [worst case over the
//! checked points, per requirement], `gamma_nominal`, `stable` (at every checked point),
//! `feasible` (every constraint met on the checked points), `parameters` [`{name, value}` or
//! `{name, num, den}`], `iterations`, `norm_evaluations`, `active_scenarios`, `active_deltas`,
//! `rounds` (each with `active_scenarios`, `tuned_objective`, `tuned_constraint`,
//! `worst_objective`, `worst_constraint` in synthesis units, constraints divided by their
//! bound; and the round's `iterations`, `norm_evaluations`, `tune_seconds`,
//! `search_seconds`), `converged`, `checked_points`, `unevaluated_points` (checked points whose
//! closed loop could not be formed or analysed: counted as unstable),
//! `search_unevaluated_points` (the same over the worst-case searches, which pass over such
//! a point), `seconds`; then `out` (file written or null), `seconds`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use skychain_runtime::plant::{GeneralizedPlant, Tunable, TunableKind};
use skychain_runtime::synthesis::{
    Phase, PlantBridge, Progress as TuneProgress, RobustTuneOptions, TuneOptions, tune_robust,
};

use crate::numfmt::sig;

mod rewrite;
mod search;
use rewrite::{ImportBase, rewrite_source, tf_text};
use search::{PointGammas, gammas_at, search_points, settle_on_check, unstable_point, worst_point};

#[derive(Args)]
pub struct TuneArgs {
    /// The `.chain` model (its tunable values are the starting point).
    file: PathBuf,
    /// Seed of the random restarts and of the worst-case search.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of optimiser runs per round (the initial point plus random perturbations),
    /// run in parallel.
    #[arg(long, default_value_t = 1)]
    restarts: usize,
    /// Random points of the worst-case search, per round.
    #[arg(long, default_value_t = 32)]
    samples: usize,
    /// Random points of the final check of the tuned design.
    #[arg(long, default_value_t = 64)]
    check_samples: usize,
    /// Maximum rounds of the active-scenario loop.
    #[arg(long, default_value_t = 10)]
    max_rounds: usize,
    /// Stop each optimiser run after about this many iterations (stabilisation and descents
    /// together; default: until converged): a short tune that improves a design without
    /// converging.
    #[arg(long)]
    max_iterations: Option<usize>,
    /// A descent stops when its objective decreased by less than this fraction over the
    /// last 10 iterations (systune's `SoftTol`).
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    /// The level the optimiser drives the hard requirements to on the active scenarios (at
    /// most 1): a little below 1 leaves room for the worst case found off them.
    #[arg(long, default_value_t = 0.999)]
    hard_target: f64,
    /// Run only this stage of the model's tuning procedure (`stage NAME: ...`), from the
    /// file's values (default: every stage, in order, each from the previous result).
    #[arg(long)]
    stage: Option<String>,
    /// Write the tuned model here (the source with the tuned values).
    #[arg(long)]
    out: Option<PathBuf>,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Also print the progress as plain lines on stderr (at most one a second), e.g. when
    /// piped into a log.
    #[arg(long)]
    verbose: bool,
}

#[derive(Serialize)]
struct Parameter {
    name: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    value: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    num: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    den: Option<Vec<f64>>,
}

#[derive(Serialize)]
struct Round {
    active_scenarios: usize,
    /// γ tuned on the active set (synthesis units: constraints divided by their bound).
    tuned_objective: f64,
    tuned_constraint: f64,
    worst_objective: Option<f64>,
    worst_constraint: Option<f64>,
    /// The round's tuning: iterations of its best run, H∞ norms of all its runs, and
    /// wall time; then the wall time of its worst-case search (s).
    iterations: usize,
    norm_evaluations: usize,
    tune_seconds: f64,
    search_seconds: f64,
}

#[derive(Serialize)]
struct Stage {
    name: String,
    gamma: Vec<Option<f64>>,
    gamma_nominal: Vec<Option<f64>>,
    stable: bool,
    feasible: bool,
    parameters: Vec<Parameter>,
    iterations: usize,
    norm_evaluations: usize,
    active_scenarios: usize,
    active_deltas: Vec<Vec<f64>>,
    rounds: Vec<Round>,
    converged: bool,
    checked_points: usize,
    /// Checked points whose closed loop could not be formed or analysed (counted unstable).
    unevaluated_points: usize,
    /// The same over the worst-case searches of all rounds (passed over).
    search_unevaluated_points: usize,
    seconds: f64,
}

#[derive(Serialize)]
struct Report {
    model: String,
    requirements: Vec<String>,
    seed: u64,
    restarts: usize,
    stages: Vec<Stage>,
    out: Option<String>,
    seconds: f64,
}

/// A live one-line status on stderr (hidden when piped or for JSON), and with `verbose`
/// plain lines on stderr at most once a second.
struct Status {
    bar: ProgressBar,
    verbose: Option<(Instant, std::sync::Mutex<f64>)>,
}

impl Status {
    fn new(quiet: bool, verbose: bool) -> Self {
        use std::io::IsTerminal;
        let bar = if quiet || !std::io::stderr().is_terminal() {
            ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden())
        } else {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} {spinner} {msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            bar.enable_steady_tick(Duration::from_millis(200));
            bar
        };
        let verbose = verbose.then(|| (Instant::now(), std::sync::Mutex::new(f64::NEG_INFINITY)));
        Self { bar, verbose }
    }
    fn set(&self, msg: String) {
        if let Some((t0, last)) = &self.verbose {
            let now = t0.elapsed().as_secs_f64();
            if let Ok(mut l) = last.lock()
                && now - *l >= 1.0
            {
                *l = now;
                eprintln!("[{now:8.1} s] {msg}");
            }
        }
        self.bar.set_message(msg);
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn parameters(plant: &GeneralizedPlant, tunables: &[Tunable]) -> Vec<Parameter> {
    tunables
        .iter()
        .filter(|t| t.repeats > 0 || plant.tunables.iter().any(|u| u.name == t.name))
        .map(|t| match &t.kind {
            TunableKind::Scalar { value, .. } => Parameter {
                name: t.name.clone(),
                value: Some(*value),
                num: None,
                den: None,
            },
            TunableKind::Tf { num, den, .. } => Parameter {
                name: t.name.clone(),
                value: None,
                num: Some(num.clone()),
                den: Some(den.clone()),
            },
        })
        .collect()
}

fn finite(v: &[f64]) -> Vec<Option<f64>> {
    v.iter()
        .map(|x| if x.is_finite() { Some(*x) } else { None })
        .collect()
}

/// One stage of the procedure as the command runs it: its name, the tunables it sets
/// (`start`/`fix NAME = VALUE`: scalars in SI units, transfer functions from a declared
/// `tf`, numerator and denominator in descending powers) and those it holds.
struct StageSpec {
    name: String,
    set: Vec<(usize, f64)>,
    set_tf: Vec<(usize, Vec<f64>, Vec<f64>)>,
    fixed: Vec<usize>,
}

/// The stages to run: the model's `stage` statements (or the one named by `--stage`), each
/// resolved against the plant's tunables; one stage `robust` that tunes everything when the
/// model declares none.
fn stage_specs(
    args: &TuneArgs,
    module: &skychain_dsl::ir::Module,
    plant: &GeneralizedPlant,
) -> Result<Vec<StageSpec>, String> {
    if module.stages.is_empty() {
        if let Some(name) = &args.stage {
            return Err(format!(
                "--stage {name}: {} declares no `stage`",
                args.file.display()
            ));
        }
        return Ok(vec![StageSpec {
            name: "robust".into(),
            set: Vec::new(),
            set_tf: Vec::new(),
            fixed: Vec::new(),
        }]);
    }
    let chosen: Vec<&skychain_dsl::ir::Stage> = match &args.stage {
        Some(name) => {
            let st = module
                .stages
                .iter()
                .find(|s| &s.name == name)
                .ok_or_else(|| {
                    let names: Vec<&str> = module.stages.iter().map(|s| s.name.as_str()).collect();
                    format!(
                        "--stage {name}: no such stage (the model has: {})",
                        names.join(", ")
                    )
                })?;
            vec![st]
        }
        None => module.stages.iter().collect(),
    };
    chosen
        .into_iter()
        .map(|st| {
            let mut spec = StageSpec {
                name: st.name.clone(),
                set: Vec::new(),
                set_tf: Vec::new(),
                fixed: Vec::new(),
            };
            for item in &st.items {
                let i = plant
                    .tunables
                    .iter()
                    .position(|t| t.name == item.tunable)
                    .ok_or_else(|| {
                        format!(
                            "stage {}: `{}` is not a tunable element of the loop",
                            st.name, item.tunable
                        )
                    })?;
                if let Some(v) = item.value {
                    spec.set.push((i, v));
                }
                if let Some((num, den)) = &item.transfer {
                    spec.set_tf.push((i, num.clone(), den.clone()));
                }
                if item.fixed {
                    spec.fixed.push(i);
                }
            }
            Ok(spec)
        })
        .collect()
}

pub fn run(args: &TuneArgs) -> Result<ExitCode, String> {
    let start = Instant::now();
    let checked = crate::model::check(&args.file)?;
    let module = checked
        .module
        .as_ref()
        .expect("invariant: check() returns only checked modules");
    let mut plant = crate::model::plant(&checked, &args.file)?;
    let specs = stage_specs(args, module, &plant)?;
    let k = plant.system.parameters().len();
    let status = Status::new(args.json, args.verbose);
    let mut stages = Vec::new();
    let mut oracle_evals = Vec::new();
    for (n, spec) in specs.iter().enumerate() {
        for &(i, v) in &spec.set {
            if let TunableKind::Scalar { value, .. } = &mut plant.tunables[i].kind {
                *value = v;
            }
        }
        for (i, num, den) in &spec.set_tf {
            plant.tunables[*i]
                .set_transfer_function(num, den)
                .map_err(|e| format!("stage {}: {e}", spec.name))?;
        }
        let held = plant.with_fixed(&spec.fixed).map_err(|e| e.to_string())?;
        let label = if specs.len() > 1 {
            format!("stage {} ({}/{}), ", spec.name, n + 1, specs.len())
        } else {
            String::new()
        };
        let (stage, tuned, evals) = tune_stage(args, &held, &spec.name, &label, &status)
            .inspect_err(|_| status.finish())?;
        oracle_evals.push(evals);
        for (t, new) in plant.tunables.iter_mut().zip(tuned.tunables) {
            t.kind = new.kind;
        }
        stages.push(stage);
    }
    status.finish();

    let mut written = None;
    if let Some(out) = &args.out {
        let text = std::fs::read_to_string(&args.file)
            .map_err(|e| format!("{}: {e}", args.file.display()))?;
        let imports = ImportBase::new(&args.file, out)?;
        let new = rewrite_source(&text, &plant.tunables, imports.as_ref())?;
        std::fs::write(out, new).map_err(|e| format!("{}: {e}", out.display()))?;
        written = Some(out.display().to_string());
    }
    let report = Report {
        model: args.file.display().to_string(),
        requirements: plant.requirements.iter().map(|r| r.name.clone()).collect(),
        seed: args.seed,
        restarts: args.restarts.max(1),
        stages,
        out: written,
        seconds: start.elapsed().as_secs_f64(),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| e.to_string())?
        );
    } else {
        print_human(&report, k, &oracle_evals);
    }
    Ok(ExitCode::SUCCESS)
}

/// One robust tuning of the plant's (free) tunables from their current values: the stage's
/// report, the tuned plant and the closed-loop evaluations of the worst-case search.
fn tune_stage(
    args: &TuneArgs,
    plant: &GeneralizedPlant,
    name: &str,
    label: &str,
    status: &Status,
) -> Result<(Stage, GeneralizedPlant, usize), String> {
    let start = Instant::now();
    if !(args.tolerance.is_finite() && (0.0..1.0).contains(&args.tolerance)) {
        return Err(format!(
            "--tolerance must be in [0, 1), got {}",
            args.tolerance
        ));
    }
    if !(args.hard_target > 0.0 && args.hard_target <= 1.0) {
        return Err(format!(
            "--hard-target must be in (0, 1], got {}",
            args.hard_target
        ));
    }
    let bridge = PlantBridge::new(plant).map_err(|e| e.to_string())?;
    if bridge.blocks().is_empty() {
        return Err(format!(
            "{}: {}",
            args.file.display(),
            if plant.tunables.iter().any(|t| t.repeats == 0) && !plant.tunables.is_empty() {
                format!("stage {name} holds every tunable element of the loop: nothing to tune")
            } else {
                "the model has no tunable element in its loop".to_string()
            }
        ));
    }
    let k = plant.system.parameters().len();
    let nominal = vec![0.0; k];
    let problem = bridge
        .problem(plant, std::slice::from_ref(&nominal))
        .map_err(|e| e.to_string())?;

    let round = AtomicUsize::new(1);
    let active = AtomicUsize::new(1);
    let report_progress = |p: &TuneProgress| {
        let phase = match p.phase {
            Phase::Stabilisation => "stabilising",
            Phase::Descent => "descent",
        };
        status.set(format!(
            "{label}round {} ({} active scenarios), run {}: {phase}, iteration {}, objective {}, constraint {}",
            round.load(Ordering::Relaxed),
            active.load(Ordering::Relaxed),
            p.restart,
            p.iteration,
            sig(p.objective, 4),
            sig(p.constraint, 4),
        ));
    };
    let opts = RobustTuneOptions {
        tune: TuneOptions {
            seed: args.seed,
            restarts: args.restarts.max(1),
            iteration_budget: args.max_iterations.map(|n| n.max(1)),
            tolerance: args.tolerance,
            hard_target: args.hard_target,
            ..TuneOptions::default()
        },
        max_rounds: args.max_rounds.max(1),
        ..RobustTuneOptions::default()
    };
    // The random points of the final check, which the oracle searches too before the loop
    // may stop (`settle_on_check`).
    let check_points = search_points(k, args.check_samples, args.seed ^ 0xc4ec_0000);
    let mut deltas: Vec<Vec<f64>> = vec![nominal.clone()];
    let mut candidate: Option<Vec<f64>> = None;
    let mut oracle_error: Option<String> = None;
    let mut oracle_evals = 0usize;
    let mut oracle_failed = 0usize;
    let mut calls = 0u64;
    // The check points' values of the last design the oracle settled on, with its
    // parameters: the final check reuses them when it checks that same design.
    let mut settled: Option<(Vec<f64>, PointGammas)> = None;
    let result = tune_robust(&problem, &opts, Some(&report_progress), |res| {
        // The previous candidate was added to the active set (the loop goes on).
        if let Some(c) = candidate.take() {
            deltas.push(c);
        }
        calls += 1;
        status.set(format!(
            "{label}round {}: worst-case search over the parameter box",
            round.load(Ordering::Relaxed)
        ));
        let r = round.load(Ordering::Relaxed);
        if let Some(i) = res.parameters.iter().position(|x| !x.is_finite()) {
            oracle_error = Some(format!(
                "round {r}: the tuning returned a non-finite parameter (internal parameter {i} is {})",
                res.parameters[i]
            ));
            return None;
        }
        let tuned = match bridge.plant_at(plant, &problem, &res.parameters) {
            Ok(p) => p,
            Err(e) => {
                oracle_error = Some(format!("round {r}: {e}"));
                return None;
            }
        };
        let points = search_points(k, args.samples, args.seed.wrapping_add(calls));
        let mut evaluated = None;
        let w = worst_point(&bridge, &tuned, &points, res.objective, res.constraint).and_then(
            |w| {
                let settle = (res.objective, res.constraint, opts.tolerance);
                settle_on_check(&bridge, &tuned, &check_points, w, settle, &mut evaluated)
            },
        );
        settled = evaluated.map(|gs| (res.parameters.clone(), gs));
        let w = match w {
            Ok(w) => w,
            Err(e) => {
                oracle_error = Some(format!("round {r}: {e}"));
                return None;
            }
        };
        oracle_evals += w.evals;
        oracle_failed += w.failed;
        let scenario = match bridge.scenario(plant, &w.delta) {
            Ok(s) => s,
            Err(e) => {
                oracle_error = Some(format!(
                    "round {r}: the plant at the worst point {:?}: {e}",
                    w.delta
                ));
                return None;
            }
        };
        candidate = Some(w.delta);
        round.fetch_add(1, Ordering::Relaxed);
        active.store(deltas.len() + 1, Ordering::Relaxed);
        Some(scenario)
    })
    .map_err(|e| e.to_string())?;
    if let Some(e) = oracle_error {
        return Err(format!("worst-case search: {e}"));
    }
    // The last candidate was not added to the active set; the check below covers it.
    let last_candidate = candidate.take();
    status.set(format!(
        "{label}checking the tuned design over the parameter box"
    ));
    let tuned = bridge
        .plant_at(plant, &problem, &result.result.parameters)
        .map_err(|e| e.to_string())?;
    let reused = settled
        .filter(|(p, gs)| *p == result.result.parameters && gs.len() == check_points.len())
        .map(|(_, gs)| gs);
    let mut check = check_points;
    let ncheck = check.len();
    check.extend(deltas.iter().cloned());
    check.extend(last_candidate);
    let nreq = plant.requirements.len();
    let gs = match reused {
        Some(mut gs) => {
            gs.extend(gammas_at(&tuned, &check[ncheck..])?);
            gs
        }
        None => gammas_at(&tuned, &check)?,
    };
    let unevaluated = gs.iter().filter(|g| g.is_none()).count();
    let mut gs: Vec<Vec<f64>> = gs
        .into_iter()
        .map(|g| g.unwrap_or_else(|| vec![f64::INFINITY; nreq]))
        .collect();
    if gs.iter().all(|g| g.iter().all(|x| x.is_finite()))
        && let Some(d) = unstable_point(&tuned, &check)?
    {
        check.push(d);
        gs.push(vec![f64::INFINITY; nreq]);
    }
    let mut worst = vec![f64::NEG_INFINITY; nreq];
    for g in &gs {
        for r in 0..nreq {
            worst[r] = worst[r].max(g[r]);
        }
    }
    let stable = gs.iter().all(|g| g.iter().all(|x| x.is_finite()));
    let feasible = stable
        && plant
            .requirements
            .iter()
            .zip(&worst)
            .zip(&bridge.bounds)
            .all(|((r, g), b)| r.objective || *g <= *b);

    let stage = Stage {
        name: name.to_string(),
        gamma: finite(&worst),
        gamma_nominal: finite(&gs[0]),
        stable,
        feasible,
        parameters: parameters(plant, &tuned.tunables),
        iterations: result.result.iterations,
        norm_evaluations: result.norm_evaluations,
        active_scenarios: result.active.len(),
        active_deltas: deltas.clone(),
        rounds: result
            .rounds
            .iter()
            .map(|r| Round {
                active_scenarios: r.active_scenarios,
                tuned_objective: r.tuned_objective,
                tuned_constraint: r.tuned_constraint,
                worst_objective: r.worst.map(|w| w.0),
                worst_constraint: r.worst.map(|w| w.1),
                iterations: r.iterations,
                norm_evaluations: r.norm_evaluations,
                tune_seconds: r.tune_seconds,
                search_seconds: r.search_seconds,
            })
            .collect(),
        converged: result.converged,
        checked_points: check.len(),
        unevaluated_points: unevaluated,
        search_unevaluated_points: oracle_failed,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((stage, tuned, oracle_evals))
}

fn print_human(report: &Report, k: usize, oracle_evals: &[usize]) {
    for (st, evals) in report.stages.iter().zip(oracle_evals) {
        let name = if report.stages.len() > 1 || st.name != "robust" {
            format!(" stage {}:", st.name)
        } else {
            String::new()
        };
        println!(
            "{}:{name} robust tuning over {k} uncertain parameters, {} active scenarios after {} rounds ({})",
            report.model,
            st.active_scenarios,
            st.rounds.len(),
            if st.converged {
                "converged"
            } else {
                "round limit reached"
            }
        );
        println!(
            "{} iterations (best run), {} norm evaluations, {evals} closed-loop evaluations in the worst-case search, {:.1} s",
            st.iterations, st.norm_evaluations, st.seconds
        );
        if st.unevaluated_points + st.search_unevaluated_points > 0 {
            println!(
                "closed loop not evaluable at {} checked and {} searched points (counted as unstable)",
                st.unevaluated_points, st.search_unevaluated_points
            );
        }
        println!(
            "checked on {} parameter points: {}",
            st.checked_points,
            if !st.stable {
                "NOT stable everywhere"
            } else if st.feasible {
                "stable, every constraint met"
            } else {
                "stable, some constraint violated"
            }
        );
        println!("  requirement      nominal    worst case");
        for (r, name) in report.requirements.iter().enumerate() {
            let f = |x: Option<f64>| x.map_or("inf".to_string(), |v| sig(v, 4));
            println!(
                "  {:<14} {:>9} {:>13}",
                name,
                f(st.gamma_nominal[r]),
                f(st.gamma[r])
            );
        }
        for p in &st.parameters {
            match (&p.value, &p.num, &p.den) {
                (Some(v), _, _) => println!("  {} = {}", p.name, sig(*v, 6)),
                (_, Some(n), Some(d)) => println!("  {} = {}", p.name, tf_text(n, d)),
                _ => {}
            }
        }
    }
    if report.stages.len() > 1 {
        // The procedure at a glance: worst-case γ and tuned scalars per stage.
        let scalars: Vec<&str> = report.stages[0]
            .parameters
            .iter()
            .filter(|p| p.value.is_some())
            .map(|p| p.name.as_str())
            .collect();
        let mut head = format!("  {:<8}", "stage");
        for name in report
            .requirements
            .iter()
            .map(String::as_str)
            .chain(scalars.iter().copied())
        {
            head.push_str(&format!(" {name:>10}"));
        }
        println!("{head} {:>9}", "feasible");
        for st in &report.stages {
            let mut row = format!("  {:<8}", st.name);
            for g in &st.gamma {
                row.push_str(&format!(
                    " {:>10}",
                    g.map_or("inf".to_string(), |v| sig(v, 4))
                ));
            }
            for name in &scalars {
                let v = st
                    .parameters
                    .iter()
                    .find(|p| &p.name == name)
                    .and_then(|p| p.value);
                row.push_str(&format!(
                    " {:>10}",
                    v.map_or("-".to_string(), |v| sig(v, 4))
                ));
            }
            println!("{row} {:>9}", if st.feasible { "yes" } else { "no" });
        }
        println!(
            "{} stages, {:.1} s in all",
            report.stages.len(),
            report.seconds
        );
    }
    if let Some(out) = &report.out {
        println!("wrote {out}");
    }
}
