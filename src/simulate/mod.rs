//! `skychain simulate FILE --duration SECONDS`: a seeded time simulation of a model's
//! nominal closed loop under its stochastic inputs, with the pointing-error budget (APE
//! and RPE per line-of-sight axis, in arcsec) beside its frequency-domain prediction, a
//! streamed CSV of the run and time plots of the LOS errors and gondola angles.
//!
//! This module owns the command: the simulated subsystem, the streaming sink (metrics,
//! CSV, plot samples) and the report; [`inputs`] parses the noise inputs and their rates,
//! the steps and the recorded inputs.
//!
//! **Model.** The closed loop at the nominal point (δ = 0), restricted to the noise
//! inputs and to the LOS-error and gondola-angle outputs, cleared of its exact s = 0 poles
//! hidden from those outputs (the integrators of the estimator; kept, they make the
//! sampled state drift), discretised exactly by zero-order hold at `--rate` Hz.
//!
//! **Noise.** Every noise input is a unit-intensity white noise (two-sided, per rad/s:
//! the model's weights W_d, W_n shape it), simulated as a seeded held sequence of rate
//! `f` and variance `f` (`σ² = W f`, runtime::sim::sources). `--noise GROUP=R1,R2,…` sets
//! the noise groups and their rates (one rate for the whole group, or one per channel;
//! `GROUP` alone: the simulation rate); repeatable. Default: the group `d` (wind) at the
//! simulation rate and the group `n` (sensor noises) with the FIREBall rates when it has
//! six channels — three gyrometers at 200 Hz, three optical channels at 30 Hz — and at the
//! simulation rate otherwise; `--no-noise` removes them all. `--step GROUP=A[,…][@T]` adds a
//! deterministic step on an exogenous group (references, a torque…), not part of the
//! prediction. Other exogenous inputs are zero. The run starts
//! from the zero state (no warm-up).
//!
//! **Recorded inputs.** `--input GROUP=PATH.csv` (repeatable) adds a recorded
//! deterministic input on an exogenous group, the recorded counterpart of `--step` (not
//! part of the prediction either; several inputs on one group add up). The CSV: a header
//! row (any names; `t_s,…` by convention), then one row per sample: the time in s, then
//! one value per channel of the group, in SI units and radians. Times are finite and
//! strictly increasing; blank lines and lines starting with `#` are skipped. The
//! simulation is a zero-order hold at `--rate`: at each step `t_k = k T` the input is read
//! from the record and held over `[t_k, t_k + T)`. `--input-hold linear` (default) reads
//! the record by linear interpolation between its samples (MATLAB's `interp1`, the
//! reading of `lsim`'s `'foh'`), `--input-hold zoh` takes the last sample at or before
//! `t_k` (`lsim`'s `'zoh'`). Both give the sample values exactly at the sample times, so a
//! record on the simulation grid (`t = k/rate`) gives the same run either way, that of
//! `lsim(sys, u, t, x0, 'zoh')`: within a step the input is held, not ramped (an error of
//! order `T` in the input's slope, choose `--rate` accordingly). A sample counts as
//! reached at `t_k ≥ t − 1e-12 max(|t|, 1)` (the tolerance of `--step`). Before the first
//! sample the first value is held, after the last sample the last value
//! (runtime::sim::Recorded); `recorded_in` gives the record's span, so that a run longer
//! than the record shows.
//!
//! **Metrics** (runtime::pointing): APE and RPE (non-overlapping windows of `--window` s)
//! of each axis of the error group (`--error`, default `e`, in rad), reported in arcsec as
//! RMS (1σ) and 99.73 % percentile of `|·|`; the prediction is `σ² = (1/2π) ∫ F Φ_e dω` for
//! white inputs of unit intensity (the held noises' sinc² roll-off above their rate is
//! not in it).
//!
//! **Stepping** (runtime::sim::simulator): the discrete system is stepped in its real
//! block-diagonal modal form when its eigenvector matrix is well conditioned (κ₂ ≤ 1e6),
//! else in the dense form (`--stepping dense` forces it); both are exact representations
//! of the same recursion and agree to rounding (FIREBall: 5e-11 relative on the RPE).
//!
//! **Streaming.** Only the current state is kept. The CSV (`--out`) is written as the run
//! goes, one row every `--decimate` steps (default 1: every step): `t_s`, then the error
//! axes (`e1_arcsec`, …) and the angles (`theta_p1_rad`, …). The plots use at most
//! 4000 evenly decimated samples per curve. With `--plot`, each gondola angle also feeds a
//! streaming Welch estimator (Hann, segments of the largest power of two ≤ a quarter of
//! the run, at most 2¹⁶ samples, half overlap): `gondola_psdK.svg/png` shows the simulated
//! one-sided PSD (rad²/Hz) beside the model's `2 Σ_j |G_kj(j2πf)|²` for the white inputs
//! (the held noises' roll-off above their rate is not in the model curve). The percentiles of the metrics keep one `f64`
//! per sample and axis (12 MB per axis-hour at 200 Hz).
//!
//! JSON (`--json`), stable keys: `model`, `duration` (s), `rate_hz`, `seed`, `steps`,
//! `states` (simulated), `hidden_modes`, `window_s`, `axes` (error group's name and size),
//! `ape_arcsec` [RMS per axis], `rpe_arcsec` [RMS per axis], `ape_p997_arcsec`,
//! `rpe_p997_arcsec`, `ape_predicted_arcsec`, `rpe_predicted_arcsec` [σ per axis; `null`
//! when the prediction fails or there is no noise], `noise` [{group, rates_hz}], `steps_in`
//! [{group, amplitude, t0}] (the `--step` inputs), `recorded_in` [{group, path, samples,
//! t_first, t_last}] (the `--input` records: sample count, first and last time in s),
//! `input_hold` (`"linear"` or `"zoh"`), `stepping` (`"modal"` or `"dense"`: the form
//! used), `modal_condition` (κ₂ of the modal eigenvector matrix, `null` when not computed),
//! `out` (CSV path or `null`),
//! `seconds` (wall time), `simulation_seconds` (the time loop alone), `plots` (files).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, ValueEnum};
use serde::Serialize;
use skychain_runtime::analysis::remove_hidden_zero_modes;
use skychain_runtime::freqresp::FrequencyEvaluator;
use skychain_runtime::pointing::{PointingMetrics, ape_weight, rpe_weight, variance_from_system};
use skychain_runtime::psd::{Welch, WelchOptions};
use skychain_runtime::sim::{
    Interpolation, NoiseChannel, Recorded, Simulator, Step, Stepping, WhiteNoise, zoh,
};

