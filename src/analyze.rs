//! `skychain analyze FILE`: closed-loop stability and the weighted requirement gains γ of a
//! model's current controller, at the nominal point and over seeded random samples of the
//! uncertain parameters, with singular-value plots.
//!
//! JSON (`--json`), stable keys: `model`, `requirements` (names, in declaration order),
//! `gamma_nominal` [γ per requirement], `gamma_sampled_max` [max over the samples, the
//! nominal included], `stable_nominal`, `stable_fraction` (of the samples), `samples`,
//! `seed`, `states` (of the closed loop), `hidden_modes` (removed uncontrollable or
//! unobservable poles at s = 0), `worst_sample` [index of the sample that gives each max;
//! −1 for the nominal], `seconds`, `plots` (files written).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use rayon::prelude::*;
use serde::Serialize;
use skychain_runtime::StateSpace;
use skychain_runtime::analysis::{remove_hidden_zero_modes, sminreal};
use skychain_runtime::freqresp::{logspace, sigma};
use skychain_runtime::norms::{HinfOptions, NormStatus, hinf_norm_with};
use skychain_runtime::plant::GeneralizedPlant;
use skychain_runtime::uncertain::UncertainSystem;

use crate::model;
use crate::numfmt::sig;
use crate::plot;
use crate::progress::Progress;
use crate::sampling::sample_deltas;

#[derive(Args)]
pub struct AnalyzeArgs {
    /// The `.chain` model.
    file: PathBuf,
    /// Number of random samples of the uncertain parameters (uniform in the box).
    #[arg(long, default_value_t = 0)]
    samples: usize,
    /// Seed of the samples (same seed, same samples, on any number of threads).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write singular-value plots (SVG and PNG) into this directory.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Report {
    model: String,
    requirements: Vec<String>,
    gamma_nominal: Vec<f64>,
    gamma_sampled_max: Vec<f64>,
    stable_nominal: bool,
    stable_fraction: f64,
    samples: usize,
    seed: u64,
    states: usize,
    hidden_modes: usize,
    worst_sample: Vec<i64>,
    seconds: f64,
    plots: Vec<String>,
}

/// The closed loop at one parameter point.
pub struct Point {
    pub stable: bool,
    pub gammas: Vec<f64>,
    pub states: usize,
    pub hidden: usize,
    /// The requirement transfers (for plots), when asked for.
    pub transfers: Vec<StateSpace>,
}

/// Relative accuracy of γ at the nominal point and at the samples (a sample's γ is a
/// statistic: six digits are plenty and cost half the level-set iterations).
const NOMINAL_TOL: f64 = 1e-10;
const SAMPLE_TOL: f64 = 1e-6;

/// Singular values of `A` below this fraction of `σ_max(A)` are exact zeros (integrators
/// cancelled by zeros, a free yaw): rounding gives ~1e-17 here, non-normality ≥ 1e-14.
const HIDDEN_TOL: f64 = 1e-15;

/// Stability and γ of each requirement at normalised point `delta`. Each requirement's
/// transfer is reduced to its structurally minimal part (exact) and cleared of its hidden
/// poles at s = 0 before its norm; the loop is stable
/// when no pole lies right of `−1e-9 · max|λ|` (exact zero poles hidden from every
/// requirement are the only ones tolerated on the axis) and every γ is finite.
pub fn evaluate(
    plant: &GeneralizedPlant,
    closed: &UncertainSystem,
    delta: &[f64],
    keep: bool,
    tol: f64,
) -> Result<Point, String> {
    let sys = closed.at_delta(delta).map_err(|e| e.to_string())?;
    let poles = skychain_runtime::analysis::poles(&sys).map_err(|e| e.to_string())?;
    let scale = poles.iter().map(|p| p.norm()).fold(1.0, f64::max);
    let mut stable = poles.iter().all(|p| p.re <= 1e-9 * scale);
    let mut gammas = Vec::with_capacity(plant.requirements.len());
    let mut transfers = Vec::new();
    let mut hidden = 0;
    for r in &plant.requirements {
        let t = sys
            .select(&r.inputs, &r.outputs)
            .map_err(|e| e.to_string())?;
        let t = sminreal(&t).map_err(|e| e.to_string())?;
        let (t, h) = remove_hidden_zero_modes(&t, HIDDEN_TOL).map_err(|e| e.to_string())?;
        hidden = hidden.max(h);
        let g = if stable {
            let n = hinf_norm_with(
                &t,
                &HinfOptions {
                    tol,
                    ..HinfOptions::default()
                },
            )
            .map_err(|e| format!("requirement `{}`: {e}", r.name))?;
            match n.status {
                NormStatus::Finite => n.value,
                _ => f64::INFINITY,
            }
        } else {
            f64::INFINITY
        };
        stable &= g.is_finite();
        gammas.push(g);
        if keep {
            transfers.push(t);
        }
    }
    Ok(Point {
        stable,
        gammas,
        states: sys.nstates(),
        hidden,
        transfers,
    })
}

