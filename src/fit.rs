//! `skychain fit FILE --psd DATA.csv --input NAME --output NAME --param NAME...`: calibrates
//! uncertain parameters of a model (typically damping coefficients) against a measured power
//! spectral density, the paper's "platform's motion frequency content: model VS flight data".
//!
//! This module owns the command: reading the CSV, building the model density, calling
//! [`skychain_runtime::fit::fit_psd`], and reporting (text, JSON, overrides file, figure).
//!
//! PSD convention (the one of `runtime/src/fit.rs`): every density is ONE-SIDED, per Hz,
//! in the output's SI unit squared per Hz (rad²/Hz for an angle). The input group `--input`
//! is unit-intensity white noise on each of its channels, so the model density of the
//! width-1 output `--output` is `Φ_model(f) = 2 Σ_j |G_j(j 2π f)|²` (`G_j` the nominal
//! closed loop — the model's current tunables — from input channel `j` to the output, the
//! fitted parameters set to the trial values and all other uncertain parameters at their
//! nominal). What is compared with the data is `Φ_model + Φ_floor`, the floor being the
//! measurement noise.
//!
//! `DATA.csv`: a header line, then rows `freq_hz,psd[,floor]` (frequency in Hz, strictly
//! increasing and positive; measured density, positive; optional measurement-noise floor at
//! that bin, ≥ 0, default 0). Empty lines and lines starting with `#` are skipped. The data
//! is taken as the density itself: a Welch estimate should be corrected beforehand where its
//! resolution or log bias matters (see `WelchExpectation`, `welch_log_bias`).
//!
//! Each `--param` is fitted within its declared range, starting from its nominal; the fit is
//! done on `ln θ`, so the range must be positive. Weights: [`resonance_weights`] with weight 1
//! within ±30 % of the frequency of each lightly damped pole (ζ < 0.3) of the nominal model
//! that falls inside the data's band, and 0.1 elsewhere — the parameters fitted here govern
//! the resonance amplitudes, and the background bins still pin the static level. When the
//! nominal model has no such pole in the band, the weights are uniform (no resonance to
//! single out).
//!
//! Output: a text summary, or with `--json` one object with the keys `model`, `input`,
//! `output`, `parameters` [{`name`, `nominal`, `fitted`, `lower`, `upper`}] (SI units),
//! `cost` (the weighted log-spectral cost J), `rms_log_error`, `iterations`, `converged`,
//! `bins`, `plots` (files written). `--out FILE` writes one `NAME=VALUE` line per fitted
//! parameter (SI units), the format `skychain modes --set NAME=VALUE` accepts. `--plot DIR`
//! writes `psd.svg` and `psd.png`: the measured density, the model at nominal and the fitted
//! model (both with the floor), log-log.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use skychain_runtime::StateSpace;
use skychain_runtime::analysis::{poles, sminreal};
use skychain_runtime::fit::{FitOptions, PsdFit, fit_psd, resonance_weights};
use skychain_runtime::freqresp::FrequencyEvaluator;
use skychain_runtime::uncertain::UncertainSystem;

use crate::analyze::load_plant;
use crate::numfmt::sig;
use crate::plot;

#[derive(Args)]
pub struct FitArgs {
    /// The `.chain` model.
    file: PathBuf,
    /// Measured one-sided PSD per Hz: CSV with a header, rows `freq_hz,psd[,floor]`.
    #[arg(long, value_name = "DATA.csv")]
    psd: PathBuf,
    /// The exogenous input group driving the output (unit-intensity white noise), e.g. `d`.
    #[arg(long, value_name = "NAME")]
    input: String,
    /// The measured regulated output or signal (width 1).
    #[arg(long, value_name = "NAME")]
    output: String,
    /// An uncertain parameter to fit within its range (repeatable).
    #[arg(long = "param", value_name = "NAME", required = true)]
    params: Vec<String>,
    /// Write the fitted values as `NAME=VALUE` lines (SI units; `modes --set` format).
    #[arg(long, value_name = "OVERRIDES")]
    out: Option<PathBuf>,
    /// Write `psd.svg` and `psd.png` (measured, nominal and fitted model) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct ParamReport {
    name: String,
    nominal: f64,
    fitted: f64,
    lower: f64,
    upper: f64,
}