use crate::analyze::load_plant;
use crate::numfmt::sig;
use crate::plot;

mod inputs;

use inputs::{input_spec, noise_spec, step_spec};

#[derive(Args)]
pub struct SimulateArgs {
    /// The `.chain` model.
    file: PathBuf,
    /// Simulated duration (s).
    #[arg(long)]
    duration: f64,
    /// Simulation rate (Hz): the zero-order-hold period is its inverse.
    #[arg(long, default_value_t = 200.0)]
    rate: f64,
    /// Seed of the noises (same seed, same run).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Noise group and rates, `GROUP` or `GROUP=R1,R2,…` (Hz); repeatable (see the docs).
    #[arg(long = "noise")]
    noise: Vec<String>,
    /// No stochastic input: only the deterministic ones (`--step`, `--input`).
    #[arg(long)]
    no_noise: bool,
    /// A step on an exogenous group, `GROUP=A@T` or `GROUP=A1,A2,…@T` (SI units, radians;
    /// one amplitude for every channel or one per channel; `@T` the step time in s, default
    /// 0); repeatable. Steps are not in the frequency-domain prediction (noises only).
    #[arg(long = "step", value_name = "GROUP=A[,…][@T]")]
    step: Vec<String>,
    /// A recorded input on an exogenous group, `GROUP=PATH.csv`: a header row, then rows
    /// `t_s,v1,v2,…` (time in s, one value per channel, SI units, radians); repeatable.
    /// Not in the frequency-domain prediction.
    #[arg(long = "input", value_name = "GROUP=PATH.csv")]
    input: Vec<String>,
    /// How `--input` records are read between their samples: `linear` interpolation or
    /// `zoh` (the last sample at or before t). First value before the first sample, last
    /// value after the last.
    #[arg(long, value_enum, default_value_t = InputHold::Linear)]
    input_hold: InputHold,
    /// How the state is stepped: `auto` (the modal form when well conditioned, else
    /// dense) or `dense` (always the dense discrete A); the two agree to rounding.
    #[arg(long, value_enum, default_value_t = SteppingArg::Auto)]
    stepping: SteppingArg,
    /// The LOS-error output group (rad).
    #[arg(long, default_value = "e")]
    error: String,
    /// The gondola-angle output group (rad), plotted and written to the CSV [default:
    /// `theta_p` when the model has it, else none].
    #[arg(long)]
    angles: Option<String>,
    /// RPE window (s).
    #[arg(long, default_value_t = 100.0)]
    window: f64,
    /// Write the run to this CSV file as it goes.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write one CSV row every this many steps.
    #[arg(long, default_value_t = 1)]
    decimate: u64,
    /// Write time plots (SVG and PNG) into this directory.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// One JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// How a recorded input is read between its samples (`--input-hold`).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
enum InputHold {
    /// Linear interpolation between the two samples around t.
    Linear,
    /// The last sample at or before t (zero-order hold).
    Zoh,
}

/// `--stepping`.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SteppingArg {
    /// The modal form when well conditioned, else dense.
    Auto,
    /// Always the dense form.
    Dense,
}