/// Builds a model's generalized plant (compiled or lowered: [`model::plant`]), rendering
/// its diagnostics.
pub fn load_plant(path: &Path) -> Result<GeneralizedPlant, String> {
    let out = model::check(path)?;
    model::plant(&out, path)
}

pub fn run(args: &AnalyzeArgs) -> Result<ExitCode, String> {
    let start = Instant::now();
    let plant = load_plant(&args.file)?;
    if plant.requirements.is_empty() {
        return Err(format!(
            "{}: the model has no requirement",
            args.file.display()
        ));
    }
    let closed = plant.closed_loop().map_err(|e| e.to_string())?;
    let k = closed.parameters().len();
    let want_plots = args.plot.is_some();
    let nominal = evaluate(&plant, &closed, &vec![0.0; k], want_plots, NOMINAL_TOL)?;
    let deltas = sample_deltas(k, args.samples, args.seed);
    let progress = Progress::new(args.samples as u64, "samples", args.json);
    let points: Vec<Result<Point, String>> = deltas
        .par_iter()
        .map(|d| {
            let p = evaluate(&plant, &closed, d, want_plots, SAMPLE_TOL);
            progress.inc();
            p
        })
        .collect();
    progress.finish();
    let points: Vec<Point> = points.into_iter().collect::<Result<_, _>>()?;

    let nreq = plant.requirements.len();
    let mut max = nominal.gammas.clone();
    let mut worst = vec![-1i64; nreq];
    for (i, p) in points.iter().enumerate() {
        for r in 0..nreq {
            if p.gammas[r] > max[r] {
                max[r] = p.gammas[r];
                worst[r] = i as i64;
            }
        }
    }
    let stable_count = points.iter().filter(|p| p.stable).count();
    let stable_fraction = if points.is_empty() {
        f64::from(u8::from(nominal.stable))
    } else {
        stable_count as f64 / points.len() as f64
    };

    let mut plots = Vec::new();
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let omegas = logspace(-3.0, 3.0, 400);
        for (r, req) in plant.requirements.iter().enumerate() {
            let curves: Vec<Vec<f64>> = std::iter::once(&nominal)
                .chain(points.iter())
                .filter(|p| p.stable)
                .collect::<Vec<_>>()
                .par_iter()
                .map(|p| {
                    sigma(&p.transfers[r], &omegas)
                        .map(|s| {
                            s.iter()
                                .map(|v| v.first().copied().unwrap_or(0.0))
                                .collect()
                        })
                        .unwrap_or_default()
                })
                .collect();
            let title = format!(
                "{}: σ_max of the weighted transfer ({} samples)",
                req.name,
                points.len()
            );
            for file in plot::sigma_plot(dir, &req.name, &title, &omegas, &curves)? {
                plots.push(file.display().to_string());
            }
        }
    }

    let report = Report {
        model: args.file.display().to_string(),
        requirements: plant.requirements.iter().map(|r| r.name.clone()).collect(),
        gamma_nominal: nominal.gammas.clone(),
        gamma_sampled_max: max.clone(),
        stable_nominal: nominal.stable,
        stable_fraction,
        samples: points.len(),
        seed: args.seed,
        states: nominal.states,
        hidden_modes: nominal.hidden,
        worst_sample: worst,
        seconds: start.elapsed().as_secs_f64(),
        plots,
    };
    if args.json {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(&report.gamma_nominal) && finite(&report.gamma_sampled_max)) {
            // JSON has no infinity: an unstable loop is reported by its flags, γ = null.
            let mut value = serde_json::to_value(&report).map_err(|e| e.to_string())?;
            for key in ["gamma_nominal", "gamma_sampled_max"] {
                if let Some(arr) = value.get_mut(key).and_then(|v| v.as_array_mut()) {
                    for x in arr.iter_mut() {
                        if x.is_null() || x.as_f64().is_some_and(|f| !f.is_finite()) {
                            *x = serde_json::Value::Null;
                        }
                    }
                }
            }
            println!("{value}");
        } else {
            println!(
                "{}",
                serde_json::to_string(&report).map_err(|e| e.to_string())?
            );
        }
    } else {
        println!(
            "{}: closed loop with {} states (up to {} hidden poles at s = 0 removed per requirement), {} uncertain parameters",
            report.model, report.states, report.hidden_modes, k
        );
        let tun: Vec<String> = plant
            .tunables
            .iter()
            .map(|t| format!("{} ×{}", t.name, t.repeats))
            .collect();
        if !tun.is_empty() {
            println!("tunable blocks (current values): {}", tun.join(", "));
        }
        println!(
            "stable at nominal: {}; stable over {} samples: {:.1} %",
            if report.stable_nominal { "yes" } else { "NO" },
            report.samples,
            100.0 * report.stable_fraction
        );
        println!("  requirement      nominal   sampled max");
        for (r, name) in report.requirements.iter().enumerate() {
            println!(
                "  {:<14} {:>9} {:>13}",
                name,
                sig(report.gamma_nominal[r], 4),
                sig(report.gamma_sampled_max[r], 4)
            );
        }
        for p in &report.plots {
            println!("wrote {p}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