#[derive(Serialize)]
struct Report {
    model: String,
    input: String,
    output: String,
    parameters: Vec<ParamReport>,
    cost: f64,
    rms_log_error: f64,
    iterations: usize,
    converged: bool,
    bins: usize,
    plots: Vec<String>,
}

/// The measured data of the CSV.
struct Data {
    freqs_hz: Vec<f64>,
    psd: Vec<f64>,
    floor: Vec<f64>,
}

/// Reads `freq_hz,psd[,floor]` rows after a header line (see the module documentation).
fn read_csv(path: &Path) -> Result<Data, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut data = Data {
        freqs_hz: Vec::new(),
        psd: Vec::new(),
        floor: Vec::new(),
    };
    let mut header_seen = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let at = || format!("{}:{}", path.display(), i + 1);
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header_seen {
            header_seen = true;
            // The header: the first line, unless it is all numbers (then it is a row).
            if fields.iter().any(|f| f.parse::<f64>().is_err()) {
                continue;
            }
        }
        if !(2..=3).contains(&fields.len()) {
            return Err(format!(
                "{}: expected `freq_hz,psd[,floor]`, found {} fields in `{line}`",
                at(),
                fields.len()
            ));
        }
        let mut values = [0.0; 3];
        for (k, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                let col = ["freq_hz", "psd", "floor"][k];
                format!("{}: {col} `{f}` is not a number", at())
            })?;
            if !v.is_finite() {
                return Err(format!("{}: `{f}` is not finite", at()));
            }
            values[k] = v;
        }
        let [f, p, fl] = values;
        if f <= 0.0 {
            return Err(format!("{}: frequency {f} Hz must be positive", at()));
        }
        if let Some(&prev) = data.freqs_hz.last()
            && f <= prev
        {
            return Err(format!(
                "{}: frequencies must increase ({f} Hz after {prev} Hz)",
                at()
            ));
        }
        if p <= 0.0 {
            return Err(format!(
                "{}: psd {p} must be positive (the fit is on its logarithm)",
                at()
            ));
        }
        if fl < 0.0 {
            return Err(format!("{}: floor {fl} must be ≥ 0", at()));
        }
        data.freqs_hz.push(f);
        data.psd.push(p);
        data.floor.push(fl);
    }
    if data.freqs_hz.len() < 2 {
        return Err(format!(
            "{}: need at least 2 rows `freq_hz,psd[,floor]` after the header, found {}",
            path.display(),
            data.freqs_hz.len()
        ));
    }
    Ok(data)
}

/// The one-sided model density `2 Σ_j |G_j(j 2π f)|²` at `freqs_hz` of the closed loop at
/// physical parameter values `values` (all parameters), from `inputs` to `output`.
fn model_density(
    closed: &UncertainSystem,
    values: &[f64],
    inputs: &[usize],
    output: usize,
    freqs_hz: &[f64],
) -> Result<Vec<f64>, String> {
    let sub = selected(closed, values, inputs, output)?;
    let eval = FrequencyEvaluator::new(&sub).map_err(|e| e.to_string())?;
    freqs_hz
        .iter()
        .map(|&f| {
            let g = eval
                .eval(std::f64::consts::TAU * f)
                .map_err(|e| format!("frequency response at {f} Hz: {e}"))?;
            Ok(2.0 * (0..g.ncols()).map(|j| g[(0, j)].norm_sqr()).sum::<f64>())
        })
        .collect()
}

/// The transfer from `inputs` to `output` at physical values `values`, structurally reduced.
fn selected(
    closed: &UncertainSystem,
    values: &[f64],
    inputs: &[usize],
    output: usize,
) -> Result<StateSpace, String> {
    let sys = closed.at_physical(values).map_err(|e| e.to_string())?;
    let sub = sys.select(inputs, &[output]).map_err(|e| e.to_string())?;
    sminreal(&sub).map_err(|e| e.to_string())
}