#[derive(Serialize)]
struct RecordedReport {
    group: String,
    path: String,
    samples: usize,
    t_first: f64,
    t_last: f64,
}

#[derive(Serialize)]
struct NoiseReport {
    group: String,
    rates_hz: Vec<f64>,
}

#[derive(Serialize)]
struct StepReport {
    group: String,
    amplitude: Vec<f64>,
    t0: f64,
}

#[derive(Serialize)]
struct Report {
    model: String,
    duration: f64,
    rate_hz: f64,
    seed: u64,
    steps: u64,
    states: usize,
    hidden_modes: usize,
    window_s: f64,
    axes: usize,
    ape_arcsec: Vec<f64>,
    rpe_arcsec: Vec<f64>,
    ape_p997_arcsec: Vec<f64>,
    rpe_p997_arcsec: Vec<f64>,
    ape_predicted_arcsec: Option<Vec<f64>>,
    rpe_predicted_arcsec: Option<Vec<f64>>,
    noise: Vec<NoiseReport>,
    steps_in: Vec<StepReport>,
    recorded_in: Vec<RecordedReport>,
    input_hold: InputHold,
    stepping: &'static str,
    modal_condition: Option<f64>,
    out: Option<String>,
    seconds: f64,
    simulation_seconds: f64,
    plots: Vec<String>,
}

/// Radians to arcseconds.
const ARCSEC: f64 = 180.0 * 3600.0 / std::f64::consts::PI;

/// Exact s = 0 poles hidden from the outputs: the tolerance of `skychain analyze`.
const HIDDEN_TOL: f64 = 1e-15;

/// The gondola-angle group used when `--angles` is not given (if the model has it).
const DEFAULT_ANGLES: &str = "theta_p";

/// Samples per plotted curve, at most.
const PLOT_POINTS: u64 = 4000;

/// Welch segment length for a run of `steps` samples: the largest power of two not above a
/// quarter of the run (so that about seven half-overlapping segments are averaged), between
/// 2⁸ and 2¹⁶ samples.
fn psd_segment(steps: u64) -> usize {
    let quarter = (steps / 4).max(256);
    let pow = 63 - quarter.leading_zeros();
    1usize << pow.clamp(8, 16)
}

