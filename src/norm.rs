//! `skychain norm SYSTEM.json`: H∞ norm with its peak frequency, H2 norm and stability of
//! one continuous-time state-space system read from JSON (keys `A`, `B`, `C`, `D`, arrays
//! of rows).
//!
//! `--json` prints one object (stable keys, documented in the README):
//! `hinf` (number, or `null` when infinite), `omega_peak` (rad/s, `null` when the peak is at
//! infinite frequency or the norm is infinite), `h2` (`null` when infinite: D ≠ 0 or
//! unstable), `stable` (bool), `spectral_abscissa` (max Re λ(A), `null` without states),
//! `hinf_status` (`"finite"`, `"unstable"` or `"imaginary_axis_pole"`), `states`, `inputs`,
//! `outputs`, `iterations` (level-set iterations of the H∞ algorithm).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use serde::Serialize;
use skychain_runtime::analysis::spectral_abscissa;
use skychain_runtime::io::system_from_json;
use skychain_runtime::norms::{NormStatus, h2_norm, hinf_norm};

use crate::numfmt::sig;

#[derive(Args)]
pub struct NormArgs {
    /// A JSON file with keys `A`, `B`, `C`, `D` (arrays of rows).
    pub system: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The `--json` output.
#[derive(Serialize)]
struct NormReport {
    hinf: Option<f64>,
    omega_peak: Option<f64>,
    h2: Option<f64>,
    stable: bool,
    spectral_abscissa: Option<f64>,
    hinf_status: &'static str,
    states: usize,
    inputs: usize,
    outputs: usize,
    iterations: usize,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

pub fn run(args: &NormArgs) -> Result<ExitCode, String> {
    let path = args.system.display();
    let text =
        std::fs::read_to_string(&args.system).map_err(|e| format!("{path}: cannot read: {e}"))?;
    let sys = system_from_json(&text).map_err(|e| format!("{path}: {e}"))?;
    let hinf = hinf_norm(&sys).map_err(|e| format!("{path}: H∞ norm: {e}"))?;
    let h2 = h2_norm(&sys).map_err(|e| format!("{path}: H2 norm: {e}"))?;
    let abscissa = if sys.nstates() == 0 {
        None
    } else {
        Some(spectral_abscissa(&sys).map_err(|e| format!("{path}: poles: {e}"))?)
    };
    let stable = abscissa.is_none_or(|a| a < 0.0);
    let status = match hinf.status {
        NormStatus::Finite => "finite",
        NormStatus::Unstable => "unstable",
        NormStatus::ImaginaryAxisPole => "imaginary_axis_pole",
    };
    let report = NormReport {
        hinf: finite(hinf.value),
        omega_peak: if hinf.status == NormStatus::Finite {
            finite(hinf.omega_peak)
        } else {
            None
        },
        h2: finite(h2),
        stable,
        spectral_abscissa: abscissa,
        hinf_status: status,
        states: sys.nstates(),
        inputs: sys.ninputs(),
        outputs: sys.noutputs(),
        iterations: hinf.iterations,
    };
    if args.json {
        let out = serde_json::to_string(&report).map_err(|e| format!("cannot write JSON: {e}"))?;
        println!("{out}");
    } else {
        print_human(&path.to_string(), &report);
    }
    Ok(ExitCode::SUCCESS)
}

fn plural(n: usize, word: &str) -> String {
    if n == 1 {
        format!("1 {word}")
    } else {
        format!("{n} {word}s")
    }
}

fn print_human(path: &str, r: &NormReport) {
    println!(
        "{path}: {}, {}, {}",
        plural(r.states, "state"),
        plural(r.inputs, "input"),
        plural(r.outputs, "output")
    );
    match r.spectral_abscissa {
        Some(a) => println!(
            "stable:    {} (spectral abscissa {})",
            if r.stable { "yes" } else { "no" },
            sig(a, 6)
        ),
        None => println!("stable:    yes (static gain)"),
    }
    match (r.hinf, r.hinf_status) {
        (Some(h), _) => match r.omega_peak {
            Some(w) => println!("H∞ norm:   {} at ω = {} rad/s", sig(h, 12), sig(w, 10)),
            None => println!("H∞ norm:   {} at ω = ∞ (the feedthrough D)", sig(h, 12)),
        },
        (None, "unstable") => println!("H∞ norm:   ∞ (unstable system)"),
        (None, _) => println!("H∞ norm:   ∞ (pole on the imaginary axis)"),
    }
    match r.h2 {
        Some(h) => println!("H2 norm:   {}", sig(h, 12)),
        None => println!(
            "H2 norm:   ∞ ({})",
            if r.stable {
                "D ≠ 0"
            } else {
                "unstable system"
            }
        ),
    }
}