/// Frequencies (Hz) of the lightly damped poles (ζ < 0.3) of `sys` inside `[lo, hi]` Hz.
fn resonances_hz(sys: &StateSpace, lo: f64, hi: f64) -> Result<Vec<f64>, String> {
    let mut out: Vec<f64> = Vec::new();
    for p in poles(sys).map_err(|e| e.to_string())? {
        let w = p.norm();
        if p.im > 0.0 && w > 0.0 && -p.re / w < 0.3 {
            let f = w / std::f64::consts::TAU;
            if (lo..=hi).contains(&f) && !out.iter().any(|&c| (f / c - 1.0).abs() < 1e-6) {
                out.push(f);
            }
        }
    }
    Ok(out)
}

pub fn run(args: &FitArgs) -> Result<ExitCode, String> {
    let file = args.file.display().to_string();
    let plant = load_plant(&args.file)?;
    let input = plant.exogenous_group(&args.input).ok_or_else(|| {
        let names: Vec<&str> = plant.exogenous.iter().map(|g| g.name.as_str()).collect();
        format!(
            "{file}: --input {}: no exogenous input `{}` (the model has: {})",
            args.input,
            args.input,
            names.join(", ")
        )
    })?;
    let output = plant.regulated_group(&args.output).ok_or_else(|| {
        let names: Vec<&str> = plant.regulated.iter().map(|g| g.name.as_str()).collect();
        format!(
            "{file}: --output {}: no output or signal `{}` (the model has: {})",
            args.output,
            args.output,
            names.join(", ")
        )
    })?;
    if output.len != 1 {
        return Err(format!(
            "{file}: --output {}: `{}` has {} channels; fit needs a signal of width 1",
            args.output, args.output, output.len
        ));
    }
    let closed = plant.closed_loop().map_err(|e| e.to_string())?;
    let params = closed.parameters();
    let mut fitted_index = Vec::with_capacity(args.params.len());
    for name in &args.params {
        let i = params.iter().position(|p| &p.name == name).ok_or_else(|| {
            let names: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
            format!(
                "{file}: --param {name}: no uncertain parameter `{name}` (the model has: {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            )
        })?;
        if fitted_index.contains(&i) {
            return Err(format!("--param {name}: given twice"));
        }
        let p = &params[i];
        if p.lower <= 0.0 {
            return Err(format!(
                "{file}: --param {name}: its range [{}, {}] {} must be positive (the fit works on ln θ)",
                p.lower, p.upper, p.unit
            ));
        }
        fitted_index.push(i);
    }
    let data = read_csv(&args.psd)?;
    let inputs: Vec<usize> = (input.start..input.start + input.len).collect();
    let out_ch = output.start;
    let nominal_values: Vec<f64> = params.iter().map(|p| p.nominal).collect();
    let values_at = |theta: &[f64]| {
        let mut v = nominal_values.clone();
        for (&i, &t) in fitted_index.iter().zip(theta) {
            v[i] = t;
        }
        v
    };

    // Weights around the nominal model's resonances in the data's band.
    let (f_lo, f_hi) = (data.freqs_hz[0], data.freqs_hz[data.freqs_hz.len() - 1]);
    let nominal_sys = selected(&closed, &nominal_values, &inputs, out_ch)?;
    let centers = resonances_hz(&nominal_sys, f_lo, f_hi)?;
    let weights = if centers.is_empty() {
        Vec::new()
    } else {
        resonance_weights(&data.freqs_hz, &centers, 0.3, 0.1)
    };

    let theta0: Vec<f64> = fitted_index.iter().map(|&i| params[i].nominal).collect();
    let bounds: Vec<(f64, f64)> = fitted_index
        .iter()
        .map(|&i| (params[i].lower, params[i].upper))
        .collect();
    let model = |theta: &[f64]| {
        model_density(&closed, &values_at(theta), &inputs, out_ch, &data.freqs_hz)
            .map_err(skychain_runtime::LtiError::InvalidArgument)
    };
    let res = fit_psd(
        model,
        &PsdFit {
            measured: &data.psd,
            floor: &data.floor,
            weights: &weights,
        },
        &theta0,
        &bounds,
        &FitOptions::default(),
    )
    .map_err(|e| format!("{file}: fit: {e}"))?;

    let parameters: Vec<ParamReport> = fitted_index
        .iter()
        .zip(&res.theta)
        .map(|(&i, &t)| ParamReport {
            name: params[i].name.clone(),
            nominal: params[i].nominal,
            fitted: t,
            lower: params[i].lower,
            upper: params[i].upper,
        })
        .collect();

    if let Some(path) = &args.out {
        let mut text = String::new();
        for p in &parameters {
            let _ = writeln!(text, "{}={}", p.name, p.fitted);
        }
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }

    let mut plots = Vec::new();
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let with_floor = |phi: Vec<f64>| -> Vec<f64> {
            phi.iter().zip(&data.floor).map(|(a, b)| a + b).collect()
        };
        let nominal_phi = with_floor(model_density(
            &closed,
            &nominal_values,
            &inputs,
            out_ch,
            &data.freqs_hz,
        )?);
        let fitted_phi = with_floor(model_density(
            &closed,
            &values_at(&res.theta),
            &inputs,
            out_ch,
            &data.freqs_hz,
        )?);
        let title = format!("{}: frequency content, model VS data", args.output);
        let series = [
            ("measured".to_string(), data.psd.clone()),
            ("model at nominal".to_string(), nominal_phi),
            ("fitted model".to_string(), fitted_phi),
        ];
        for f in plot::psd_plot(
            dir,
            "psd",
            &title,
            &format!("one-sided PSD of {} (SI unit²/Hz)", args.output),
            &data.freqs_hz,
            &series,
        )? {
            plots.push(f.display().to_string());
        }
    }

    let report = Report {
        model: file,
        input: args.input.clone(),
        output: args.output.clone(),
        parameters,
        cost: res.cost,
        rms_log_error: res.rms_log_error,
        iterations: res.iterations,
        converged: res.converged,
        bins: data.freqs_hz.len(),
        plots,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| e.to_string())?
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}: PSD of `{}` driven by `{}` fitted on {} bins ({}..{} Hz), {}",
        report.model,
        report.output,
        report.input,
        report.bins,
        sig(f_lo, 4),
        sig(f_hi, 4),
        if centers.is_empty() {
            "uniform weights".to_string()
        } else {
            let c: Vec<String> = centers.iter().map(|c| sig(*c, 4)).collect();
            format!("weighted around {} Hz", c.join(", "))
        }
    );
    println!("  parameter        nominal       fitted  range");
    for (p, &i) in report.parameters.iter().zip(&fitted_index) {
        let unit = &params[i].unit;
        let at_bound = (p.fitted - p.lower).abs() <= 1e-9 * p.lower.abs()
            || (p.fitted - p.upper).abs() <= 1e-9 * p.upper.abs();
        println!(
            "  {:<14} {:>9} {:>12}  [{}, {}]{}{}",
            p.name,
            sig(p.nominal, 4),
            sig(p.fitted, 5),
            sig(p.lower, 4),
            sig(p.upper, 4),
            if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            },
            if at_bound { "  (at a bound)" } else { "" }
        );
    }
    println!(
        "cost J = {}, rms log error {}, {} iterations{}",
        sig(report.cost, 4),
        sig(report.rms_log_error, 3),
        report.iterations,
        if report.converged {
            ""
        } else {
            " (iteration limit reached)"
        }
    );
    if let Some(path) = &args.out {
        println!("wrote {}", path.display());
    }
    for p in &report.plots {
        println!("wrote {p}");
    }
    Ok(ExitCode::SUCCESS)
}