pub fn run(args: &SimulateArgs) -> Result<ExitCode, String> {
    let start = Instant::now();
    if !(args.duration.is_finite() && args.duration > 0.0) {
        return Err(format!(
            "--duration must be positive, got {}",
            args.duration
        ));
    }
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(format!("--rate must be positive, got {}", args.rate));
    }
    if !(args.window.is_finite() && args.window > 0.0) {
        return Err(format!("--window must be positive, got {}", args.window));
    }
    let decimate = args.decimate.max(1);
    let plant = load_plant(&args.file)?;
    let group = |name: &str| {
        plant.regulated_group(name).ok_or_else(|| {
            let names: Vec<&str> = plant.regulated.iter().map(|g| g.name.as_str()).collect();
            format!(
                "{}: no output group `{name}` (the model has: {})",
                args.file.display(),
                names.join(", ")
            )
        })
    };
    let err_group = group(&args.error)?;
    // The angle group: the one asked for, else `theta_p` when the model has it, else none.
    let (angles, ang_group) = match &args.angles {
        Some(name) => (name.clone(), Some(group(name)?)),
        None => (
            DEFAULT_ANGLES.to_string(),
            plant.regulated_group(DEFAULT_ANGLES),
        ),
    };
    let naxes = err_group.len;
    let nang = ang_group.map_or(0, |g| g.len);
    let ang_start = ang_group.map_or(0, |g| g.start);
    let noise = if args.no_noise {
        Vec::new()
    } else {
        noise_spec(&plant, &args.noise, args.rate)?
    };
    let step_inputs = args
        .step
        .iter()
        .map(|spec| step_spec(&plant, spec))
        .collect::<Result<Vec<_>, _>>()?;
    let recorded_inputs = args
        .input
        .iter()
        .map(|spec| input_spec(&plant, spec))
        .collect::<Result<Vec<_>, _>>()?;
    if noise.is_empty() && step_inputs.is_empty() && recorded_inputs.is_empty() {
        return Err("--no-noise without --step or --input: the run has no input".into());
    }

    let closed = plant.closed_loop().map_err(|e| e.to_string())?;
    let nominal = closed
        .at_delta(&vec![0.0; closed.parameters().len()])
        .map_err(|e| e.to_string())?;
    let mut inputs = Vec::new();
    let mut channels = Vec::new();
    for (name, rates) in &noise {
        let g = plant
            .exogenous_group(name)
            .expect("invariant: noise_spec checked the group");
        for (i, &r) in rates.iter().enumerate() {
            inputs.push(g.start + i);
            channels.push(NoiseChannel::from_intensity(1.0, r));
        }
    }
    // Noise channels first (the prediction's inputs), then the steps', then the records'.
    let nnoise = inputs.len();
    for st in &step_inputs {
        inputs.extend(st.start..st.start + st.amplitude.len());
    }
    for rec in &recorded_inputs {
        inputs.extend(rec.start..rec.start + rec.channels);
    }
    let outputs: Vec<usize> = (err_group.start..err_group.start + naxes)
        .chain(ang_start..ang_start + nang)
        .collect();
    let sub = nominal
        .select(&inputs, &outputs)
        .map_err(|e| e.to_string())?;
    let (sub, hidden) = remove_hidden_zero_modes(&sub, HIDDEN_TOL).map_err(|e| e.to_string())?;
    let ts = 1.0 / args.rate;
    let disc = zoh(&sub, ts).map_err(|e| e.to_string())?;

    // Frequency-domain prediction on the error outputs (unit-intensity white inputs).
    let noise_inputs: Vec<usize> = (0..nnoise).collect();
    let err_sys = sub
        .select(&noise_inputs, &(0..naxes).collect::<Vec<_>>())
        .map_err(|e| e.to_string())?;
    let ones = vec![1.0; nnoise];
    let scales = [1.0 / args.window, args.rate];
    let predict = |w: &(dyn Fn(f64) -> f64 + Sync)| {
        if nnoise == 0 {
            return None;
        }
        variance_from_system(&err_sys, &ones, w, &scales, 1e-6)
            .ok()
            .map(|v| v.iter().map(|s| s.max(0.0).sqrt() * ARCSEC).collect())
    };
    let window = args.window;
    let rpe_predicted: Option<Vec<f64>> = predict(&move |w| rpe_weight(w, window));
    let ape_predicted: Option<Vec<f64>> = predict(&ape_weight);

    // The run.
    let steps = (args.duration * args.rate).round().max(1.0) as u64;
    let stepping = match args.stepping {
        SteppingArg::Auto => Stepping::Auto,
        SteppingArg::Dense => Stepping::Dense,
    };
    let mut sim = Simulator::with_stepping(&disc, stepping).map_err(|e| e.to_string())?;
    let stepping_used = if sim.is_modal() { "modal" } else { "dense" };
    let modal_condition = sim.modal_condition().filter(|c| c.is_finite());
    if nnoise > 0 {
        sim = sim
            .with_source(
                &noise_inputs,
                WhiteNoise::new(args.seed, &channels).map_err(|e| e.to_string())?,
            )
            .map_err(|e| e.to_string())?;
    }
    let mut next = nnoise;
    for st in &step_inputs {
        let idx: Vec<usize> = (next..next + st.amplitude.len()).collect();
        next += idx.len();
        sim = sim
            .with_source(
                &idx,
                Step {
                    amplitude: st.amplitude.clone(),
                    t0: st.t0,
                },
            )
            .map_err(|e| e.to_string())?;
    }
    let mode = match args.input_hold {
        InputHold::Linear => Interpolation::Linear,
        InputHold::Zoh => Interpolation::Hold,
    };
    let mut recorded_in = Vec::with_capacity(recorded_inputs.len());
    for rec in recorded_inputs {
        let idx: Vec<usize> = (next..next + rec.channels).collect();
        next += idx.len();
        recorded_in.push(RecordedReport {
            group: rec.group,
            path: rec.path.display().to_string(),
            samples: rec.times.len(),
            t_first: rec.times[0],
            t_last: rec.times[rec.times.len() - 1],
        });
        let source = Recorded::new(rec.times, rec.values, mode)
            .map_err(|e| format!("--input {}: {e}", rec.path.display()))?;
        sim = sim.with_source(&idx, source).map_err(|e| e.to_string())?;
    }
    let mut metrics =
        PointingMetrics::new(naxes, ts, args.window, ARCSEC).map_err(|e| e.to_string())?;
    let mut csv = match &args.out {
        Some(path) => {
            let f = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
            let mut head = vec!["t_s".to_string()];
            head.extend((1..=naxes).map(|i| format!("{}{i}_arcsec", args.error)));
            head.extend((1..=nang).map(|i| format!("{angles}{i}_rad")));
            writeln!(w, "{}", head.join(",")).map_err(|e| format!("{}: {e}", path.display()))?;
            Some(w)
        }
        None => None,
    };
    let plot_every = steps.div_ceil(PLOT_POINTS).max(1);
    let mut plot_t = Vec::new();
    let mut plot_e: Vec<Vec<f64>> = vec![Vec::new(); naxes];
    let mut plot_a: Vec<Vec<f64>> = vec![Vec::new(); nang];
    let want_plot = args.plot.is_some();
    let mut welch: Vec<Welch> = if want_plot {
        let nperseg = psd_segment(steps);
        (0..nang)
            .map(|_| Welch::new(WelchOptions::new(args.rate, nperseg)))
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?
    } else {
        Vec::new()
    };
    let mut io_error: Option<std::io::Error> = None;
    let mut line = String::with_capacity(256);
    let sim_start = Instant::now();
    sim.run(steps, |k, t, y| {
        metrics.push(&y[..naxes]);
        if let Some(w) = csv.as_mut()
            && k % decimate == 0
            && io_error.is_none()
        {
            use std::fmt::Write as _;
            line.clear();
            let _ = write!(line, "{t}");
            for &v in &y[..naxes] {
                let _ = write!(line, ",{:e}", v * ARCSEC);
            }
            for &v in &y[naxes..] {
                let _ = write!(line, ",{v:e}");
            }
            line.push('\n');
            if let Err(e) = w.write_all(line.as_bytes()) {
                io_error = Some(e);
            }
        }
        for (w, &v) in welch.iter_mut().zip(&y[naxes..]) {
            w.push(v);
        }
        if want_plot && k % plot_every == 0 {
            plot_t.push(t);
            for (i, s) in plot_e.iter_mut().enumerate() {
                s.push(y[i] * ARCSEC);
            }
            for (i, s) in plot_a.iter_mut().enumerate() {
                s.push(y[naxes + i]);
            }
        }
    });
    let simulation_seconds = sim_start.elapsed().as_secs_f64();
    if let Some(mut w) = csv {
        let path = args.out.as_ref().expect("invariant: csv implies --out");
        if let Some(e) = io_error {
            return Err(format!("{}: {e}", path.display()));
        }
        w.flush().map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let axes = metrics.finish();

    let mut plots = Vec::new();
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let label = |g: &str, i: usize| format!("{g}[{i}]");
        let e_series: Vec<(String, Vec<f64>)> = plot_e
            .into_iter()
            .enumerate()
            .map(|(i, v)| (label(&args.error, i + 1), v))
            .collect();
        let a_series: Vec<(String, Vec<f64>)> = plot_a
            .into_iter()
            .enumerate()
            .map(|(i, v)| (label(&angles, i + 1), v))
            .collect();
        for (name, title, ydesc, series) in [
            (
                "los_error",
                format!("LOS error `{}` (seed {})", args.error, args.seed),
                "LOS error (arcsec)",
                &e_series,
            ),
            (
                "gondola_angles",
                format!("gondola angles `{angles}` (seed {})", args.seed),
                "angle (rad)",
                &a_series,
            ),
        ] {
            if series.is_empty() {
                continue; // no angle group
            }
            for file in plot::time_plot(dir, name, &title, ydesc, &plot_t, series)? {
                plots.push(file.display().to_string());
            }
        }
        // The gondola angles' PSD: the run's (Welch) beside the model's.
        let ang_sys = sub
            .select(&noise_inputs, &(naxes..naxes + nang).collect::<Vec<_>>())
            .map_err(|e| e.to_string())?;
        let eval = FrequencyEvaluator::new(&ang_sys).map_err(|e| e.to_string())?;
        for (i, w) in welch.iter().enumerate() {
            let Ok(psd) = w.finish() else {
                continue; // a run shorter than one segment: no estimate
            };
            // Skip the DC bin (the mean is removed from each segment); above that, bins
            // closer than 0.5 % in frequency to the last one kept are not drawn (a log axis).
            let mut kept = Vec::new();
            let mut last = 0.0;
            for (k, &f) in psd.freqs_hz.iter().enumerate().skip(1) {
                if f >= last * 1.005 {
                    kept.push(k);
                    last = f;
                }
            }
            let freqs: Vec<f64> = kept.iter().map(|&k| psd.freqs_hz[k]).collect();
            let model: Vec<f64> = freqs
                .iter()
                .map(|f| {
                    eval.eval(std::f64::consts::TAU * f).map_or(0.0, |g| {
                        2.0 * (0..g.ncols()).map(|j| g[(i, j)].norm_sqr()).sum::<f64>()
                    })
                })
                .collect();
            let series = vec![
                (
                    format!("simulated (Welch, {} segments)", psd.segments),
                    kept.iter().map(|&k| psd.density[k]).collect(),
                ),
                ("model (white inputs)".to_string(), model),
            ];
            let title = format!("PSD of the gondola angle {}", label(&angles, i + 1));
            for file in plot::psd_plot(
                dir,
                &format!("gondola_psd{}", i + 1),
                &title,
                "PSD (rad²/Hz)",
                &freqs,
                &series,
            )? {
                plots.push(file.display().to_string());
            }
        }
    }

    let report = Report {
        model: args.file.display().to_string(),
        duration: steps as f64 * ts,
        rate_hz: args.rate,
        seed: args.seed,
        steps,
        states: sub.nstates(),
        hidden_modes: hidden,
        window_s: args.window,
        axes: naxes,
        ape_arcsec: axes.iter().map(|a| a.ape.rms).collect(),
        rpe_arcsec: axes.iter().map(|a| a.rpe.rms).collect(),
        ape_p997_arcsec: axes.iter().map(|a| a.ape.p997).collect(),
        rpe_p997_arcsec: axes.iter().map(|a| a.rpe.p997).collect(),
        ape_predicted_arcsec: ape_predicted,
        rpe_predicted_arcsec: rpe_predicted,
        noise: noise
            .into_iter()
            .map(|(group, rates_hz)| NoiseReport { group, rates_hz })
            .collect(),
        steps_in: step_inputs
            .into_iter()
            .map(|st| StepReport {
                group: st.group,
                amplitude: st.amplitude,
                t0: st.t0,
            })
            .collect(),
        recorded_in,
        input_hold: args.input_hold,
        stepping: stepping_used,
        modal_condition,
        out: args.out.as_ref().map(|p| p.display().to_string()),
        seconds: start.elapsed().as_secs_f64(),
        simulation_seconds,
        plots,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| e.to_string())?
        );
    } else {
        println!(
            "{}: {} s at {} Hz ({} steps, {} states, {} hidden poles at s = 0 removed), seed {}",
            report.model,
            sig(report.duration, 6),
            report.rate_hz,
            report.steps,
            report.states,
            report.hidden_modes,
            report.seed
        );
        match report.modal_condition {
            Some(c) if report.stepping == "modal" => {
                println!("  stepped in the modal form (κ₂(V) = {})", sig(c, 3))
            }
            Some(c) => println!(
                "  stepped in the dense form (modal κ₂(V) = {} is too large)",
                sig(c, 3)
            ),
            None => println!("  stepped in the dense form"),
        }
        for n in &report.noise {
            let rates: Vec<String> = n.rates_hz.iter().map(|r| sig(*r, 4)).collect();
            println!("  noise `{}` at {} Hz", n.group, rates.join(", "));
        }
        for r in &report.recorded_in {
            println!(
                "  input `{}` from {} ({} samples, {} s to {} s)",
                r.group,
                r.path,
                r.samples,
                sig(r.t_first, 6),
                sig(r.t_last, 6)
            );
        }
        println!(
            "  {} axis   APE rms   APE 99.73%  APE pred   RPE rms   RPE 99.73%  RPE pred   (arcsec, RPE over {} s)",
            args.error,
            sig(args.window, 4)
        );
        let pred = |v: &Option<Vec<f64>>, i: usize| {
            v.as_ref().map_or_else(|| "-".to_string(), |v| sig(v[i], 4))
        };
        for i in 0..naxes {
            println!(
                "  {:>6} {:>9} {:>11} {:>10} {:>9} {:>11} {:>10}",
                i + 1,
                sig(report.ape_arcsec[i], 4),
                sig(report.ape_p997_arcsec[i], 4),
                pred(&report.ape_predicted_arcsec, i),
                sig(report.rpe_arcsec[i], 4),
                sig(report.rpe_p997_arcsec[i], 4),
                pred(&report.rpe_predicted_arcsec, i),
            );
        }
        println!(
            "  time loop {:.3} s, total {:.3} s",
            report.simulation_seconds, report.seconds
        );
        if let Some(o) = &report.out {
            println!("wrote {o}");
        }
        for p in &report.plots {
            println!("wrote {p}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
